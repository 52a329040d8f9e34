//! A frame in tiles over the thread pool: each tile's rays one at a time, or eight at a time
//! (4×2-pixel packets) where the integrator can take them.

use std::sync::atomic::{AtomicUsize, Ordering};

use glam::Vec4;
use rayon::prelude::*;

use super::{Frame, Progress, Renderer};
use crate::accel::DepthBounds;
use crate::image::Image;
use crate::integrate::{Integrator, RayInput, Scratch, LANES};
use crate::interval::IntervalIterator;
use crate::sample::Field;

/// Tile edge in pixels: 256 tiles for a 512² image balance the threads; 32 measured 2–3%
/// faster than 16 and 8 on ml256-composite (neighbouring rays share cache lines).
const TILE: u32 = 32;

/// The pixels of a packet, width × height = [`LANES`]: 4×2 measured 8–15% faster than 8×1 on
/// ml256-shaded and -composite (the lanes' gathers share more cache lines).
const PACKET: (u32, u32) = (4, 2);

impl Renderer {
    /// Renders a frame with `field` and `intervals`, rays clipped to PARC's `bounds`.
    pub(super) fn render_with<F: Field, I: IntervalIterator>(
        &self,
        field: &F,
        intervals: &I,
        bounds: Option<&DepthBounds>,
        progress: Option<Progress>,
    ) -> Frame {
        let (w, h) = (self.camera.width, self.camera.height);
        let tiles_x = w.div_ceil(TILE);
        let tiles = (tiles_x * h.div_ceil(TILE)) as usize;
        let integrator = self.integrator();
        let packets = self.packets && integrator.packets(field);
        let done = AtomicUsize::new(0);
        let rendered: Vec<(Vec<Vec4>, u64)> = self.pool.install(|| {
            (0..tiles)
                .into_par_iter()
                .map_init(Scratch::default, |scratch, tile| {
                    let (tx, ty) = (tile as u32 % tiles_x, tile as u32 / tiles_x);
                    let (x0, y0) = (tx * TILE, ty * TILE);
                    let (x1, y1) = ((x0 + TILE).min(w), (y0 + TILE).min(h));
                    let mut samples = 0u64;
                    let input = |x: u32, y: u32| {
                        let mut input = self.ray_input(x, y)?;
                        if let Some(b) = bounds {
                            input.span = b.span(x, y, input.length);
                            if !(input.span.t0 < input.span.t1) {
                                return None;
                            }
                        }
                        Some(input)
                    };
                    let pixels = if packets {
                        let clipped = |x: u32, y: u32| {
                            let mut input = input(x, y)?;
                            input.span = intervals.bounds(&input.ray, input.span)?;
                            Some(input)
                        };
                        let rect = (x0, y0, x1, y1);
                        packet_tile(&integrator, field, rect, &clipped, &mut samples)
                    } else {
                        let mut pixels = Vec::with_capacity(((x1 - x0) * (y1 - y0)) as usize);
                        for y in y0..y1 {
                            for x in x0..x1 {
                                let c = match input(x, y) {
                                    Some(input) => integrator.integrate(
                                        field,
                                        intervals,
                                        &input,
                                        scratch,
                                        &mut samples,
                                    ),
                                    None => Vec4::ZERO,
                                };
                                pixels.push(c);
                            }
                        }
                        pixels
                    };
                    if let Some(p) = progress {
                        p(done.fetch_add(1, Ordering::Relaxed) + 1, tiles);
                    }
                    (pixels, samples)
                })
                .collect()
        });
        let mut image = Image::new(w, h);
        let mut samples = 0;
        for (tile, (pixels, n)) in rendered.into_iter().enumerate() {
            samples += n;
            let (tx, ty) = (tile as u32 % tiles_x, tile as u32 / tiles_x);
            let (x0, y0) = (tx * TILE, ty * TILE);
            let tw = (x0 + TILE).min(w) - x0;
            for (r, row) in pixels.chunks(tw as usize).enumerate() {
                let start = ((y0 + r as u32) * w + x0) as usize;
                image.pixels[start..start + tw as usize].copy_from_slice(row);
            }
        }
        Frame { image, samples }
    }
}

/// The pixels of the tile `(x0, y0, x1, y1)` (row by row), eight rays at a time in packets of
/// 4×2 pixels, each ray clipped by `input` to the stretch from its first to its last occupied
/// block (the cell mask skips the empty space between).
fn packet_tile<F: Field>(
    integrator: &Integrator,
    field: &F,
    (x0, y0, x1, y1): (u32, u32, u32, u32),
    input: &impl Fn(u32, u32) -> Option<RayInput>,
    samples: &mut u64,
) -> Vec<Vec4> {
    let tw = (x1 - x0) as usize;
    let mut pixels = vec![Vec4::ZERO; tw * (y1 - y0) as usize];
    let (pw, ph) = PACKET;
    for ys in (y0..y1).step_by(ph as usize) {
        for xs in (x0..x1).step_by(pw as usize) {
            // Lane i's pixel, when it lies in the tile.
            let at = |i: usize| {
                let (x, y) = (xs + i as u32 % pw, ys + i as u32 / pw);
                (x < x1 && y < y1).then_some((x, y))
            };
            let inputs: [Option<RayInput>; LANES] =
                std::array::from_fn(|i| at(i).and_then(|(x, y)| input(x, y)));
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
