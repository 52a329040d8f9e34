//! Level of detail for bricked renders: which level each brick is drawn from, and frames
//! over the bricks of several levels (final, or progressive from what is resident).
//!
//! **The rule** (`render.lod: "auto"`). For each brick of the base level, d is the distance
//! from the eye to the nearest point of the brick's owned cells (0 when the eye is inside),
//! and a pixel's footprint there is f(d) = 2·d·tan(fov_y/2) / height for a perspective
//! camera (the height of one pixel's frustum at distance d), 2·h / height for an
//! orthographic one of half height h. The brick is drawn from the coarsest level l whose
//! voxel (its largest spacing) is at most f(d): s_l ≤ f(d), and from the base level when
//! none is. Because d is the nearest point's, every sample of the brick is at least as far
//! and its pixel at least as large: a brick is never coarser than the rule asks anywhere in
//! it.
//!
//! Frames trace the base level's lattice and take each sample's level from its brick (see
//! [`crate::brick::LodField`]): seams between bricks of different levels have no gaps, as
//! each sample is reconstructed at its own world position from one level or another.

use std::sync::atomic::{AtomicBool, Ordering};

use glam::{DVec3, Vec3A};

use super::bricked::{stand_ins, Bricks, MAX_PASSES};
use super::{Frame, Progress, Renderer};
use crate::brick::{BrickCache, BrickIntervals, BrickKey, BrickedField, LevelMap, LodField};
use crate::camera::Projection;
use crate::error::{Error, Result};
use crate::interval::WholeRay;
use crate::sample::{BSplineKernel, CatmullRomKernel, Cubic, Interpolation, Nearest, Trilinear};

/// Calls `$body` with `$fields` bound to, per snapshot of `$snaps`, one `(field, first grid
/// point)` per resident brick, of the filter's type over f32 voxels.
macro_rules! with_level_fields {
    ($filter:expr, $snaps:expr, |$fields:ident| $body:expr) => {{
        let origin = |o: [usize; 3]| Vec3A::new(o[0] as f32, o[1] as f32, o[2] as f32);
        match $filter {
            Interpolation::Nearest => {
                let $fields: Vec<Vec<_>> = $snaps
                    .iter()
                    .map(|s| {
                        s.bricks
                            .iter()
                            .map(|b| (Nearest::new(&b.data, b.dims), origin(b.origin)))
                            .collect()
                    })
                    .collect();
                $body
            }
            Interpolation::Trilinear => {
                let $fields: Vec<Vec<_>> = $snaps
                    .iter()
                    .map(|s| {
                        s.bricks
                            .iter()
                            .map(|b| (Trilinear::new(&b.data, b.dims), origin(b.origin)))
                            .collect()
                    })
                    .collect();
                $body
            }
            Interpolation::CatmullRom => {
                let $fields: Vec<Vec<_>> = $snaps
                    .iter()
                    .map(|s| {
                        s.bricks
                            .iter()
                            .map(|b| {
                                let f = Cubic::<f32, CatmullRomKernel>::new(&b.data, b.dims);
                                (f, origin(b.origin))
                            })
                            .collect()
                    })
                    .collect();
                $body
            }
            // Tricubic bricks hold B-spline coefficients.
            Interpolation::Bspline | Interpolation::Tricubic => {
                let $fields: Vec<Vec<_>> = $snaps
                    .iter()
                    .map(|s| {
                        s.bricks
                            .iter()
                            .map(|b| {
                                let f = Cubic::<f32, BSplineKernel>::new(&b.data, b.dims);
                                (f, origin(b.origin))
                            })
                            .collect()
                    })
                    .collect();
                $body
            }
        }
    }};
}

impl Renderer {
    /// Per brick of the base level's layout: the level its samples are drawn from under the
    /// current camera (the rule in this module's documentation for `auto`, else the fixed
    /// level); `None` for a renderer over a volume in memory.
    pub fn lod_levels(&self) -> Option<Vec<u8>> {
        let bricks = self.bricks.as_ref()?;
        Some(self.choose_levels(&bricks.cache, bricks.level))
    }

    fn choose_levels(&self, cache: &BrickCache, base: usize) -> Vec<u8> {
        let layout = cache.layout_of(base);
        if self.scene.render.lod.fixed().is_some() || cache.levels() == base + 1 {
            return vec![base as u8; layout.count()];
        }
        let grid = cache.source_of(base).grid();
        let voxel: Vec<f64> = (0..cache.levels())
            .map(|l| {
                let s = cache.source_of(l).grid().spacing;
                s[0].max(s[1]).max(s[2])
            })
            .collect();
        let cam = &self.camera;
        let footprint = |d: f64| match cam.projection {
            Projection::Perspective => 2.0 * d * cam.half_height / cam.height as f64,
            Projection::Orthographic => 2.0 * cam.half_height / cam.height as f64,
        };
        let world = |i: [usize; 3]| {
            DVec3::new(
                grid.origin[0] + i[0] as f64 * grid.spacing[0],
                grid.origin[1] + i[1] as f64 * grid.spacing[1],
                grid.origin[2] + i[2] as f64 * grid.spacing[2],
            )
        };
        (0..layout.count())
            .map(|i| {
                let b = layout.coords(i);
                let lo = b.map(|c| c << layout.shift);
                let hi = [0, 1, 2].map(|a| ((b[a] + 1) << layout.shift).min(layout.dims[a] - 1));
                let (lo, hi) = (world(lo), world(hi));
                let nearest = cam.eye.clamp(lo.min(hi), lo.max(hi));
                let f = footprint((cam.eye - nearest).length());
                let mut l = base;
                while l + 1 < voxel.len() && voxel[l + 1] <= f {
                    l += 1;
                }
                l as u8
            })
            .collect()
    }

