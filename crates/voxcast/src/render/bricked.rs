//! Rendering from bricks: a [`Renderer`] over a [`BrickCache`] instead of a volume in memory.
//!
//! A frame is traced over the resident bricks; samples that fall in bricks not resident are
//! recorded, those bricks are read (in parallel, within the budget), and the frame is traced
//! again, until no sample misses: the final image is computed from exactly the voxels an
//! in-memory render reads. Bricks whose value bounds the transfer function maps to zero
//! opacity (composite under post- or pre-classification) are never read.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

use glam::Vec3A;

use super::{place_camera, tables, Frame, Progress, Renderer};
use crate::brick::{BrickCache, BrickIntervals, BrickKey, BrickedField};
use crate::error::{Error, Result};
use crate::interval::WholeRay;
use crate::sample::{BSplineKernel, CatmullRomKernel, Cubic, Interpolation, Nearest, Trilinear};
use crate::scene::{Lod, Mode, Scene};
use crate::transfer::{Classification, Lut};
use crate::volume::Volume;

/// Passes after which a frame that still misses bricks is an error (each pass reads every
/// brick the previous one missed, so two suffice unless isosurface refinement wanders).
pub(super) const MAX_PASSES: usize = 8;

/// A renderer's bricks: the cache, the level the renderer's volume is, and the last
/// frame's failure, if any.
pub(crate) struct Bricks {
    pub(super) cache: Arc<BrickCache>,
    /// The base level: the renderer's volume, its rays and its sample lattice.
    pub(super) level: usize,
    failure: Mutex<Option<String>>,
}

/// Calls `$body` with `$fields` bound to one `(field, first grid point)` per resident brick
/// of `$snap`, of the filter's type over f32 voxels.
macro_rules! with_brick_fields {
    ($filter:expr, $snap:expr, |$fields:ident| $body:expr) => {{
        let origin = |o: [usize; 3]| Vec3A::new(o[0] as f32, o[1] as f32, o[2] as f32);
        match $filter {
            Interpolation::Nearest => {
                let $fields: Vec<_> = $snap
                    .bricks
                    .iter()
                    .map(|b| (Nearest::new(&b.data, b.dims), origin(b.origin)))
                    .collect();
                $body
            }
            Interpolation::Trilinear => {
                let $fields: Vec<_> = $snap
                    .bricks
                    .iter()
                    .map(|b| (Trilinear::new(&b.data, b.dims), origin(b.origin)))
                    .collect();
                $body
            }
            Interpolation::CatmullRom => {
                let $fields: Vec<_> = $snap
                    .bricks
                    .iter()
                    .map(|b| {
                        let f = Cubic::<f32, CatmullRomKernel>::new(&b.data, b.dims);
                        (f, origin(b.origin))
                    })
                    .collect();
                $body
            }
            // Tricubic bricks hold B-spline coefficients.
            Interpolation::Bspline | Interpolation::Tricubic => {
                let $fields: Vec<_> = $snap
                    .bricks
                    .iter()
                    .map(|b| {
                        let f = Cubic::<f32, BSplineKernel>::new(&b.data, b.dims);
                        (f, origin(b.origin))
                    })
                    .collect();
                $body
            }
        }
    }};
}

