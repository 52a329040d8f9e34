//! Rendering a portion of a volume (see [`crate::portion`]): the whole volume's rays and
//! lattice over the portion's box, into a partial image that combines with the others'.

use std::sync::Arc;

use glam::Vec4;

use super::tiles::TileTracer;
use super::{Progress, Renderer};
use crate::error::{Error, Result};
use crate::image::Image;
use crate::integrate::{Integrator, RayInput, Scratch};
use crate::interval::{IntervalIterator, WholeRay};
use crate::portion::{Combine, PartialImage, Portion};
use crate::sample::{
    BSplineKernel, CatmullRomKernel, Cubic, Field, Interpolation, Nearest, Trilinear,
};
use crate::scene::Scene;
use crate::volume::Volume;
use crate::with_voxels;

impl Renderer {
    /// A renderer for `portion` of a volume: `volume` holds the portion's grid points
    /// ([`crate::portion::held`]), `scene` is the whole volume's scene. Classification is
    /// over the whole volume's value range, so every portion classifies alike.
    pub fn new_portion(
        scene: &Scene,
        volume: Arc<Volume>,
        portion: Portion,
        threads: usize,
    ) -> Result<Renderer> {
        if let Some((key, why)) = crate::portion::unsupported(scene) {
            return Err(Error::invalid(key, why));
        }
        portion.check_local(&volume)?;
        let range = portion.whole().range();
        let volume = match Arc::try_unwrap(volume) {
            Ok(v) => v,
            Err(shared) => (*shared).clone(),
        };
        let volume = Arc::new(volume.with_range(range)?);
        Renderer::build(scene, volume, Some(portion), threads)
    }

    /// The portion this renderer draws, if it draws only part of a volume.
    pub fn portion(&self) -> Option<&Portion> {
        self.portion.as_ref()
    }

    /// Renders this renderer's share of a frame, to be combined with the other portions'
    /// (for a renderer of a whole volume, the whole frame's): opacity-weighted colours in
    /// the composite and isosurface modes, projection values in the others.
    pub fn render_partial(&self, progress: Option<Progress>) -> PartialImage {
        let combine = Combine::of(self.scene.render.mode);
        let (width, height) = (self.camera.width, self.camera.height);
        match combine {
            Combine::Over => {
                let frame = self.render(progress);
                PartialImage {
                    width,
                    height,
                    combine,
                    pixels: frame.image.pixels,
                    samples: frame.samples,
                }
            }
            Combine::Projection => {
                let integrator = self.integrator();
                let frame = with_field!(self, |field| {
                    let tracer = ProjectionTracer {
                        integrator,
                        field,
                        intervals: &WholeRay,
                    };
                    self.render_tiles(&tracer, None, progress, None)
                })
                .expect("a frame without a cancel flag always completes");
                // Rays that miss the box are zero pixels: make them "nothing seen" (±∞
                // extremes), which change no maximum of negative values either.
                let empty = combine.empty();
                let pixels = frame
                    .image
                    .pixels
                    .into_iter()
                    .map(|p| if p.w > 0.0 { p } else { empty })
                    .collect();
                PartialImage {
                    width,
                    height,
                    combine,
                    pixels,
                    samples: frame.samples,
                }
            }
        }
    }

    /// The image of `partial` once every portion's pixels are combined into it.
    pub fn finish_partial(&self, partial: PartialImage) -> Image {
        let (width, height) = (partial.width, partial.height);
        match partial.combine {
            Combine::Over => Image {
                width,
                height,
                pixels: partial.pixels,
            },
            Combine::Projection => {
                let integrator = self.integrator();
                Image {
                    width,
                    height,
                    pixels: partial
                        .pixels
                        .iter()
                        .map(|&p| integrator.show_projection(p))
                        .collect(),
                }
            }
        }
    }
}

/// Projection rays, their values not yet shown (MIP, MinIP and average partial pixels).
struct ProjectionTracer<'a, F, I> {
    integrator: Integrator<'a>,
    field: &'a F,
    intervals: &'a I,
}

impl<F: Field, I: IntervalIterator> TileTracer for ProjectionTracer<'_, F, I> {
    fn ray(&self, input: &RayInput, scratch: &mut Scratch, samples: &mut u64) -> Vec4 {
        self.integrator
            .projection(self.field, self.intervals, input, scratch, samples)
            .to_vec4()
    }
}

#[cfg(test)]
#[path = "portion_tests.rs"]
mod tests;