    /// A progressive frame of a bricked renderer: traced over the bricks resident now, a
    /// sample whose brick is missing drawn from the next coarser resident level, and only
    /// the coarsest level's missing bricks read (a few, small), so that no sample is a hole.
    /// [`Renderer::render_bricked`] then gives the final frame, which waits for the bricks it
    /// needs. `Ok(None)` when cancelled.
    pub fn render_progressive(&self, cancel: Option<&AtomicBool>) -> Result<Option<Frame>> {
        match &self.bricks {
            None => Ok(self.render_until(None, cancel)),
            Some(bricks) => self.render_lod(bricks, None, cancel, true),
        }
    }

    /// A frame over the bricks of the base level and every coarser one: final (until no
    /// sample's own level misses) or progressive (until no sample finds no level at all).
    pub(super) fn render_lod(
        &self,
        bricks: &Bricks,
        progress: Option<Progress>,
        cancel: Option<&AtomicBool>,
        progressive: bool,
    ) -> Result<Option<Frame>> {
        let cache = &bricks.cache;
        let base = bricks.level;
        let filter = cache.filter();
        let levels = base..cache.levels();
        let choice: Vec<u8> = self
            .choose_levels(cache, base)
            .into_iter()
            .map(|l| l - base as u8)
            .collect();
        let skips: Vec<Vec<bool>> = levels
            .clone()
            .map(|l| self.empty_bricks(cache, l))
            .collect();
        let constants: Vec<Vec<f32>> = levels.clone().map(|l| stand_ins(cache, l)).collect();
        let base_grid = cache.source_of(base).grid();
        let maps: Vec<LevelMap> = levels
            .clone()
            .map(|l| LevelMap::between(&base_grid, &cache.source_of(l).grid()))
            .collect();
        let skipping = skips[0].iter().any(|&s| s) && !self.scene.render.acceleration.rr;
        let coarsest = levels.len() - 1;
        for _ in 0..MAX_PASSES {
            let snaps: Vec<_> = levels
                .clone()
                .zip(&skips)
                .map(|(l, skip)| cache.snapshot_of(l, skip))
                .collect();
            let touched: Vec<Vec<AtomicBool>> = levels
                .clone()
                .map(|l| {
                    (0..cache.layout_of(l).count())
                        .map(|_| AtomicBool::new(false))
                        .collect()
                })
                .collect();
            let missed = AtomicBool::new(false);
            let hole = AtomicBool::new(false);
            let frame = with_level_fields!(filter, snaps, |fields| {
                let per_level: Vec<_> = (0..snaps.len())
                    .map(|k| {
                        BrickedField::new(
                            cache.layout_of(base + k),
                            &snaps[k],
                            &fields[k],
                            &constants[k],
                            &touched[k],
                            &missed,
                            filter,
                        )
                    })
                    .collect();
                let layout = cache.layout_of(base);
                let field = LodField::new(&per_level, &maps, &choice, layout, &hole);
                if skipping {
                    let intervals = BrickIntervals::new(layout, &skips[0], self.integrator().step);
                    self.render_with(&field, &intervals, None, progress, cancel)
                } else {
                    self.render_with(&field, &WholeRay, None, progress, cancel)
                }
            });
            let Some(frame) = frame else {
                return Ok(None);
            };
            let done = if progressive {
                !hole.load(Ordering::Relaxed)
            } else {
                !missed.load(Ordering::Relaxed)
            };
            if done {
                return Ok(Some(frame));
            }
            // A progressive frame reads only the coarsest level's bricks the holes asked for.
            let wanted: Vec<BrickKey> = touched
                .iter()
                .enumerate()
                .filter(|&(k, _)| !progressive || k == coarsest)
                .flat_map(|(k, t)| {
                    let skip = &skips[k];
                    (0..t.len())
                        .filter(move |&i| t[i].load(Ordering::Relaxed) && !skip[i])
                        .map(move |i| (base + k, i))
                })
                .collect();
            drop(snaps);
            self.pool.install(|| cache.ensure_keys(&wanted))?;
        }
        Err(Error::Unsupported(format!(
            "a frame of {} still missed bricks after {MAX_PASSES} passes",
            cache.source().describe()
        )))
    }
}