impl Renderer {
    /// Resolves `scene` against the level behind `cache`, whose voxels stay in the cache's
    /// source: frames read the bricks they need within the cache's budget. The cache's filter
    /// must be the scene's. The renderer's volume is level `render.lod` of the cache (level
    /// 0 for `auto`, whose samples then come from the level each brick chooses).
    pub fn new_bricked(scene: &Scene, cache: Arc<BrickCache>, threads: usize) -> Result<Renderer> {
        scene.validate()?;
        if scene.channels.is_some() {
            return Err(Error::invalid(
                "channels",
                "multi-channel volumes render from memory, not from bricks",
            ));
        }
        if scene.labels.is_some() {
            return Err(Error::invalid(
                "labels",
                "label maps render from a volume in memory, not from bricks",
            ));
        }
        if cache.filter() != scene.render.interpolation {
            return Err(Error::invalid(
                "render.interpolation",
                format!(
                    "{} does not match the brick cache's filter {}",
                    scene.render.interpolation.name(),
                    cache.filter().name()
                ),
            ));
        }
        let level = scene.render.lod.fixed().unwrap_or(0);
        if level >= cache.levels() {
            return Err(Error::invalid(
                "render.lod",
                format!(
                    "level {level}, but {} has {} level{} (0 = the finest)",
                    cache.source().describe(),
                    cache.levels(),
                    if cache.levels() == 1 { "" } else { "s" }
                ),
            ));
        }
        let source = cache.source_of(level);
        let volume = Arc::new(Volume::without_voxels(
            source.grid(),
            source.voxel_type(),
            source.value_range()?,
        )?);
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .map_err(|e| {
                Error::Unsupported(format!("cannot start {threads} render threads: {e}"))
            })?;
        let tf = scene.resolve_transfer_function()?;
        if scene.transfer_function.two_d.is_some() {
            return Err(Error::invalid(
                "transfer_function.two_d",
                "is not supported by the bricked renderer (render from memory instead)",
            ));
        }
        let (lut, display_lut, preintegrated, gradient_opacity) = tables(scene, &volume, &tf);
        let camera = place_camera(scene, &volume)?;
        Ok(Renderer {
            volume,
            coefficients: None,
            scene: scene.clone(),
            tf,
            lut,
            display_lut,
            preintegrated,
            gradient_opacity,
            two_d: None,
            camera,
            skipping: None,
            extremes: None,
            parc: None,
            pyramid: None,
            packets: false,
            pool,
            bricks: Some(Bricks {
                cache,
                level,
                failure: Mutex::new(None),
            }),
            labels: None,
            channels: None,
            portion: None,
        })
    }

    /// The brick cache of a renderer made by [`Renderer::new_bricked`].
    pub fn brick_cache(&self) -> Option<&Arc<BrickCache>> {
        self.bricks.as_ref().map(|b| &b.cache)
    }

    /// Why the last frame of a bricked renderer could not be rendered (the budget, a corrupt
    /// chunk), when [`Renderer::render`] was used and returned a blank frame instead.
    pub fn brick_failure(&self) -> Option<String> {
        let b = self.bricks.as_ref()?;
        b.failure.lock().unwrap_or_else(|p| p.into_inner()).clone()
    }

    /// Renders one frame of a bricked renderer, reading the bricks it needs: `Ok(None)` when
    /// cancelled; an error when the bricks one frame needs exceed the budget, or a brick
    /// cannot be read. A renderer over a volume in memory renders as
    /// [`Renderer::render_cancellable`] does.
    pub fn render_bricked(
        &self,
        progress: Option<Progress>,
        cancel: Option<&AtomicBool>,
    ) -> Result<Option<Frame>> {
        let Some(bricks) = &self.bricks else {
            return Ok(self.render_until(progress, cancel));
        };
        let cache = &bricks.cache;
        if self.scene.render.lod == Lod::Auto && cache.levels() > 1 {
            return self.render_lod(bricks, progress, cancel, false);
        }
        let level = bricks.level;
        let layout = cache.layout_of(level);
        let filter = cache.filter();
        let skip = self.empty_bricks(cache, level);
        // Stretches through empty bricks are skipped whole, unless Russian roulette is on
        // (its draws are per sample taken, so skipping would change which rays survive).
        let skipping = skip.iter().any(|&s| s) && !self.scene.render.acceleration.rr;
        let constants = stand_ins(cache, level);
        for _ in 0..MAX_PASSES {
            let snapshot = cache.snapshot_of(level, &skip);
            let touched: Vec<AtomicBool> = (0..layout.count())
                .map(|_| AtomicBool::new(false))
                .collect();
            let missed = AtomicBool::new(false);
            let frame = with_brick_fields!(filter, snapshot, |fields| {
                let field = BrickedField::new(
                    layout, &snapshot, &fields, &constants, &touched, &missed, filter,
                );
                if skipping {
                    let intervals = BrickIntervals::new(layout, &skip, self.integrator().step);
                    self.render_with(&field, &intervals, None, progress, cancel)
                } else {
                    self.render_with(&field, &WholeRay, None, progress, cancel)
                }
            });
            let Some(frame) = frame else {
                return Ok(None);
            };
            if !missed.load(Ordering::Relaxed) {
                return Ok(Some(frame));
            }
            let wanted: Vec<BrickKey> = (0..touched.len())
                .filter(|&i| touched[i].load(Ordering::Relaxed) && skip.get(i) != Some(&true))
                .map(|i| (level, i))
                .collect();
            // Release this pass's hold on the bricks, so that evicting them frees memory.
            drop(snapshot);
            self.pool.install(|| cache.ensure_keys(&wanted))?;
        }
        Err(Error::Unsupported(format!(
            "a frame of {} still missed bricks after {MAX_PASSES} passes",
            cache.source().describe()
        )))
    }

