//! How level of detail changes the image: renders a store at several camera distances with
//! `render.lod` 0 and `auto`, and prints, per distance, the PSNR of the `auto` image
//! against the level-0 one, the bytes each read, and how many bricks took each level;
//! writes an SVG of PSNR and bytes against distance.
//!
//! `cargo run --release -p voxcast-zarr --example lod_psnr -- STORE OUT.svg [SIZE] [SCENE.json]`

use std::fmt::Write as _;
use std::path::Path;
use std::sync::Arc;

use voxcast::brick::{BrickCache, BrickSource};
use voxcast::image::psnr;
use voxcast::scene::Lod;
use voxcast::{Renderer, Scene};
use voxcast_zarr::{LevelSource, Store};

const DISTANCES: [f64; 6] = [1.0, 1.5, 2.0, 3.0, 4.5, 6.0];

struct Row {
    distance: f64,
    psnr: f64,
    fine_bytes: u64,
    auto_bytes: u64,
    levels: Vec<usize>,
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [store_path, out, rest @ ..] = args.as_slice() else {
        return Err("usage: lod_psnr STORE OUT.svg [SIZE] [SCENE.json]".into());
    };
    let size: u32 = rest.first().map_or(Ok(256), |s| s.parse())?;
    let store = Store::open(Path::new(store_path))?;
    let mut base = match rest.get(1) {
        Some(scene) => Scene::load(Path::new(scene))?,
        None => Scene::from_json(
            &format!(
                r#"{{"volume": {{"source": "{store_path}"}},
                    "transfer_function": {{"preset": "marschner-lobb"}},
                    "render": {{"shading": {{"enabled": true}}}}}}"#
            ),
            Path::new("."),
        )?,
    };
    base.image.width = size;
    base.image.height = size;
    let mut rows = Vec::new();
    println!("distance  psnr_db  level0_bytes  auto_bytes  bricks_per_level");
    for distance in DISTANCES {
        let mut s = base.clone();
        s.camera.distance_factor = distance;
        let render =
            |lod: Lod| -> Result<(voxcast::Image, u64, Vec<u8>), Box<dyn std::error::Error>> {
                let mut s = s.clone();
                s.render.lod = lod;
                let sources = store
                    .levels
                    .iter()
                    .map(|l| Ok(Arc::new(LevelSource::new(l.clone())?) as Arc<dyn BrickSource>))
                    .collect::<voxcast::Result<Vec<_>>>()?;
                let cache = BrickCache::new_levels(sources, 64, s.render.interpolation, 4 << 30)?;
                let r = Renderer::new_bricked(&s, Arc::new(cache), 0)?;
                let image = r.render_bricked(None, None)?.ok_or("cancelled")?.image;
                let bytes = r.brick_cache().ok_or("no cache")?.stats().read_bytes;
                Ok((image, bytes, r.lod_levels().unwrap_or_default()))
            };
        let (fine, fine_bytes, _) = render(Lod::Level(0))?;
        let (coarse, auto_bytes, choice) = render(Lod::Auto)?;
        let mut levels = vec![0usize; store.levels.len()];
        for l in choice {
            levels[l as usize] += 1;
        }
        let row = Row {
            distance,
            psnr: psnr(&fine, &coarse),
            fine_bytes,
            auto_bytes,
            levels,
        };
        println!(
            "{:8.1}  {:7.1}  {:12}  {:10}  {:?}",
            row.distance, row.psnr, row.fine_bytes, row.auto_bytes, row.levels
        );
        rows.push(row);
    }
    std::fs::write(out, svg(&rows, store_path, size))?;
    Ok(())
}

