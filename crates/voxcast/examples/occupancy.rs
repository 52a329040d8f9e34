//! Times the empty-space-skipping structures on a large volume: macrocell bounds (once per
//! volume and filter) and the occupancy rebuild after a transfer-function change.
//!
//!     cargo run --release --example occupancy [SIZE]      # default 512 (a 512³ uint16 volume)

use std::time::Instant;

use voxcast::accel::{Macrocells, Occupancy, Visibility};
use voxcast::sample::Interpolation;
use voxcast::synthetic::Generator;
use voxcast::transfer::{Lut, TfSpace, TransferFunction};
use voxcast::{with_voxels, VoxelType};

fn main() -> voxcast::Result<()> {
    let n: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(512);
    let t = Instant::now();
    let volume = Generator::MarschnerLobb.generate([n; 3], VoxelType::U16)?;
    println!(
        "{n}³ uint16 Marschner–Lobb: generated in {:.0} ms ({} MiB)",
        t.elapsed().as_secs_f64() * 1e3,
        volume.bytes() >> 20
    );
    let dims = volume.grid().dims;
    let t = Instant::now();
    let cells = with_voxels!(volume.data(), |v| Macrocells::build(
        v,
        dims,
        Interpolation::Trilinear
    ));
    println!(
        "macrocells: {} blocks ({} KiB) in {:.1} ms",
        cells.len(),
        cells.bytes() >> 10,
        t.elapsed().as_secs_f64() * 1e3
    );
    let mut times = Vec::new();
    for i in 0..20 {
        // A window sliding over the value range, as a user drags a transfer-function point.
        let centre = 0.2 + 0.03 * i as f64;
        let tf = TransferFunction {
            space: TfSpace::Normalized,
            opacity: vec![(centre - 0.05, 0.0), (centre, 0.3), (centre + 0.05, 0.0)],
            color: vec![(0.0, [1.0; 3])],
            unit_distance: 1.0,
            gradient_opacity: None,
        };
        let t = Instant::now();
        let lut = Lut::new(&tf, volume.range(), 0.5);
        let occupancy = Occupancy::build(&cells, Visibility::Opacity(&lut));
        times.push(t.elapsed().as_secs_f64() * 1e3);
        if i == 0 {
            println!(
                "occupancy fill for a 10%-wide window: {:.1}%",
                occupancy.fill() * 100.0
            );
        }
    }
    times.sort_by(f64::total_cmp);
    println!(
        "transfer-function change (table + occupancy), 20 rebuilds: median {:.2} ms, max {:.2} ms",
        times[10], times[19]
    );
    Ok(())
}
