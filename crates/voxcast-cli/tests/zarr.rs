//! OME-Zarr stores on the command line: generate, info, convert both ways, and a scene that
//! names a store renders the same image as the same volume held in a file.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn voxcast(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_voxcast"))
        .args(args)
        .output()
        .expect("voxcast runs")
}

fn ok(args: &[&str]) -> String {
    let o = voxcast(args);
    assert!(
        o.status.success(),
        "voxcast {args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("voxcast-cli-zarr-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn generate_info_convert_and_render_a_store() {
    let store = tmp("ml.ome.zarr");
    ok(&[
        "generate",
        "marschner-lobb",
        "--dims",
        "41,41,41",
        "--dtype",
        "uint16",
        "--chunk",
        "16",
        "-o",
        s(&store),
    ]);
    let info: serde_json::Value =
        serde_json::from_str(&ok(&["info", s(&store), "--json"])).unwrap();
    let levels = info["levels"].as_array().unwrap();
    assert_eq!(levels.len(), 3, "41 → 21 → 11 (≤ 16: one chunk)");
    assert_eq!(levels[1]["dims"], serde_json::json!([21, 21, 21]));
    assert_eq!(levels[0]["summary"], "stored");
    assert_eq!(levels[0]["max"].as_f64(), Some(65535.0));

    // Export level 0 and level 1; then the NRRD back into a store (NGFF 0.5, blosc).
    let nrrd = tmp("ml.nrrd");
    ok(&["convert", s(&store), s(&nrrd)]);
    let coarse = tmp("ml-1.npy");
    ok(&["convert", s(&store), s(&coarse), "--level", "1"]);
    let npy_info: serde_json::Value =
        serde_json::from_str(&ok(&["info", s(&coarse), "--json"])).unwrap();
    assert_eq!(npy_info["dims"], serde_json::json!([21, 21, 21]));
    let again = tmp("again.ome.zarr");
    ok(&[
        "convert",
        s(&nrrd),
        s(&again),
        "--ngff",
        "0.5",
        "--codec",
        "blosc",
        "--chunk",
        "8",
    ]);
    let again_info: serde_json::Value =
        serde_json::from_str(&ok(&["info", s(&again), "--json"])).unwrap();
    assert_eq!(again_info["format"], "OME-Zarr (NGFF 0.5)");
    assert_eq!(again_info["levels"][0]["min"], levels[0]["min"]);

    // A scene naming the store renders what the same scene naming the NRRD renders.
    let scene = |source: &Path| {
        let p = tmp(&format!(
            "{}.json",
            source.file_name().unwrap().to_string_lossy()
        ));
        let doc = serde_json::json!({
            "volume": {"source": s(source)},
            "transfer_function": {"preset": "marschner-lobb"},
            "image": {"width": 48, "height": 48}
        });
        std::fs::write(&p, doc.to_string()).unwrap();
        p
    };
    let (a, b) = (tmp("from-store.png"), tmp("from-nrrd.png"));
    ok(&["render", s(&scene(&store)), "-o", s(&a)]);
    ok(&["render", s(&scene(&nrrd)), "-o", s(&b)]);
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
}

#[test]
fn bad_store_arguments_fail_clearly() {
    let store = tmp("tiny.ome.zarr");
    ok(&[
        "generate",
        "sphere-shell",
        "--dims",
        "16,16,16",
        "--dtype",
        "uint8",
        "-o",
        s(&store),
    ]);
    let o = voxcast(&["convert", s(&store), s(&tmp("x.nrrd")), "--level", "9"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("no level 9"));
    let o = voxcast(&[
        "generate",
        "noise",
        "--dims",
        "8,8,8",
        "-o",
        s(&tmp("n.ome.zarr")),
    ]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("unknown signal"));
    let o = voxcast(&[
        "generate",
        "sparse-blobs",
        "--dims",
        "8,8",
        "-o",
        s(&tmp("n.ome.zarr")),
    ]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("X,Y,Z"));
    let o = voxcast(&[
        "convert",
        s(&store),
        s(&tmp("y.nrrd")),
        "--memory-budget",
        "1KiB",
    ]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("coarser level"));
}

#[test]
fn a_store_renders_and_benches_from_bricks_as_from_memory() {
    let store = tmp("bricks.ome.zarr");
    ok(&[
        "generate",
        "marschner-lobb",
        "--dims",
        "40,36,44",
        "--dtype",
        "uint16",
        "--chunk",
        "16",
        "-o",
        s(&store),
    ]);
    let (whole, bricked) = (tmp("whole.png"), tmp("bricked.png"));
    let common = ["--size", "48x40", "--threads", "2"];
    let mut args = vec!["render", s(&store), "-o", s(&whole)];
    args.extend(common);
    ok(&args);
    let mut args = vec!["render", s(&store), "-o", s(&bricked), "--bricked"];
    args.extend(common);
    ok(&args);
    assert_eq!(
        std::fs::read(&whole).unwrap(),
        std::fs::read(&bricked).unwrap(),
        "a store rendered from bricks is the in-memory image, byte for byte"
    );
    let json = tmp("bricked-bench.json");
    let mut args = vec![
        "bench",
        s(&store),
        "--bricked",
        "--frames",
        "1",
        "--json",
        s(&json),
    ];
    args.extend(common);
    let text = ok(&args);
    assert!(text.contains("kernel=bricked"), "{text}");
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(report["kernel"], "bricked");
    assert!(
        report["peak_rss_bytes"].as_u64().unwrap_or(0) > 0,
        "{report}"
    );
}
