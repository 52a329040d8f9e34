//! The field over a frame's resident bricks.
//!
//! A sample at p belongs to the brick owning p's cell (the cell the in-memory filter would
//! pick, clamped onto the grid) and is reconstructed from that brick's voxels at p − o, o the
//! brick's first grid point. For integer o ≤ p < 2^24 the subtraction is exact in f32, so the
//! cell index drops by exactly o and the fraction, the weights and the voxels read are those
//! of the whole-volume field: the value is bit for bit the in-memory one. The few places
//! where a filter's arithmetic would not survive the shift are done in level coordinates
//! first: nearest rounds p to its grid point before the shift, and gradients that the
//! in-memory filter takes by shifting p one voxel (the cubics, nearest, trilinear cells at
//! the faces) shift it in level coordinates, then into the same brick (whose apron covers
//! the reach). Bricks the transfer function makes invisible are never read: their samples
//! take a constant from the brick's bounds, which the same transfer function maps to zero.

use std::sync::atomic::{AtomicBool, Ordering};

use glam::{Vec3A, Vec4};

use super::cache::Snapshot;
use super::layout::BrickLayout;
use crate::sample::{cell_limit, cells, Field, Interpolation};

/// A [`Field`] over a level's bricks: samples in resident bricks reconstruct exactly as the
/// whole-level field would; samples in bricks marked empty take the brick's constant; samples
/// in bricks not resident record the miss (the frame is then redone once they are loaded).
pub struct BrickedField<'a, F: Field> {
    layout: &'a BrickLayout,
    table: &'a [u32],
    /// Per slot: the brick's field and its first grid point.
    fields: &'a [(F, Vec3A)],
    /// Per brick: the value of an empty brick.
    constants: &'a [f32],
    /// Per brick: sampled by this frame (resident or missing; empty bricks are not).
    touched: &'a [AtomicBool],
    /// Some sample fell in a brick that is not resident.
    missed: &'a AtomicBool,
    filter: Interpolation,
    limit: Vec3A,
    top: Vec3A,
}

/// Where a sample is reconstructed.
enum Located<'f, F> {
    Brick(&'f F, Vec3A),
    Constant(f32),
    /// In a brick that is not resident (the brick's constant stands in).
    Missing(f32),
}

impl<'a, F: Field> BrickedField<'a, F> {
    /// The field over `snapshot`'s bricks, `fields[slot]` built over `snapshot.bricks[slot]`.
    pub fn new(
        layout: &'a BrickLayout,
        snapshot: &'a Snapshot,
        fields: &'a [(F, Vec3A)],
        constants: &'a [f32],
        touched: &'a [AtomicBool],
        missed: &'a AtomicBool,
        filter: Interpolation,
    ) -> Self {
        let d = layout.dims;
        BrickedField {
            layout,
            table: &snapshot.table,
            fields,
            constants,
            touched,
            missed,
            filter,
            limit: cell_limit(d),
            top: Vec3A::new((d[0] - 1) as f32, (d[1] - 1) as f32, (d[2] - 1) as f32),
        }
    }

    /// The brick of p (its index in the layout).
    #[inline(always)]
    fn brick_of(&self, p: Vec3A) -> usize {
        let ([i, j, k], _) = cells(p, self.limit);
        let s = self.layout.shift;
        self.layout
            .index([(i >> s) as usize, (j >> s) as usize, (k >> s) as usize])
    }

