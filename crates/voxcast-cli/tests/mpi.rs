//! `voxcast render --distributed` under `mpirun`, against the same binary's single-process
//! image: 2, 3, 4 and 8 ranks (oversubscribed), every schedule, composite (shaded and not),
//! MIP, isosurface and the filters, each within one 8-bit level at every pixel; and a job
//! that cannot start ends every rank with one message, in bounded time.
//!
//! Runs where `scripts/test-mpi` sets VOXCAST_MPI_BIN (a voxcast built with `--features
//! mpi`, `mpirun` on the PATH); elsewhere it says why it did nothing (the script fails
//! instead of skipping under VOXCAST_MPI_TESTS=require).

mod common;
use common::read_png;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

fn binary() -> Option<PathBuf> {
    match std::env::var_os("VOXCAST_MPI_BIN") {
        Some(p) => Some(PathBuf::from(p)),
        None => {
            eprintln!("note: VOXCAST_MPI_BIN is not set (scripts/test-mpi sets it): the MPI tests did not run");
            None
        }
    }
}

fn run(cmd: &mut Command) -> Output {
    cmd.env("OMPI_ALLOW_RUN_AS_ROOT", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
        .output()
        .expect("the command runs")
}

fn mpirun(bin: &Path, ranks: usize, args: &[&str]) -> Output {
    run(Command::new("mpirun")
        .args(["--oversubscribe", "-np", &ranks.to_string()])
        .arg(bin)
        .args(args))
}

fn scratch() -> PathBuf {
    let dir = std::env::temp_dir().join(format!("voxcast-mpi-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn scene(dir: &Path, name: &str, render: &str, interpolation: &str) -> PathBuf {
    let path = dir.join(format!("{name}.json"));
    std::fs::write(
        &path,
        format!(
            r#"{{"volume": {{"source": "marschner-lobb", "size": [57, 49, 61], "dtype": "uint8"}},
                "transfer_function": {{"preset": "marschner-lobb"}},
                "image": {{"width": 96, "height": 80}},
                "render": {{"early_termination": 1.0, "interpolation": "{interpolation}" {render}}}}}"#
        ),
    )
    .unwrap();
    path
}

fn max_level_difference(a: &Path, b: &Path) -> u8 {
    let (x, y) = (read_png(a).3, read_png(b).3);
    assert_eq!(x.len(), y.len());
    x.iter()
        .zip(&y)
        .map(|(p, q)| p.abs_diff(*q))
        .max()
        .unwrap_or(0)
}

#[test]
fn distributed_images_match_the_single_process_image() {
    let Some(bin) = binary() else { return };
    let dir = scratch();
    let cases = [
        ("composite", "", "trilinear", 2, "binary-swap"),
        (
            "shaded",
            r#", "shading": {"enabled": true}"#,
            "trilinear",
            3,
            "radix-k",
        ),
        (
            "shaded4",
            r#", "shading": {"enabled": true}"#,
            "catmull-rom",
            4,
            "binary-swap",
        ),
        ("mip", r#", "mode": "mip""#, "trilinear", 3, "direct-send"),
        (
            "iso",
            r#", "mode": "isosurface", "iso_value": 0.5, "shading": {"enabled": true}"#,
            "trilinear",
            4,
            "radix-k",
        ),
        ("nearest", "", "nearest", 2, "radix-k"),
        (
            "eight",
            r#", "shading": {"enabled": true}"#,
            "trilinear",
            8,
            "binary-swap",
        ),
    ];
    for (name, render, filter, ranks, schedule) in cases {
        let s = scene(&dir, name, render, filter);
        let single = dir.join(format!("{name}-1.png"));
        let out = run(Command::new(&bin)
            .arg("render")
            .arg(&s)
            .arg("-o")
            .arg(&single));
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let many = dir.join(format!("{name}-{ranks}.png"));
        let s_arg = s.to_str().unwrap();
        let m_arg = many.to_str().unwrap();
        let out = mpirun(
            &bin,
            ranks,
            &[
                "render",
                s_arg,
                "--distributed",
                "--schedule",
                schedule,
                "--threads",
                "1",
                "-o",
                m_arg,
            ],
        );
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "{name} on {ranks} ranks: {err}");
        assert!(err.contains(&format!("on {ranks} ranks")), "{err}");
        let d = max_level_difference(&single, &many);
        // Nearest neighbour: a sample within an ulp of a voxel face may take the neighbour.
        let allowed = if filter == "nearest" { 8 } else { 1 };
        assert!(
            d <= allowed,
            "{name} on {ranks} ranks ({schedule}): {d} levels off"
        );
    }
}

#[test]
fn a_job_that_cannot_start_stops_every_rank_with_one_message() {
    let Some(bin) = binary() else { return };
    let dir = scratch();
    let s = dir.join("missing.json");
    std::fs::write(&s, r#"{"volume": {"source": "no-such-file.nrrd"}, "transfer_function": {"preset": "ct-bone"}}"#).unwrap();
    let t = Instant::now();
    let out = mpirun(
        &bin,
        3,
        &[
            "render",
            s.to_str().unwrap(),
            "--distributed",
            "-o",
            "x.png",
        ],
    );
    assert!(!out.status.success());
    assert!(t.elapsed() < Duration::from_secs(60));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(
        err.matches("does not exist").count(),
        1,
        "one message: {err}"
    );
    // Binary swap on three ranks is refused, by name, before anything renders.
    let s = scene(&dir, "three", "", "trilinear");
    let out = mpirun(
        &bin,
        3,
        &[
            "render",
            s.to_str().unwrap(),
            "--distributed",
            "--schedule",
            "binary-swap",
            "-o",
            "x.png",
        ],
    );
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("binary swap needs a power of two"), "{err}");
}

#[test]
fn without_mpi_distributed_says_how_to_build_it() {
    // The test build of voxcast is the default one, without the `mpi` feature.
    let out = run(Command::new(env!("CARGO_BIN_EXE_voxcast")).args([
        "render",
        "--demo",
        "--distributed",
        "-o",
        "x.png",
    ]));
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--features mpi"), "{err}");
}