    /// [`Renderer::render_bricked`] for the infallible entry points: a failure leaves a blank
    /// frame and its reason in [`Renderer::brick_failure`].
    pub(super) fn render_bricked_or_blank(
        &self,
        progress: Option<Progress>,
        cancel: Option<&AtomicBool>,
    ) -> Option<Frame> {
        let result = self.render_bricked(progress, cancel);
        let bricks = self.bricks.as_ref()?;
        let mut failure = bricks.failure.lock().unwrap_or_else(|p| p.into_inner());
        match result {
            Ok(frame) => {
                *failure = None;
                frame
            }
            Err(e) => {
                *failure = Some(e.to_string());
                Some(Frame {
                    image: crate::image::Image::new(self.camera.width, self.camera.height),
                    samples: 0,
                })
            }
        }
    }

    /// Per brick: may the frame leave it unread? Only where that changes no pixel: composite
    /// under post- or pre-classification (a sample whose value has zero opacity adds nothing),
    /// with the brick's bounds known and mapped to zero opacity by the one-step table.
    /// Tricubic's coefficients are not bounded by the data's, so it reads every brick.
    pub(super) fn empty_bricks(&self, cache: &BrickCache, level: usize) -> Vec<bool> {
        let r = &self.scene.render;
        let skips = r.mode == Mode::Composite
            && matches!(r.classification, Classification::Post | Classification::Pre)
            && r.interpolation != Interpolation::Tricubic;
        if !skips {
            return vec![false; cache.layout_of(level).count()];
        }
        let visible = VisibleRanges::new(&self.lut);
        cache
            .bounds_of(level)
            .iter()
            .map(|&[lo, hi]| {
                if !(lo <= hi) {
                    return false; // unknown bounds: read it
                }
                let (lo, hi) = widen(r.interpolation, lo, hi);
                !visible.any(lo, hi)
            })
            .collect()
    }
}

/// Per brick of `level`: the value its samples take while it is not read (its lower bound,
/// which an empty brick's transfer function maps to zero opacity; 0 where unknown).
pub(super) fn stand_ins(cache: &BrickCache, level: usize) -> Vec<f32> {
    cache
        .bounds_of(level)
        .iter()
        .map(|b| if b[0].is_finite() { b[0] } else { 0.0 })
        .collect()
}

/// Which value ranges a table shows: a prefix count of its visible entries.
struct VisibleRanges<'a> {
    lut: &'a Lut,
    prefix: Vec<u32>,
}

impl<'a> VisibleRanges<'a> {
    fn new(lut: &'a Lut) -> Self {
        let prefix = std::iter::once(0)
            .chain(lut.entries().iter().scan(0u32, |n, e| {
                *n += (e.w > 0.0) as u32;
                Some(*n)
            }))
            .collect();
        VisibleRanges { lut, prefix }
    }

    /// Does any value in [lo, hi] have non-zero opacity?
    fn any(&self, lo: f32, hi: f32) -> bool {
        let (a, b) = (self.lut.index_of(lo), self.lut.index_of(hi));
        self.prefix[b + 1] - self.prefix[a] > 0
    }
}

/// Bounds of the field over voxels in [lo, hi]: Catmull-Rom's negative weights overshoot by
/// (1.25³ − 1)/2 of the span either side (as the macrocells widen theirs).
fn widen(filter: Interpolation, lo: f32, hi: f32) -> (f32, f32) {
    if filter == Interpolation::CatmullRom && hi > lo {
        let over = 0.5 * (1.25f32.powi(3) - 1.0) * (hi - lo);
        (lo - over, hi + over)
    } else {
        (lo, hi)
    }
}
