//! A frame in tiles over the thread pool: each tile's rays one at a time, or eight at a time
//! (4×2-pixel packets) where the integrator can take them.

use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::Mutex;

use glam::Vec4;

use super::{Frame, PixelRays, Progress, Renderer};
use crate::accel::DepthBounds;
use crate::image::Image;
use crate::integrate::{Integrator, RayInput, Scratch, LANES};
use crate::interval::{IndexRay, Interval, IntervalIterator};
use crate::sample::Field;

/// Tile edge in pixels: 256 tiles for a 512² image balance the threads; 32 measured 2–3%
/// faster than 16 and 8 on ml256-composite (neighbouring rays share cache lines).
const TILE: u32 = 32;

/// The pixels of a packet, width × height = [`LANES`]: 4×2 measured 8–15% faster than 8×1 on
/// ml256-shaded and -composite (the lanes' gathers share more cache lines).
const PACKET: (u32, u32) = (4, 2);

impl Renderer {
    /// Renders a frame with `field` and `intervals`, rays clipped to PARC's `bounds`.
    ///
    /// The pool's threads claim tiles one at a time, in rows, from a shared counter: a
    /// thread that finishes early takes the next tile rather than waiting at the end for the
    /// other's share (rayon's halving of the range left 7–13% of a two-thread frame idle on
    /// ml256-shaded), and consecutive tiles stay neighbours in the volume. Each tile's pixels
    /// go straight into their rows of the image, so no serial pass assembles it.
    ///
    /// With `cancel`, each thread looks at the flag before it claims a tile and stops once it
    /// is set: the frame then ends within one tile's time and is `None`. A frame that is not
    /// cancelled is the same image either way (the flag decides only whether tiles are taken).
    pub(super) fn render_with<F: Field, I: IntervalIterator>(
        &self,
        field: &F,
        intervals: &I,
        bounds: Option<&DepthBounds>,
        progress: Option<Progress>,
        cancel: Option<&AtomicBool>,
    ) -> Option<Frame> {
        let integrator = self.integrator();
        let packets = self.packets && integrator.packets(field) && !self.cut_faces();
        let tracer = FieldTracer {
            integrator,
            field,
            intervals,
            packets,
        };
        self.render_tiles(&tracer, bounds, progress, cancel)
    }

    /// Renders a frame whose rays `tracer` integrates (see [`Renderer::render_with`] for
    /// how the tiles are shared out and cancelled).
    pub(super) fn render_tiles<T: TileTracer>(
        &self,
        tracer: &T,
        bounds: Option<&DepthBounds>,
        progress: Option<Progress>,
        cancel: Option<&AtomicBool>,
    ) -> Option<Frame> {
        let (w, h) = (self.camera.width, self.camera.height);
        let tiles_x = w.div_ceil(TILE);
        let tiles = (tiles_x * h.div_ceil(TILE)) as usize;
        let rays = PixelRays::new(self);
        let next = AtomicUsize::new(0);
        let done = AtomicUsize::new(0);
        let total = AtomicU64::new(0);
        let cancelled = AtomicBool::new(false);
        let mut image = Image::new(w, h);
        // A band of TILE rows per lock: tiles of one band copy their rows in turn, briefly.
        let bands: Vec<Mutex<&mut [Vec4]>> = image
            .pixels
            .chunks_mut((w * TILE) as usize)
            .map(Mutex::new)
            .collect();
        self.pool.broadcast(|_| {
            let mut scratch = Scratch::default();
            loop {
                if cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
                    cancelled.store(true, Ordering::Relaxed);
                    break;
                }
                let tile = next.fetch_add(1, Ordering::Relaxed);
                if tile >= tiles {
                    break;
                }
                let tile = tile as u32;
                let (tx, ty) = (tile % tiles_x, tile / tiles_x);
                let (x0, y0) = (tx * TILE, ty * TILE);
                let (x1, y1) = ((x0 + TILE).min(w), (y0 + TILE).min(h));
                let mut samples = 0u64;
                let input = |x: u32, y: u32| {
                    let (mut input, _) = rays.input(x, y)?;
                    if let Some(b) = bounds {
                        // Within the clip's span: PARC only narrows it.
                        let parc = b.span(x, y, input.length);
                        input.span = Interval {
                            t0: parc.t0.max(input.span.t0),
                            t1: parc.t1.min(input.span.t1),
                        };
                        if !(input.span.t0 < input.span.t1) {
                            return None;
                        }
                    }
                    Some(input)
                };
                let rect = (x0, y0, x1, y1);
                let pixels = match tracer.packets(rect, &input, &mut samples) {
                    Some(pixels) => pixels,
                    None => {
                        let mut pixels = Vec::with_capacity(((x1 - x0) * (y1 - y0)) as usize);
                        for y in y0..y1 {
                            for x in x0..x1 {
                                let c = match input(x, y) {
                                    Some(input) => tracer.ray(&input, &mut scratch, &mut samples),
                                    None => Vec4::ZERO,
                                };
                                pixels.push(c);
                            }
                        }
                        pixels
                    }
                };
                {
                    // A poisoned band only means another tile's thread panicked, and that
                    // panic ends the frame anyway.
                    let mut band = bands[ty as usize]
                        .lock()
                        .unwrap_or_else(|poisoned| poisoned.into_inner());
                    let tw = (x1 - x0) as usize;
                    for (r, row) in pixels.chunks(tw).enumerate() {
                        let start = r * w as usize + x0 as usize;
                        band[start..start + tw].copy_from_slice(row);
                    }
                }
                total.fetch_add(samples, Ordering::Relaxed);
                if let Some(p) = progress {
                    p(done.fetch_add(1, Ordering::Relaxed) + 1, tiles);
                }
            }
        });
        drop(bands);
        if cancelled.into_inner() {
            return None;
        }
        Some(Frame {
            image,
            samples: total.into_inner(),
        })
    }
}

