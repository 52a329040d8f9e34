//! One distributed frame: the ranks agree on the boxes and the value range, each loads and
//! renders its box as a portion of the whole, and radix-k composites the partial images.

use std::sync::Arc;
use std::time::Instant;

use glam::DVec3;
use voxcast::camera::Projection;
use voxcast::portion::{apron, held, Portion};
use voxcast::synthetic::Generator;
use voxcast::{Grid, Image, Renderer, Scene, ValueRange, Volume, VoxelType};

use crate::comm::{all_gather, Comm};
use crate::decompose::{BrickWeights, Decomposition, Schedule};
use crate::error::{Error, Result};
use crate::radix_k::{self, Traffic};

/// Where a distributed frame's voxels come from: any box of the volume, read without the rest.
pub trait Source {
    /// The whole volume's geometry.
    fn grid(&self) -> Grid;
    /// The stored voxel type.
    fn voxel_type(&self) -> VoxelType;
    /// The grid points `[lo, hi)`, placed where they sit in the whole.
    fn read(&self, lo: [usize; 3], hi: [usize; 3]) -> voxcast::Result<Volume>;
    /// A small volume over the same box (a coarse level, a coarse sampling) from which every
    /// rank weighs the bricks alike, so that all split the volume the same way.
    fn proxy(&self) -> voxcast::Result<Arc<Volume>>;
    /// The brick (chunk) edge the boxes' faces follow.
    fn brick(&self) -> [usize; 3] {
        [32; 3]
    }
}

/// A volume every rank holds in memory (read from a file whole: see docs/distributed.md).
pub struct InMemory(pub Arc<Volume>);

impl Source for InMemory {
    fn grid(&self) -> Grid {
        self.0.grid().clone()
    }
    fn voxel_type(&self) -> VoxelType {
        self.0.data().voxel_type()
    }
    fn read(&self, lo: [usize; 3], hi: [usize; 3]) -> voxcast::Result<Volume> {
        self.0.region(lo, hi)
    }
    fn proxy(&self) -> voxcast::Result<Arc<Volume>> {
        Ok(self.0.clone())
    }
}

/// A generated volume: each rank generates its box only.
pub struct Generated {
    /// The generator.
    pub generator: Generator,
    /// Grid points per axis.
    pub size: [usize; 3],
    /// The stored type.
    pub dtype: VoxelType,
}

impl Source for Generated {
    fn grid(&self) -> Grid {
        let spacing = [0, 1, 2].map(|a| 2.0 / (self.size[a] - 1) as f64);
        Grid::new(self.size, spacing, [-1.0; 3]).expect("a generated grid is valid")
    }
    fn voxel_type(&self) -> VoxelType {
        self.dtype
    }
    fn read(&self, lo: [usize; 3], hi: [usize; 3]) -> voxcast::Result<Volume> {
        self.generator
            .generate_region(self.size, self.dtype, lo, hi)
    }
    fn proxy(&self) -> voxcast::Result<Arc<Volume>> {
        let coarse = self.size.map(|n| n.clamp(2, 48));
        Ok(Arc::new(self.generator.generate(coarse, self.dtype)?))
    }
}

/// What one rank did in a frame.
#[derive(Clone, Copy, Debug, Default)]
pub struct Stats {
    /// The rank's box, `[lo, hi]` grid indices.
    pub owned: [[usize; 3]; 2],
    /// Milliseconds loading the box.
    pub load_ms: f64,
    /// Milliseconds rendering it.
    pub render_ms: f64,
    /// Milliseconds compositing (radix-k rounds and the gather).
    pub composite_ms: f64,
    /// Samples taken.
    pub samples: u64,
    /// Bytes and messages sent while compositing.
    pub traffic: Traffic,
}

impl Stats {
    fn encode(&self) -> Vec<u8> {
        let mut out = Vec::new();
        for v in self.owned.iter().flatten() {
            out.extend_from_slice(&(*v as u64).to_le_bytes());
        }
        for v in [self.load_ms, self.render_ms, self.composite_ms] {
            out.extend_from_slice(&v.to_le_bytes());
        }
        for v in [self.samples, self.traffic.bytes, self.traffic.messages] {
            out.extend_from_slice(&v.to_le_bytes());
        }
        out
    }

    fn decode(b: &[u8]) -> Option<Stats> {
        let word = |i: usize| -> Option<[u8; 8]> { b.get(i * 8..i * 8 + 8)?.try_into().ok() };
        let u = |i| word(i).map(u64::from_le_bytes);
        let f = |i| word(i).map(f64::from_le_bytes);
        let mut owned = [[0usize; 3]; 2];
        for (i, v) in owned.iter_mut().flatten().enumerate() {
            *v = u(i)? as usize;
        }
        Some(Stats {
            owned,
            load_ms: f(6)?,
            render_ms: f(7)?,
            composite_ms: f(8)?,
            samples: u(9)?,
            traffic: Traffic {
                bytes: u(10)?,
                messages: u(11)?,
            },
        })
    }
}

/// Every rank's outcome of a step: this rank's value, or the first failing rank's error on
/// every rank (so all stop together, with one message).
fn agree<T>(comm: &dyn Comm, result: std::result::Result<T, String>) -> Result<T> {
    let status = match &result {
        Ok(_) => Vec::new(),
        Err(message) => message.as_bytes().to_vec(),
    };
    let all = all_gather(comm, &status)?;
    if let Some((rank, message)) = all.iter().enumerate().find(|(_, m)| !m.is_empty()) {
        return Err(Error::Rank {
            rank,
            size: comm.size(),
            message: String::from_utf8_lossy(message).into_owned(),
        });
    }
    // Unreachable as an error: this rank's own failure was among those gathered.
    result.map_err(Error::Transport)
}

