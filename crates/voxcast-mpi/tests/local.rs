//! Distributed frames on N ranks as threads of one process (the transport MPI replaces):
//! the composited image is the single renderer's, for every schedule, rank count and mode.

use std::sync::Arc;
use std::time::Duration;

use voxcast::synthetic::Generator;
use voxcast::{Image, Renderer, Scene, Volume, VoxelType};
use voxcast_mpi::frame::Generated;
use voxcast_mpi::{Error, LocalComm, Schedule, Source, Stats};

fn scene(json: &str) -> Scene {
    Scene::from_json(json, std::path::Path::new(".")).expect("a valid test scene")
}

fn ml(mode: &str, extra: &str) -> Scene {
    scene(&format!(
        r#"{{"volume": {{"source": "marschner-lobb", "size": [49, 41, 45], "dtype": "uint8"}},
            "transfer_function": {{"preset": "marschner-lobb"}},
            "image": {{"width": 64, "height": 48}},
            "render": {{"mode": "{mode}", "early_termination": 1.0 {extra}}}}}"#
    ))
}

fn single(scene: &Scene, source: &Generated) -> Image {
    let volume = source
        .generator
        .generate(source.size, source.dtype)
        .unwrap();
    Renderer::new(scene, Arc::new(volume), 2)
        .unwrap()
        .render(None)
        .image
}

