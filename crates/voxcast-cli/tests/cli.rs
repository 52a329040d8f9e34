//! The command line as a user meets it: the demo, scenes, the bench line, bad input.

mod common;
use common::read_png;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn voxcast(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_voxcast"))
        .args(args)
        .output()
        .expect("voxcast runs")
}

fn scenes() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../bench/scenes")
}

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("voxcast-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

#[test]
fn demo_renders_and_matches_its_golden_image() {
    let out = tmp("demo.png");
    let o = voxcast(&[
        "render",
        "--demo",
        "--size",
        "128x128",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (w, h, channels, pixels) = read_png(&out);
    assert_eq!(
        (w, h, channels),
        (128, 128, 3),
        "the demo composites over its background"
    );
    let golden = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden/demo-128.png");
    if std::env::var_os("VOXCAST_BLESS").is_some() {
        std::fs::copy(&out, &golden).unwrap();
    }
    let (_, _, _, want) = read_png(&golden);
    let diffs: Vec<i32> = pixels
        .iter()
        .zip(&want)
        .map(|(a, b)| (*a as i32 - *b as i32).abs())
        .collect();
    let max = *diffs.iter().max().unwrap();
    let mean = diffs.iter().sum::<i32>() as f64 / diffs.len() as f64;
    assert!(
        max <= 6 && mean < 0.5,
        "demo differs from its golden image: max {max}, mean {mean:.3} (VOXCAST_BLESS=1 to update)"
    );
    let lit = pixels
        .chunks(3)
        .filter(|p| p.iter().any(|&c| c > 40))
        .count();
    assert!(
        lit > 128 * 128 / 10,
        "the demo is not blank ({lit} lit pixels)"
    );
}

#[test]
fn every_benchmark_scene_renders() {
    for name in [
        "ml256-composite",
        "ml256-shaded",
        "ml256-mip",
        "ml41-iso",
        "ml41-trilinear",
        "ml41-tricubic",
    ] {
        let out = tmp(&format!("{name}.png"));
        let scene = scenes().join(format!("{name}.json"));
        let o = voxcast(&[
            "render",
            scene.to_str().unwrap(),
            "--size",
            "64x64",
            "-o",
            out.to_str().unwrap(),
        ]);
        assert!(
            o.status.success(),
            "{name}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let (w, h, channels, pixels) = read_png(&out);
        assert_eq!(
            (w, h, channels),
            (64, 64, 4),
            "{name}: straight-alpha RGBA by default"
        );
        assert!(
            pixels.chunks(4).any(|p| p[3] > 128),
            "{name}: something is opaque"
        );
        assert!(
            pixels.chunks(4).any(|p| p[3] == 0),
            "{name}: the corners stay transparent"
        );
    }
}

#[test]
fn bench_prints_its_machine_readable_line() {
    let json = tmp("bench.json");
    let scene = scenes().join("ml41-iso.json");
    let o = voxcast(&[
        "bench",
        scene.to_str().unwrap(),
        "--size",
        "48x48",
        "--frames",
        "3",
        "--warmup",
        "1",
        "--threads",
        "2",
        "--json",
        json.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    let last = stdout.lines().last().unwrap();
    let fields: Vec<&str> = last.split_whitespace().collect();
    assert_eq!(fields[0], "voxcast", "{last}");
    let keys: Vec<&str> = fields[1..]
        .iter()
        .map(|f| f.split('=').next().unwrap())
        .collect();
    assert_eq!(
        keys,
        ["median_ms", "min_ms", "frames", "Msamples_per_s"],
        "{last}"
    );
    assert!(fields[3] == "frames=3");
    for f in &fields[1..] {
        let v: f64 = f.split('=').nth(1).unwrap().parse().unwrap();
        assert!(v > 0.0, "{f}");
    }
    assert!(stdout.contains("samples_per_frame=") && stdout.contains("first_image_ms="));
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(report["frames"], 3);
    assert!(report["samples_per_frame"].as_u64().unwrap() > 0);
    // The machine and the code the figures came from.
    assert!(!report["cpu_model"].as_str().unwrap().is_empty());
    let features: Vec<&str> = report["cpu_features"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f.as_str().unwrap())
        .collect();
    if cfg!(target_arch = "x86_64") {
        assert!(features.contains(&"sse2"), "{features:?}");
    }
    // Isosurfaces run the one-sample loop on every CPU.
    assert_eq!(report["kernel"], "scalar");
    assert!(
        stdout.contains("kernel=scalar")
            && stdout.contains(&format!("features={}", features.join(","))),
        "{stdout}"
    );
}

#[test]
fn info_describes_the_volume() {
    let scene = scenes().join("ml41-iso.json");
    let o = voxcast(&["info", scene.to_str().unwrap(), "--json"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["dims"], serde_json::json!([41, 41, 41]));
    assert_eq!(v["dtype"], "float32");
    assert_eq!(v["bytes"], 41 * 41 * 41 * 4);
    assert!((v["spacing"][0].as_f64().unwrap() - 0.05).abs() < 1e-12);
}

#[test]
fn flags_override_the_scene() {
    let out = tmp("override.png");
    let saved = tmp("override.json");
    let scene = scenes().join("ml41-iso.json");
    let o = voxcast(&[
        "render",
        scene.to_str().unwrap(),
        "--size",
        "40x30",
        "--mode",
        "mip",
        "--interpolation",
        "catmull-rom",
        "--azimuth",
        "-30",
        "--step",
        "0.7",
        "--opaque",
        "-o",
        out.to_str().unwrap(),
        "--save-scene",
        saved.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (w, h, channels, _) = read_png(&out);
    assert_eq!((w, h, channels), (40, 30, 3));
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&saved).unwrap()).unwrap();
    assert_eq!(s["render"]["mode"], "mip");
    assert_eq!(s["render"]["interpolation"], "catmull-rom");
    assert_eq!(s["render"]["step"], 0.7);
    assert_eq!(s["camera"]["azimuth"], -30.0);
    let bad = voxcast(&[
        "render",
        scene.to_str().unwrap(),
        "--mode",
        "xray",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(!bad.status.success());
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(
        err.contains("--mode xray") && err.contains("unknown variant"),
        "{err}"
    );
}

/// Writes a variant of ml41-iso.json with `edit` applied and runs `voxcast render` on it.
fn render_edited(name: &str, edit: impl Fn(&mut serde_json::Value)) -> (bool, String) {
    let text = std::fs::read_to_string(scenes().join("ml41-iso.json")).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    edit(&mut v);
    let path = tmp(&format!("{name}.json"));
    std::fs::write(&path, serde_json::to_string(&v).unwrap()).unwrap();
    let o = voxcast(&[
        "render",
        path.to_str().unwrap(),
        "--size",
        "16x16",
        "-o",
        tmp(&format!("{name}.png")).to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(!err.contains("panicked"), "{name}: {err}");
    (o.status.success(), err)
}

#[test]
fn bad_scenes_name_the_key_and_fail_cleanly() {
    let cases: Vec<(&str, Box<dyn Fn(&mut serde_json::Value)>, &str)> = vec![
        (
            "unknown-mode",
            Box::new(|v| v["render"]["mode"] = "xray".into()),
            "render.mode",
        ),
        (
            "empty-opacity",
            Box::new(|v| v["transfer_function"]["opacity"] = serde_json::json!([])),
            "transfer_function.opacity",
        ),
        (
            "empty-color",
            Box::new(|v| v["transfer_function"]["color"] = serde_json::json!([])),
            "transfer_function.color",
        ),
        (
            "negative-step",
            Box::new(|v| v["render"]["step"] = (-0.5).into()),
            "render.step",
        ),
        (
            "zero-width",
            Box::new(|v| v["image"]["width"] = 0.into()),
            "image",
        ),
        (
            "missing-volume",
            Box::new(|v| {
                v.as_object_mut().unwrap().remove("volume");
            }),
            "volume",
        ),
        (
            "missing-file",
            Box::new(|v| v["volume"] = serde_json::json!({"source": "no-such-file.nrrd"})),
            "no-such-file.nrrd",
        ),
        (
            "unknown-key",
            Box::new(|v| v["render"]["stepp"] = 0.5.into()),
            "render.stepp",
        ),
        (
            "bad-type",
            Box::new(|v| v["render"]["step"] = "fast".into()),
            "render.step",
        ),
        (
            "nan-opacity",
            Box::new(|v| v["transfer_function"]["opacity"] = serde_json::json!([[0.0, 2.0]])),
            "transfer_function.opacity[0]",
        ),
        (
            "unknown-preset",
            Box::new(|v| v["transfer_function"] = serde_json::json!({"preset": "ct-lungs"})),
            "transfer_function.preset",
        ),
        (
            "iso-without-value",
            Box::new(|v| {
                v["render"].as_object_mut().unwrap().remove("iso_value");
            }),
            "render.iso_value",
        ),
        (
            "bad-dtype",
            Box::new(|v| v["volume"]["dtype"] = "complex64".into()),
            "volume.dtype",
        ),
        (
            "tiny-size",
            Box::new(|v| v["volume"]["size"] = serde_json::json!([1, 41, 41])),
            "volume.size",
        ),
    ];
    for (name, edit, key) in cases {
        let (ok, err) = render_edited(name, edit);
        assert!(!ok, "{name}: should fail");
        assert!(
            err.contains(key),
            "{name}: the message should name {key}: {err}"
        );
    }
    let o = voxcast(&["render", "/no/such/scene.json"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("/no/such/scene.json"));
}

#[test]
fn convert_round_trips_and_info_reads_files() {
    // A generated volume written by convert (from .npy written by numpy's layout rules),
    // read back by info: same dims, type and values.
    let npy = tmp("ramp.npy");
    {
        // [z, y, x] = [2, 3, 4] int16, C order: value = 100·z + 10·y + x.
        let mut bytes = Vec::new();
        let header = "{'descr': '<i2', 'fortran_order': False, 'shape': (2, 3, 4), }";
        let mut h = header.to_string();
        while (10 + h.len() + 1) % 64 != 0 {
            h.push(' ');
        }
        h.push('\n');
        bytes.extend_from_slice(b"\x93NUMPY\x01\x00");
        bytes.extend_from_slice(&(h.len() as u16).to_le_bytes());
        bytes.extend_from_slice(h.as_bytes());
        for z in 0..2i16 {
            for y in 0..3i16 {
                for x in 0..4i16 {
                    bytes.extend_from_slice(&(100 * z + 10 * y + x).to_le_bytes());
                }
            }
        }
        std::fs::write(&npy, bytes).unwrap();
    }
    for out in ["ramp.nrrd", "ramp.nii.gz"] {
        let out = tmp(out);
        let o = voxcast(&["convert", npy.to_str().unwrap(), out.to_str().unwrap()]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let o = voxcast(&["info", out.to_str().unwrap(), "--json"]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        assert_eq!(v["dims"], serde_json::json!([4, 3, 2]), "{out:?}");
        assert_eq!(v["dtype"], "int16");
        assert_eq!(v["min"], 0.0);
        assert_eq!(v["max"], 123.0);
        let mean = (0..2)
            .flat_map(|z| (0..3).flat_map(move |y| (0..4).map(move |x| 100 * z + 10 * y + x)))
            .sum::<i32>() as f64
            / 24.0;
        assert!((v["mean"].as_f64().unwrap() - mean).abs() < 1e-9);
        assert_eq!(v["affine_lps"].as_array().unwrap().len(), 4);
    }
    let refused = voxcast(&["convert", npy.to_str().unwrap(), npy.to_str().unwrap()]);
    assert!(
        !refused.status.success(),
        "convert never overwrites its input"
    );
}

#[test]
fn the_gpu_backend_renders_the_demo_like_the_cpu() {
    let (cpu, gpu) = (tmp("demo-cpu.png"), tmp("demo-gpu.png"));
    let render = |out: &Path, backend: &str| {
        voxcast(&[
            "render",
            "--demo",
            "--size",
            "96x80",
            "--backend",
            backend,
            "-o",
            out.to_str().unwrap(),
        ])
    };
    let o = render(&cpu, "cpu");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = render(&gpu, "gpu");
    let stderr = String::from_utf8_lossy(&o.stderr);
    if !o.status.success() {
        // No adapter at all: a clear error, and a failure only where CI demands the GPU.
        assert!(stderr.contains("no GPU adapter found"), "{stderr}");
        assert_ne!(
            std::env::var("VOXCAST_GPU_TESTS").as_deref(),
            Ok("require"),
            "{stderr}"
        );
        return;
    }
    assert!(stderr.contains("rendering on the GPU"), "{stderr}");
    let (_, _, _, a) = read_png(&cpu);
    let (_, _, _, b) = read_png(&gpu);
    let max = a.iter().zip(&b).map(|(x, y)| x.abs_diff(*y)).max().unwrap();
    assert!(max <= 3, "GPU and CPU demo differ by {max}/255");
}

#[test]
fn backend_auto_says_what_it_picked_and_a_bad_backend_is_named() {
    let out = tmp("demo-auto.png");
    let o = voxcast(&[
        "render",
        "--demo",
        "--size",
        "32",
        "--backend",
        "auto",
        "-o",
        out.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{stderr}");
    assert!(
        stderr.contains("rendering on the GPU") || stderr.contains("rendering on the CPU"),
        "auto must say which it picked: {stderr}"
    );
    let o = voxcast(&[
        "render",
        "--demo",
        "--backend",
        "quantum",
        "-o",
        out.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(stderr.contains("--backend quantum"), "{stderr}");
}

/// `voxcast view` prints a loopback URL with a 128-bit token, serves the page with it and
/// refuses it without; a non-loopback `--bind` warns, the unspecified address is refused.
#[test]
fn view_prints_a_tokened_loopback_url_and_serves_only_with_it() {
    use std::io::{BufRead, Read, Write};
    let mut child = Command::new(env!("CARGO_BIN_EXE_voxcast"))
        .args(["view", "--demo", "--size", "64", "--threads", "1"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let mut line = String::new();
    std::io::BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    let url = line.trim().to_string();
    let rest = url
        .strip_prefix("http://127.0.0.1:")
        .expect("a loopback URL");
    let (port, query) = rest.split_once("/?token=").expect("a token in the URL");
    assert_eq!(query.len(), 32);
    let get = |target: &str| {
        let mut s =
            std::net::TcpStream::connect(("127.0.0.1", port.parse::<u16>().unwrap())).unwrap();
        write!(
            s,
            "GET {target} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nConnection: close\r\n\r\n"
        )
        .unwrap();
        let mut out = String::new();
        s.read_to_string(&mut out).unwrap();
        out
    };
    let page = get(&format!("/?token={query}"));
    let refused = get("/?token=0123456789abcdef0123456789abcdef");
    child.kill().unwrap();
    let _ = child.wait();
    assert!(
        page.starts_with("HTTP/1.1 200"),
        "{}",
        &page[..40.min(page.len())]
    );
    assert!(page.contains("voxcast view"));
    assert!(refused.starts_with("HTTP/1.1 403"));
    let o = voxcast(&["view", "--demo", "--bind", "0.0.0.0"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--bind 0.0.0.0"));
}