/// How the rays of a frame are integrated: one at a time, or a tile's in packets.
pub(super) trait TileTracer: Sync {
    /// The pixels of the tile `rect` (row by row) traced in packets, rays from `input`; `None`
    /// (the default) when this tracer takes rays one at a time.
    fn packets<R: Fn(u32, u32) -> Option<RayInput>>(
        &self,
        _rect: (u32, u32, u32, u32),
        _input: &R,
        _samples: &mut u64,
    ) -> Option<Vec<Vec4>> {
        None
    }

    /// One ray's opacity-weighted colour.
    fn ray(&self, input: &RayInput, scratch: &mut Scratch, samples: &mut u64) -> Vec4;
}

/// Rays through one field, in packets where the integrator can take them.
struct FieldTracer<'a, F, I> {
    integrator: Integrator<'a>,
    field: &'a F,
    intervals: &'a I,
    packets: bool,
}

impl<F: Field, I: IntervalIterator> TileTracer for FieldTracer<'_, F, I> {
    fn packets<R: Fn(u32, u32) -> Option<RayInput>>(
        &self,
        rect: (u32, u32, u32, u32),
        input: &R,
        samples: &mut u64,
    ) -> Option<Vec<Vec4>> {
        if !self.packets {
            return None;
        }
        let clip = |ray: &IndexRay, span: Interval| self.intervals.bounds(ray, span);
        let (integrator, field) = (&self.integrator, self.field);
        Some(packet_tile(
            integrator,
            field,
            rect,
            (input, &clip),
            samples,
        ))
    }

    fn ray(&self, input: &RayInput, scratch: &mut Scratch, samples: &mut u64) -> Vec4 {
        self.integrator
            .integrate(self.field, self.intervals, input, scratch, samples)
    }
}

/// The pixels of the tile `(x0, y0, x1, y1)` (row by row), eight rays at a time in packets of
/// 4×2 pixels, each ray from `input` clipped by `clip` to the stretch of its span from its
/// first to its last occupied block (the cell mask skips the empty space between).
fn packet_tile<F: Field>(
    integrator: &Integrator,
    field: &F,
    (x0, y0, x1, y1): (u32, u32, u32, u32),
    (input, clip): (
        &impl Fn(u32, u32) -> Option<RayInput>,
        &impl Fn(&IndexRay, Interval) -> Option<Interval>,
    ),
    samples: &mut u64,
) -> Vec<Vec4> {
    let tw = (x1 - x0) as usize;
    let mut pixels = vec![Vec4::ZERO; tw * (y1 - y0) as usize];
    let (pw, ph) = PACKET;
    let mut inputs: [Option<RayInput>; LANES] = [None; LANES];
    for ys in (y0..y1).step_by(ph as usize) {
        for xs in (x0..x1).step_by(pw as usize) {
            // Lane i's pixel, when it lies in the tile.
            let at = |i: usize| {
                let (x, y) = (xs + i as u32 % pw, ys + i as u32 / pw);
                (x < x1 && y < y1).then_some((x, y))
            };
            // All eight rays first, then their walks: the rays' arithmetic chains are
            // independent and overlap, which the walks' branches between them would prevent.
            // Filled and clipped in place: a packet's inputs are ~0.8 KB, which moving
            // between arrays costs more than computing them.
            for (i, slot) in inputs.iter_mut().enumerate() {
                *slot = at(i).and_then(|(x, y)| input(x, y));
            }
            for slot in &mut inputs {
                if let Some(ray) = slot {
                    match clip(&ray.ray, ray.span) {
                        Some(span) => ray.span = span,
                        None => *slot = None,
                    }
                }
            }
            let c = integrator.integrate_packet(field, &inputs, samples);
            for (i, c) in c.into_iter().enumerate() {
                if let Some((x, y)) = at(i) {
                    pixels[(y - y0) as usize * tw + (x - x0) as usize] = c;
                }
            }
        }
    }
    pixels
}
