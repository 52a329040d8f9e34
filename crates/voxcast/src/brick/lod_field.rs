//! The field over the bricks of several levels (level of detail).
//!
//! Rays walk the base level's index space (the level the renderer's volume is). Each sample
//! takes its level from the base-level brick it falls in (the per-brick choice of
//! `render/lod.rs`), and is reconstructed from that level's bricks at the same world
//! position: q = (o_b + p·s_b − o_l) / s_l per axis, through each level's spacing and origin
//! (the store's `coordinateTransformations`). The level is chosen sample by sample, so a
//! ray crossing from a brick of one level into a brick of another changes level between two
//! samples and no gap opens at the seam: every sample is answered by some level.
//!
//! A sample whose level's brick is not resident is drawn from the next coarser level that
//! holds it (a progressive frame is never a hole); the chosen brick is still recorded as
//! missed, so the final frame reads it. Where no level holds it, the coarsest level's brick
//! is recorded and the frame marked as having a hole.

use std::sync::atomic::{AtomicBool, Ordering};

use glam::{Vec3A, Vec4};

use super::field::BrickedField;
use super::layout::BrickLayout;
use crate::sample::{cell_limit, cells, Field};
use crate::volume::Grid;

/// The map from the base level's index coordinates to another level's.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LevelMap {
    /// s_b / s_l per axis.
    pub scale: Vec3A,
    /// (o_b − o_l) / s_l per axis.
    pub offset: Vec3A,
}

impl LevelMap {
    /// Through world positions: base grid `base` to level grid `level` (same direction).
    pub fn between(base: &Grid, level: &Grid) -> LevelMap {
        let f = |a: usize| {
            (
                (base.spacing[a] / level.spacing[a]) as f32,
                ((base.origin[a] - level.origin[a]) / level.spacing[a]) as f32,
            )
        };
        let (x, y, z) = (f(0), f(1), f(2));
        LevelMap {
            scale: Vec3A::new(x.0, y.0, z.0),
            offset: Vec3A::new(x.1, y.1, z.1),
        }
    }

    /// p in the level's index coordinates (exactly p for the base level itself).
    #[inline(always)]
    pub fn apply(&self, p: Vec3A) -> Vec3A {
        p * self.scale + self.offset
    }
}

/// A [`Field`] over the bricks of several levels: each sample from the level its base-level
/// brick chose, or the next coarser level holding it.
pub struct LodField<'a, F: Field> {
    /// Per level (finest first): its field over the frame's resident bricks.
    levels: &'a [BrickedField<'a, F>],
    /// Per level: base index coordinates to the level's.
    maps: &'a [LevelMap],
    /// Per brick of the base level's layout: the level its samples are drawn from.
    choice: &'a [u8],
    base: &'a BrickLayout,
    limit: Vec3A,
    /// Set when some sample found no level holding it.
    hole: &'a AtomicBool,
}

impl<'a, F: Field> LodField<'a, F> {
    /// The field over `levels` (index = level), sampled on `base`'s index space; `choice`
    /// has one level per brick of `base`, each at least the base level.
    pub fn new(
        levels: &'a [BrickedField<'a, F>],
        maps: &'a [LevelMap],
        choice: &'a [u8],
        base: &'a BrickLayout,
        hole: &'a AtomicBool,
    ) -> Self {
        LodField {
            levels,
            maps,
            choice,
            base,
            limit: cell_limit(base.dims),
            hole,
        }
    }

    /// The level chosen for p's base-level brick.
    #[inline(always)]
    fn chosen(&self, p: Vec3A) -> usize {
        let ([i, j, k], _) = cells(p, self.limit);
        let s = self.base.shift;
        let b = self
            .base
            .index([(i >> s) as usize, (j >> s) as usize, (k >> s) as usize]);
        self.choice[b] as usize
    }

    /// `op` at the chosen level, else the first coarser level that answers; where none
    /// does, the coarsest level's answer (its stand-in), recorded as a hole.
    #[inline(always)]
    fn answer<T>(
        &self,
        p: Vec3A,
        op: impl Fn(&BrickedField<'a, F>, Vec3A, usize, bool) -> Option<T>,
        stand_in: impl Fn(&BrickedField<'a, F>, Vec3A) -> T,
    ) -> T {
        let first = self.chosen(p);
        for l in first..self.levels.len() {
            if let Some(v) = op(&self.levels[l], self.maps[l].apply(p), l, l == first) {
                return v;
            }
        }
        let last = self.levels.len() - 1;
        let q = self.maps[last].apply(p);
        self.levels[last].touch(q);
        self.hole.store(true, Ordering::Relaxed);
        stand_in(&self.levels[last], q)
    }
}

impl<F: Field> Field for LodField<'_, F> {
    fn dims(&self) -> [usize; 3] {
        self.base.dims
    }

    #[inline]
    fn value(&self, p: Vec3A) -> f32 {
        self.answer(
            p,
            |f, q, _, record| f.try_value(q, record),
            |f, q| f.value(q),
        )
    }

    #[inline]
    fn classified<C: Fn(f32) -> Vec4>(&self, p: Vec3A, classify: &C) -> Vec4 {
        self.answer(
            p,
            |f, q, _, record| f.try_classified(q, classify, record),
            |f, q| f.classified(q, classify),
        )
    }

    #[inline]
    fn gradient(&self, p: Vec3A, inv_two_spacing: Vec3A) -> Vec3A {
        // Level l's central difference spans its own voxels: 1 / (2 s_l) = 1 / (2 s_b) · s_b / s_l.
        self.answer(
            p,
            |f, q, l, record| f.try_gradient(q, inv_two_spacing * self.maps[l].scale, record),
            |_, _| Vec3A::ZERO,
        )
    }
}