    /// Where p is reconstructed; with `record`, a resident or missing brick is marked
    /// touched and a missing one marks the frame missed.
    #[inline(always)]
    fn lookup(&self, p: Vec3A, record: bool) -> Located<'_, F> {
        let b = self.brick_of(p);
        match self.table[b] {
            Snapshot::EMPTY => Located::Constant(self.constants[b]),
            slot => {
                if record {
                    let t = &self.touched[b];
                    if !t.load(Ordering::Relaxed) {
                        t.store(true, Ordering::Relaxed);
                    }
                }
                if slot == Snapshot::MISSING {
                    if record {
                        self.missed.store(true, Ordering::Relaxed);
                    }
                    Located::Missing(self.constants[b])
                } else {
                    let (f, o) = &self.fields[slot as usize];
                    Located::Brick(f, *o)
                }
            }
        }
    }

    #[inline(always)]
    fn locate(&self, p: Vec3A) -> Located<'_, F> {
        self.lookup(p, true)
    }

    /// Marks p's brick touched (a level that must be read for the frame to be whole).
    pub(crate) fn touch(&self, p: Vec3A) {
        let b = self.brick_of(p);
        if self.table[b] != Snapshot::EMPTY {
            self.touched[b].store(true, Ordering::Relaxed);
        }
    }

    /// The value at p when this level answers it (its brick resident or empty), recording
    /// the brick as [`Field::value`] does when `record`; `None` when the brick is missing.
    #[inline]
    pub(crate) fn try_value(&self, p: Vec3A, record: bool) -> Option<f32> {
        match self.lookup(p, record) {
            Located::Brick(f, o) => Some(self.value_in(f, o, p)),
            Located::Constant(v) => Some(v),
            Located::Missing(_) => None,
        }
    }

    /// [`Field::classified`] when this level answers p (see [`BrickedField::try_value`]).
    #[inline]
    pub(crate) fn try_classified<C: Fn(f32) -> Vec4>(
        &self,
        p: Vec3A,
        classify: &C,
        record: bool,
    ) -> Option<Vec4> {
        match self.lookup(p, record) {
            Located::Brick(f, o) => Some(f.classified(self.prepare(p) - o, classify)),
            Located::Constant(v) => Some(classify(v)),
            Located::Missing(_) => None,
        }
    }

    /// [`Field::gradient`] when this level answers p (see [`BrickedField::try_value`]).
    #[inline]
    pub(crate) fn try_gradient(
        &self,
        p: Vec3A,
        inv_two_spacing: Vec3A,
        record: bool,
    ) -> Option<Vec3A> {
        match self.lookup(p, record) {
            Located::Brick(f, o) => Some(self.gradient_in(f, o, p, inv_two_spacing)),
            Located::Constant(_) => Some(Vec3A::ZERO),
            Located::Missing(_) => None,
        }
    }

    /// p as the level's filter would clamp it, so that no brick clamps it again: trilinear's
    /// clamp onto [0, limit] (the brick's own limit sits at a different ulp), nearest's grid
    /// point; the cubics clamp onto [0, n − 1], which the shift keeps exact.
    #[inline(always)]
    fn prepare(&self, p: Vec3A) -> Vec3A {
        match self.filter {
            // max first: a NaN coordinate becomes 0, as in `cells`.
            Interpolation::Trilinear => return p.max(Vec3A::ZERO).min(self.limit),
            Interpolation::Nearest => {}
            _ => return p,
        }
        let r = |x: f32, top: f32| {
            let x = (x + 0.5).floor().clamp(0.0, top);
            if x.is_nan() {
                0.0
            } else {
                x
            }
        };
        Vec3A::new(r(p.x, self.top.x), r(p.y, self.top.y), r(p.z, self.top.z))
    }

    /// The value at p reconstructed in brick `f` (first grid point `o`).
    #[inline(always)]
    fn value_in(&self, f: &F, o: Vec3A, p: Vec3A) -> f32 {
        f.value(self.prepare(p) - o)
    }
}

impl<F: Field> Field for BrickedField<'_, F> {
    fn dims(&self) -> [usize; 3] {
        self.layout.dims
    }

    #[inline(always)]
    fn value(&self, p: Vec3A) -> f32 {
        match self.locate(p) {
            Located::Brick(f, o) => self.value_in(f, o, p),
            Located::Constant(v) | Located::Missing(v) => v,
        }
    }

    #[inline]
    fn classified<C: Fn(f32) -> Vec4>(&self, p: Vec3A, classify: &C) -> Vec4 {
        match self.locate(p) {
            Located::Brick(f, o) => f.classified(self.prepare(p) - o, classify),
            Located::Constant(v) | Located::Missing(v) => classify(v),
        }
    }

    #[inline]
    fn gradient(&self, p: Vec3A, inv_two_spacing: Vec3A) -> Vec3A {
        match self.locate(p) {
            Located::Brick(f, o) => self.gradient_in(f, o, p, inv_two_spacing),
            Located::Constant(_) | Located::Missing(_) => Vec3A::ZERO,
        }
    }
}

impl<F: Field> BrickedField<'_, F> {
    /// The gradient at p reconstructed in brick `f` (first grid point `o`).
    #[inline]
    fn gradient_in(&self, f: &F, o: Vec3A, p: Vec3A, inv_two_spacing: Vec3A) -> Vec3A {
        if self.filter == Interpolation::Trilinear {
            // Trilinear's own gradient for interior cells (the brick's cell is interior
            // exactly when the level's is: the apron is 2 wherever the brick is not cut at a
            // face); at the faces it shifts p, which is done here in level coordinates.
            let ([i, j, k], _) = cells(p, self.limit);
            let d = self.layout.dims;
            let interior = |c: u32, n: usize| c >= 1 && (c as usize) + 2 < n;
            if interior(i, d[0]) && interior(j, d[1]) && interior(k, d[2]) {
                return f.gradient(p - o, inv_two_spacing);
            }
        }
        let g = |a: Vec3A| self.value_in(f, o, p + a) - self.value_in(f, o, p - a);
        Vec3A::new(g(Vec3A::X), g(Vec3A::Y), g(Vec3A::Z)) * inv_two_spacing
    }
}
