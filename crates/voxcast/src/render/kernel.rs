//! Which inner loop a frame runs, and the CPU features it was chosen from: what a benchmark
//! records next to its figures, since the same scene runs different code on different CPUs.

use super::Renderer;
use crate::integrate::Integrator;
use crate::sample::{
    BSplineKernel, CatmullRomKernel, Cubic, Field, Interpolation, Nearest, Trilinear,
};
use crate::scene::{Compositing, Mode};
use crate::transfer::Classification;
use crate::with_voxels;

/// The inner loop frames run with (see [`Renderer::kernel`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kernel {
    /// Eight neighbouring rays in the lanes of AVX2 registers (`integrate/packet.rs`).
    PacketsAvx2,
    /// One ray at a time, eight of its samples per AVX2 reconstruction (`integrate/runs.rs`).
    RunsAvx2,
    /// One ray at a time, one sample at a time (portable: SSE2 on x86-64, NEON-free aarch64).
    Scalar,
    /// One sample at a time through the brick cache's field (`brick/field.rs`): volumes read
    /// from bricks.
    Bricked,
}

impl Kernel {
    /// A short name for reports: `packets-avx2`, `runs-avx2`, `scalar`, `bricked`.
    pub fn name(self) -> &'static str {
        match self {
            Kernel::PacketsAvx2 => "packets-avx2",
            Kernel::RunsAvx2 => "runs-avx2",
            Kernel::Scalar => "scalar",
            Kernel::Bricked => "bricked",
        }
    }
}

impl Renderer {
    /// The inner loop this renderer's frames run: packets where [`Renderer::packets_active`],
    /// else the eight-sample runs for post-classified front-to-back compositing when the CPU
    /// has AVX2 (and `VOXCAST_SIMD` is not `off`) and the filter has a vector path, else the
    /// portable one-sample loop (MIP, MinIP, average, isosurfaces, pre-integration, …).
    pub fn kernel(&self) -> Kernel {
        // A bricked renderer's volume holds no voxels: its frames sample through the bricks.
        if self.bricks.is_some() {
            return Kernel::Bricked;
        }
        if self.packets_active() {
            return Kernel::PacketsAvx2;
        }
        let it: Integrator = self.integrator();
        let runs = it.mode == Mode::Composite
            && it.compositing == Compositing::FrontToBack
            && it.classification == Classification::Post
            && it.roulette.is_none()
            && it.lossy.is_none()
            && crate::sample::simd_enabled()
            && with_field!(self, |field| field.vector_lanes());
        if runs {
            Kernel::RunsAvx2
        } else {
            Kernel::Scalar
        }
    }
}

/// The SIMD extensions of this CPU that matter to the kernels, as detected at run time
/// (x86-64: `sse2` … `avx512f`, with `avx2` the one the vector kernels need; aarch64: `neon`).
pub fn cpu_features() -> Vec<&'static str> {
    #[allow(unused_mut)]
    let mut found = Vec::new();
    #[cfg(target_arch = "x86_64")]
    {
        macro_rules! probe {
            ($($f:tt),*) => {$(
                if std::arch::is_x86_feature_detected!($f) {
                    found.push($f);
                }
            )*};
        }
        probe!("sse2", "sse4.1", "avx", "avx2", "fma", "avx512f");
    }
    #[cfg(target_arch = "aarch64")]
    {
        if std::arch::is_aarch64_feature_detected!("neon") {
            found.push("neon");
        }
    }
    found
}