/// PSNR (left axis) and the bytes `auto` read as a share of level 0's (right axis) against
/// the camera's distance factor.
fn svg(rows: &[Row], store: &str, size: u32) -> String {
    let (w, h, left, right, top, bottom) = (560.0, 300.0, 60.0, 60.0, 40.0, 50.0);
    let (pw, ph) = (w - left - right, h - top - bottom);
    let dmax = DISTANCES[DISTANCES.len() - 1];
    let x = |d: f64| left + (d - DISTANCES[0]) / (dmax - DISTANCES[0]) * pw;
    let finite: Vec<f64> = rows
        .iter()
        .map(|r| r.psnr)
        .filter(|p| p.is_finite())
        .collect();
    let pmax = finite.iter().cloned().fold(40.0, f64::max).ceil();
    let pmin = finite
        .iter()
        .cloned()
        .fold(pmax, f64::min)
        .min(20.0)
        .floor();
    let yp = |p: f64| top + (1.0 - (p.min(pmax) - pmin) / (pmax - pmin)) * ph;
    let yb = |share: f64| top + (1.0 - share) * ph;
    let mut s = String::new();
    let _ = write!(
        s,
        r##"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" font-family="sans-serif" font-size="12">
<rect width="100%" height="100%" fill="white"/>
<text x="{}" y="20" text-anchor="middle" font-size="13">render.lod auto against level 0: {} at {size}²</text>
<line x1="{left}" y1="{}" x2="{}" y2="{}" stroke="black"/>
<line x1="{left}" y1="{top}" x2="{left}" y2="{}" stroke="black"/>
<line x1="{}" y1="{top}" x2="{}" y2="{}" stroke="black"/>
"##,
        w / 2.0,
        Path::new(store)
            .file_name()
            .map_or(store.into(), |n| n.to_string_lossy()),
        top + ph,
        left + pw,
        top + ph,
        top + ph,
        left + pw,
        left + pw,
        top + ph
    );
    for d in DISTANCES {
        let _ = writeln!(
            s,
            r#"<text x="{:.1}" y="{:.1}" text-anchor="middle">{d}</text>"#,
            x(d),
            top + ph + 16.0
        );
    }
    let _ = writeln!(
        s,
        r#"<text x="{:.1}" y="{:.1}" text-anchor="middle">camera distance (× the volume's diagonal)</text>"#,
        left + pw / 2.0,
        h - 10.0
    );
    let step = ((pmax - pmin) / 5.0).ceil().max(1.0);
    let mut p = pmin;
    while p <= pmax {
        let _ = writeln!(
            s,
            r##"<text x="{:.1}" y="{:.1}" text-anchor="end" fill="#1f5fbf">{p} dB</text>"##,
            left - 6.0,
            yp(p) + 4.0
        );
        p += step;
    }
    for share in [0.0, 0.25, 0.5, 0.75, 1.0] {
        let _ = writeln!(
            s,
            r##"<text x="{:.1}" y="{:.1}" fill="#c0501f">{:.0} %</text>"##,
            left + pw + 6.0,
            yb(share) + 4.0,
            share * 100.0
        );
    }
    let line = |pts: Vec<(f64, f64)>, colour: &str| {
        let p: Vec<String> = pts.iter().map(|(a, b)| format!("{a:.1},{b:.1}")).collect();
        let mut out = format!(
            r#"<polyline fill="none" stroke="{colour}" stroke-width="2" points="{}"/>"#,
            p.join(" ")
        );
        for (a, b) in pts {
            let _ = write!(
                out,
                r#"<circle cx="{a:.1}" cy="{b:.1}" r="3" fill="{colour}"/>"#
            );
        }
        out
    };
    let _ = writeln!(
        s,
        "{}",
        line(
            rows.iter().map(|r| (x(r.distance), yp(r.psnr))).collect(),
            "#1f5fbf"
        )
    );
    let _ = writeln!(
        s,
        "{}",
        line(
            rows.iter()
                .map(|r| (
                    x(r.distance),
                    yb(r.auto_bytes as f64 / r.fine_bytes.max(1) as f64)
                ))
                .collect(),
            "#c0501f"
        )
    );
    let _ = writeln!(
        s,
        r##"<text x="{:.1}" y="{:.1}" fill="#1f5fbf">PSNR vs level 0 (∞ drawn at the top)</text>
<text x="{:.1}" y="{:.1}" fill="#c0501f">bytes read, share of level 0's</text>
</svg>"##,
        left + 10.0,
        top + 14.0,
        left + 10.0,
        top + 30.0
    );
    s
}
