//! Which stretches of a ray to sample (Open VKL's interval iterator).
//!
//! An integrator asks an [`IntervalIterator`] for the parts of its ray worth sampling and
//! samples only those, on the ray's fixed sample lattice. [`WholeRay`] hands out the whole
//! ray inside the volume; empty-space skipping plugs in here without touching the
//! integrators.

use std::ops::ControlFlow;

use glam::Vec3A;

/// A ray in continuous grid-index space: position `origin + t·direction`, with `t` in world
/// distance along the world ray (so steps stay in world units).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IndexRay {
    /// Index-space position at t = 0.
    pub origin: Vec3A,
    /// Index-space displacement per unit of world distance.
    pub direction: Vec3A,
}

impl IndexRay {
    /// The index-space position at distance `t`.
    #[inline(always)]
    pub fn at(&self, t: f32) -> Vec3A {
        self.origin + self.direction * t
    }
}

/// A stretch `[t0, t1]` of a ray, in world distance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Interval {
    /// Start distance.
    pub t0: f32,
    /// End distance.
    pub t1: f32,
}

/// Hands a ray the stretches of `span` that may hold something visible, front to back.
pub trait IntervalIterator: Sync {
    /// Calls `visit` for each stretch in order; stops when it returns `Break`.
    fn walk<V: FnMut(Interval) -> ControlFlow<()>>(
        &self,
        ray: &IndexRay,
        span: Interval,
        visit: V,
    ) -> ControlFlow<()>;

    /// The part of `span` from the start of the first stretch [`IntervalIterator::walk`]
    /// hands out to the end of the last (`None` when there is none): what a ray traced
    /// without the stretches (in a packet) must still sample. By default all of `span`.
    fn bounds(&self, _ray: &IndexRay, span: Interval) -> Option<Interval> {
        Some(span)
    }
}

/// No skipping: the whole ray inside the volume is one stretch.
#[derive(Clone, Copy, Debug, Default)]
pub struct WholeRay;

impl IntervalIterator for WholeRay {
    #[inline(always)]
    fn walk<V: FnMut(Interval) -> ControlFlow<()>>(
        &self,
        _ray: &IndexRay,
        span: Interval,
        mut visit: V,
    ) -> ControlFlow<()> {
        visit(span)
    }
}