/// Runs `scene` on `n` thread ranks; rank 0's image and stats, or the first rank's error.
fn distributed(
    scene: &Scene,
    source: &(dyn Source + Sync),
    n: usize,
    schedule: Schedule,
) -> Result<(Image, Vec<Stats>), Error> {
    let comms = LocalComm::group(n, Duration::from_secs(20));
    let results: Vec<_> = std::thread::scope(|s| {
        let handles: Vec<_> = comms
            .into_iter()
            .map(|comm| s.spawn(move || voxcast_mpi::render(&comm, scene, source, schedule, 1)))
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    let mut out = None;
    for (rank, r) in results.into_iter().enumerate() {
        match r? {
            Some(v) => {
                assert_eq!(rank, 0, "only rank 0 has the image");
                out = Some(v);
            }
            None => assert_ne!(rank, 0),
        }
    }
    Ok(out.expect("rank 0 returned the image"))
}

fn max_diff(a: &Image, b: &Image) -> f32 {
    a.pixels
        .iter()
        .zip(&b.pixels)
        .map(|(p, q)| (*p - *q).abs().max_element())
        .fold(0.0, f32::max)
}

fn ml_source() -> Generated {
    Generated {
        generator: Generator::MarschnerLobb,
        size: [49, 41, 45],
        dtype: VoxelType::U8,
    }
}

#[test]
fn every_schedule_and_rank_count_gives_the_single_image() {
    let s = ml("composite", "");
    let source = ml_source();
    let want = single(&s, &source);
    assert!(want.pixels.iter().any(|p| p.w > 0.2));
    for (schedule, ranks) in [
        (Schedule::BinarySwap, vec![1, 2, 4, 8]),
        (Schedule::RadixK(4), vec![3, 6, 8]),
        (Schedule::DirectSend, vec![2, 5]),
    ] {
        for n in ranks {
            let (image, stats) = distributed(&s, &source, n, schedule).unwrap();
            let d = max_diff(&want, &image);
            assert!(d <= 1.0 / 255.0, "{schedule:?} × {n}: {d}");
            assert_eq!(stats.len(), n);
            // No rank holds the whole volume: each box is a part of it.
            if n > 1 {
                for st in &stats {
                    let cells: usize = (0..3).map(|a| st.owned[1][a] - st.owned[0][a]).product();
                    assert!(cells < 48 * 40 * 44, "{schedule:?} × {n}: {:?}", st.owned);
                }
            }
        }
    }
}

#[test]
fn modes_and_shading_match_on_odd_rank_counts() {
    let source = ml_source();
    for (mode, extra) in [
        ("composite", r#", "shading": {"enabled": true}"#),
        ("mip", ""),
        ("minip", ""),
        ("average", ""),
        (
            "isosurface",
            r#", "iso_value": 0.5, "shading": {"enabled": true}"#,
        ),
    ] {
        let s = ml(mode, extra);
        let want = single(&s, &source);
        for n in [3, 7] {
            let (image, _) = distributed(&s, &source, n, Schedule::RadixK(8)).unwrap();
            let d = max_diff(&want, &image);
            assert!(d <= 1.0 / 255.0, "{mode} × {n}: {d}");
        }
    }
}

#[test]
fn empty_boxes_and_early_termination() {
    // A small ball in a big box, cut in half by a crop: the split crowds the ranks around
    // the ball (its weights see the transfer function, not the crop), so the boxes beyond
    // the crop show nothing, and send nothing.
    let s = scene(
        r#"{"volume": {"source": "blob", "size": [64, 64, 64]},
            "transfer_function": {"space": "normalized", "opacity": [[0.0, 0.0], [0.3, 0.9], [1.0, 0.9]],
                                  "color": [[0.0, [1, 1, 1]], [1.0, [1, 0.5, 0.2]]]},
            "image": {"width": 48, "height": 48},
            "render": {"clip": {"crop": {"space": "world", "bounds": [-1, 0, -1, 1, -1, 1]}}}}"#,
    );
    let source = Generated {
        generator: Generator::Blob,
        size: [64, 64, 64],
        dtype: VoxelType::F32,
    };
    let want = single(&s, &source);
    let (image, stats) = distributed(&s, &source, 8, Schedule::BinarySwap).unwrap();
    // Early termination at 0.99 stops each rank's rays on their own: within 1 − 0.99.
    assert!(max_diff(&want, &image) <= 0.01 + 1e-4);
    assert!(stats.iter().any(|s| s.samples == 0), "some box is empty");
    assert!(stats.iter().any(|s| s.samples > 0));
    let sent: u64 = stats.iter().map(|s| s.traffic.bytes).sum();
    let full = 48 * 48 * 16 * 8;
    assert!(
        sent < full as u64 / 4,
        "{sent} bytes: the empty rectangles were sent"
    );
}

/// A source whose rank-`failing` box cannot be read.
struct Failing {
    inner: Generated,
    failing: [usize; 3],
}

impl Source for Failing {
    fn grid(&self) -> voxcast::Grid {
        self.inner.grid()
    }
    fn voxel_type(&self) -> VoxelType {
        self.inner.voxel_type()
    }
    fn read(&self, lo: [usize; 3], hi: [usize; 3]) -> voxcast::Result<Volume> {
        if lo == self.failing {
            return Err(voxcast::Error::invalid(
                "volume",
                "chunk 0/0/0 is unreadable",
            ));
        }
        self.inner.read(lo, hi)
    }
    fn proxy(&self) -> voxcast::Result<Arc<Volume>> {
        self.inner.proxy()
    }
}

#[test]
fn a_failing_rank_stops_every_rank_with_its_message() {
    let s = ml("composite", "");
    // Rank 0's box starts at the origin, so its read fails.
    let source = Failing {
        inner: ml_source(),
        failing: [0, 0, 0],
    };
    let comms = LocalComm::group(3, Duration::from_secs(20));
    let results: Vec<_> = std::thread::scope(|sc| {
        let handles: Vec<_> = comms
            .into_iter()
            .map(|comm| {
                let (s, source) = (&s, &source);
                sc.spawn(move || voxcast_mpi::render(&comm, s, source, Schedule::RadixK(8), 1))
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    for r in results {
        let e = r.err().expect("every rank fails");
        assert!(
            e.to_string()
                .contains("rank 0 of 3: volume: chunk 0/0/0 is unreadable"),
            "{e}"
        );
    }
}

#[test]
fn a_lost_rank_is_a_timeout_not_a_hang() {
    let s = ml("composite", "");
    let source = ml_source();
    let mut comms = LocalComm::group(3, Duration::from_millis(1500));
    // Rank 2 never takes part, but stays alive: the others' sends to it succeed, its answers
    // never come.
    let lost = comms.pop().unwrap();
    let t = std::time::Instant::now();
    let results: Vec<_> = std::thread::scope(|sc| {
        let handles: Vec<_> = comms
            .into_iter()
            .map(|comm| {
                let (s, source) = (&s, &source);
                sc.spawn(move || voxcast_mpi::render(&comm, s, source, Schedule::DirectSend, 1))
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    assert!(t.elapsed() < Duration::from_secs(15));
    for r in results {
        // The first to wait times out; the next finds that rank gone.
        let e = r.err().expect("the others give up").to_string();
        assert!(e.contains("within") || e.contains("has gone"), "{e}");
    }
    drop(lost);
}