/// Renders `scene` over the ranks of `comm`, each holding only its box of `source`; rank 0
/// returns the image and every rank's [`Stats`], the others `None`.
pub fn render(
    comm: &dyn Comm,
    scene: &Scene,
    source: &dyn Source,
    schedule: Schedule,
    threads: usize,
) -> Result<Option<(Image, Vec<Stats>)>> {
    if let Some((key, why)) = voxcast::portion::unsupported(scene) {
        return Err(voxcast::Error::invalid(key, why).into());
    }
    let (rank, size) = (comm.rank(), comm.size());
    let grid = source.grid();
    let dims = grid.dims;
    let factors = schedule.factors(size)?;
    // The boxes, from weights every rank computes alike from the same proxy.
    let decomposition = agree(
        comm,
        weights(scene, source, &grid)
            .map_err(|e| e.to_string())
            .and_then(|w| Decomposition::new(dims, &factors, &w).map_err(|e| e.to_string())),
    )?;
    let owned = decomposition.owned(rank);
    let apron = apron(scene, grid.spacing);
    let (lo, hi) = held(owned, dims, apron);
    let t = Instant::now();
    let local = agree(comm, source.read(lo, hi).map_err(|e| e.to_string()))?;
    let load_ms = t.elapsed().as_secs_f64() * 1e3;
    // The whole volume's range: the extremes of the blocks, which together cover it.
    let range = local.range();
    let mut bytes = range.min.to_le_bytes().to_vec();
    bytes.extend_from_slice(&range.max.to_le_bytes());
    let mut whole = ValueRange {
        min: f64::INFINITY,
        max: f64::NEG_INFINITY,
    };
    for b in all_gather(comm, &bytes)? {
        let v = |i: usize| {
            b.get(i..i + 8)
                .and_then(|s| s.try_into().ok())
                .map(f64::from_le_bytes)
        };
        let (Some(min), Some(max)) = (v(0), v(8)) else {
            return Err(Error::Transport(
                "a value range message is malformed".into(),
            ));
        };
        whole.min = whole.min.min(min);
        whole.max = whole.max.max(max);
    }
    let renderer = agree(
        comm,
        Portion::new(grid.clone(), source.voxel_type(), whole, owned, apron)
            .and_then(|portion| Renderer::new_portion(scene, Arc::new(local), portion, threads))
            .map_err(|e| e.to_string()),
    )?;
    let t = Instant::now();
    let partial = renderer.render_partial(None);
    let render_ms = t.elapsed().as_secs_f64() * 1e3;
    let samples = partial.samples;
    let (width, height, combine) = (partial.width, partial.height, partial.combine);
    let t = Instant::now();
    let mut traffic = Traffic::default();
    let eye = eye_in_grid(&renderer, &grid);
    let band = radix_k::composite(comm, &decomposition, partial, eye, &mut traffic)?;
    let pixels = radix_k::gather(comm, &band, width, height, combine, &mut traffic)?;
    let stats = Stats {
        owned,
        load_ms,
        render_ms,
        composite_ms: t.elapsed().as_secs_f64() * 1e3,
        samples,
        traffic,
    };
    let all = comm.gather(&stats.encode())?;
    let (Some(pixels), Some(all)) = (pixels, all) else {
        return Ok(None);
    };
    let stats = all
        .iter()
        .map(|b| Stats::decode(b).ok_or_else(|| Error::Transport("malformed stats".into())))
        .collect::<Result<Vec<_>>>()?;
    let image = renderer.finish_partial(voxcast::portion::PartialImage {
        width,
        height,
        combine,
        pixels,
        samples: stats.iter().map(|s| s.samples).sum(),
    });
    Ok(Some((image, stats)))
}

/// The camera's eye in grid indices; an orthographic view's far behind its image plane.
fn eye_in_grid(renderer: &Renderer, grid: &Grid) -> DVec3 {
    let c = renderer.camera();
    let (lo, hi) = grid.bounds();
    let eye = match c.projection {
        Projection::Perspective => c.eye,
        Projection::Orthographic => c.eye - c.forward * (1e3 * (hi - lo).length().max(1.0)),
    };
    (eye - lo) / DVec3::from(grid.spacing)
}

/// Per-brick weights from the source's proxy: the grid points the transfer function shows
/// (opacity above zero) count fully, the others a twentieth (their rays still cost a little).
fn weights(scene: &Scene, source: &dyn Source, grid: &Grid) -> voxcast::Result<BrickWeights> {
    let brick = source.brick();
    let mut w = BrickWeights::uniform(grid.dims, brick);
    let proxy = source.proxy()?;
    let renderer = Renderer::new(scene, proxy.clone(), 1)?;
    let lut = renderer.integrator().lut;
    w.weights.iter_mut().for_each(|x| *x = 0.0);
    let pd = proxy.grid().dims;
    let scale = [0, 1, 2].map(|a| (grid.dims[a] - 1) as f64 / (pd[a] - 1).max(1) as f64);
    let per_point: f64 = scale.iter().product();
    let data = proxy.data();
    for k in 0..pd[2] {
        for j in 0..pd[1] {
            for i in 0..pd[0] {
                let v = data.get_f32(proxy.grid().index(i, j, k));
                let shown = v.is_finite() && lut.lookup(v).w > 0.0;
                let at = [i, j, k];
                let b = [0, 1, 2].map(|a| {
                    (((at[a] as f64 * scale[a]) as usize) / brick[a]).min(w.counts[a] - 1)
                });
                let cell = b[0] + w.counts[0] * (b[1] + w.counts[1] * b[2]);
                w.weights[cell] += per_point * if shown { 1.0 } else { 0.05 };
            }
        }
    }
    Ok(w)
}
