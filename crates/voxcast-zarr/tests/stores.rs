//! Stores written by zarr-python and ome-zarr-py (the committed fixtures of
//! `tests/fixtures/make.py`, each level's voxels beside it as `.npy`), voxcast's own writer
//! round-tripped, the generators, and broken stores refused with the store and chunk named.

use std::path::{Path, PathBuf};

use voxcast::synthetic::Generator;
use voxcast::{Grid, Volume, VoxelType};
use voxcast_zarr::{
    generate, write_volume, Compression, Levels, Ngff, Signal, Store, StoreKind, Summary,
    WriteOptions,
};

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(name)
}

fn tmpdir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("voxcast-zarr-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Copies a folder tree (fixtures are corrupted in copies, never in place).
fn copy_tree(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        let dest = to.join(e.file_name());
        if e.file_type().unwrap().is_dir() {
            copy_tree(&e.path(), &dest);
        } else {
            std::fs::copy(e.path(), dest).unwrap();
        }
    }
}

/// The truth numpy wrote for level `k` of fixture `name`.
fn truth(name: &str, k: usize) -> Volume {
    let p = fixture(&format!("{name}.truth/{k}.npy"));
    voxcast_io::read(&p, &voxcast_io::ReadOptions::default())
        .unwrap_or_else(|e| panic!("{e}"))
        .volume
}

/// Every voxel of two volumes equal (NaN equal to NaN).
fn assert_same_voxels(a: &Volume, b: &Volume, what: &str) {
    assert_eq!(a.grid().dims, b.grid().dims, "{what}: dims");
    assert_eq!(a.data().voxel_type(), b.data().voxel_type(), "{what}: type");
    for i in 0..a.data().len() {
        let (x, y) = (a.data().get_f32(i), b.data().get_f32(i));
        assert!(
            x == y || (x.is_nan() && y.is_nan()),
            "{what}: voxel {i}: {x} != {y}"
        );
    }
}

fn close(a: [f64; 3], b: [f64; 3]) {
    assert!((0..3).all(|i| (a[i] - b[i]).abs() < 1e-9), "{a:?} != {b:?}");
}

#[test]
fn every_fixture_level_reads_as_numpy_wrote_it() {
    let cases = [
        ("ome04-v2-blosc.ome.zarr", 3, VoxelType::U16),
        ("ome05-v3-sharded.ome.zarr", 2, VoxelType::I16),
        ("plain-v2-gzip-sparse.zarr", 1, VoxelType::F32),
        ("plain-v3-gzip.zarr", 1, VoxelType::U8),
        ("omezarrpy-04.ome.zarr", 2, VoxelType::U8),
        ("omezarrpy-05.ome.zarr", 2, VoxelType::U8),
    ];
    for (name, levels, t) in cases {
        let store = Store::open(&fixture(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(store.levels.len(), levels, "{name}");
        for k in 0..levels {
            let got = store
                .read_level(k, 1 << 30)
                .unwrap_or_else(|e| panic!("{name} {k}: {e}"));
            assert_eq!(got.data().voxel_type(), t);
            assert_same_voxels(&got, &truth(name, k), &format!("{name} level {k}"));
        }
    }
}

/// A Zarr v2 OME-Zarr store of `channels` × 2×3×4 (z, y, x) uint16 voxels, written by hand
/// (uncompressed chunks of `chunk_c` channels): voxel (c, z, y, x) holds 100c + 12z + 4y + x.
fn channel_store(dir: &Path, channels: u64, chunk_c: u64) -> PathBuf {
    let root = dir.join(format!("c{channels}-chunk{chunk_c}.ome.zarr"));
    std::fs::create_dir_all(root.join("0")).unwrap();
    std::fs::write(root.join(".zgroup"), r#"{"zarr_format": 2}"#).unwrap();
    let attrs = serde_json::json!({"multiscales": [{"version": "0.4",
        "axes": [{"name": "c", "type": "channel"}, {"name": "z", "type": "space"},
                 {"name": "y", "type": "space"}, {"name": "x", "type": "space"}],
        "datasets": [{"path": "0", "coordinateTransformations": [{"type": "scale", "scale": [1.0, 2.0, 1.0, 0.5]}]}]}]});
    std::fs::write(root.join(".zattrs"), attrs.to_string()).unwrap();
    let array = serde_json::json!({"zarr_format": 2, "shape": [channels, 2, 3, 4],
        "chunks": [chunk_c, 2, 3, 4], "dtype": "<u2", "compressor": null, "fill_value": 0,
        "order": "C", "filters": null});
    std::fs::write(root.join("0/.zarray"), array.to_string()).unwrap();
    for first in (0..channels).step_by(chunk_c as usize) {
        let mut bytes = Vec::new();
        for c in first..first + chunk_c {
            for i in 0..24u64 {
                bytes.extend(((100 * c + i) as u16).to_le_bytes());
            }
        }
        std::fs::write(root.join(format!("0/{}.0.0.0", first / chunk_c)), bytes).unwrap();
    }
    root
}

#[test]
fn a_channel_axis_is_read_as_channels_in_memory() {
    let d = tmpdir("channels");
    for chunk_c in [1, 3] {
        let path = channel_store(&d, 3, chunk_c);
        let s = Store::open(&path).unwrap();
        assert_eq!(s.levels[0].channel_count(), 3);
        assert!(
            s.warnings.iter().any(|w| w.contains("holds 3 channels")),
            "{:?}",
            s.warnings
        );
        let v = s.read_level(0, 1 << 30).unwrap();
        assert_eq!(v.grid().dims, [4, 3, 2]);
        assert_eq!(v.grid().spacing, [0.5, 1.0, 2.0]);
        assert_eq!(v.channel_count(), 3);
        for c in 0..3usize {
            let ch = if c == 0 {
                &v
            } else {
                &*v.extra_channels()[c - 1]
            };
            let got: Vec<f32> = (0..24).map(|i| ch.data().get_f32(i)).collect();
            let want: Vec<f32> = (0..24).map(|i| (100 * c + i) as f32).collect();
            assert_eq!(got, want, "chunks of {chunk_c} channels: channel {c}");
        }
        // The budget covers every channel.
        let err = s.read_level(0, 100).unwrap_err().to_string();
        assert!(err.contains("more than"), "{err}");
    }
}

#[test]
fn geometry_window_and_axes_come_from_the_metadata() {
    let s = Store::open(&fixture("ome04-v2-blosc.ome.zarr")).unwrap();
    assert_eq!(s.kind, StoreKind::OmeZarr);
    assert_eq!(s.ngff_version.as_deref(), Some("0.4"));
    assert_eq!(s.unit.as_deref(), Some("micrometer"));
    let w = s.window.unwrap();
    assert_eq!((w.start, w.end), (10.0, 150.0));
    assert_eq!(s.levels[0].dims, [20, 17, 13]);
    close(s.levels[0].spacing, [0.5, 0.75, 2.0]);
    close(s.levels[0].origin, [1.5, 10.0, -4.0]);
    close(s.levels[2].spacing, [2.0, 3.0, 8.0]);
    assert_eq!(s.levels[0].codecs, "blosc/lz4");
    let v = s.read_level(0, 1 << 30).unwrap();
    close(v.grid().spacing, [0.5, 0.75, 2.0]);

    // NGFF 0.5: singleton t and c axes dropped, sharded zstd, fill value −1.
    let s = Store::open(&fixture("ome05-v3-sharded.ome.zarr")).unwrap();
    assert_eq!(s.ngff_version.as_deref(), Some("0.5"));
    assert_eq!(s.levels[0].dims, [24, 21, 18]);
    assert_eq!(s.levels[0].chunk, [16, 16, 16]);
    assert_eq!(s.levels[0].inner_chunk, [8, 8, 8]);
    assert_eq!(s.levels[0].fill, -1.0);
    assert!(
        s.levels[0].codecs.contains("sharded zstd"),
        "{}",
        s.levels[0].codecs
    );
    close(s.levels[1].spacing, [2.0, 2.5, 3.0]);
    assert!(s.warnings.is_empty());

    // ome-zarr-py halves only x and y here: the levels still agree.
    let s = Store::open(&fixture("omezarrpy-05.ome.zarr")).unwrap();
    assert_eq!(s.levels[1].dims, [12, 10, 16]);
    close(s.levels[1].origin, [0.5, 0.5, 0.0]);

    let s = Store::open(&fixture("plain-v3-gzip.zarr")).unwrap();
    assert_eq!(s.kind, StoreKind::PlainArray);
    close(s.levels[0].spacing, [1.0; 3]);
}

#[test]
fn missing_chunks_are_the_fill_value_and_the_summary_knows_them() {
    let s = Store::open(&fixture("plain-v2-gzip-sparse.zarr")).unwrap();
    let l = &s.levels[0];
    assert_eq!(l.fill, 7.5);
    assert!(!l.chunk_stored([0, 0, 1]));
    assert!(l.chunk_stored([0, 0, 0]));
    let region: Vec<f32> = l.read_region([4, 4, 4], [8, 8, 8]).unwrap();
    assert!(region.iter().all(|&v| v == 7.5));
    let summary = Summary::load(l).unwrap();
    assert_eq!(summary.grid, [3, 3, 3]);
    // Three chunks written: (0,0,0), and (1,1,2), (2,1,2) by the second block.
    assert_eq!(summary.occupied(), 3);
    assert_eq!(summary.range([0, 0, 0]), [0.0, 63.0]);
    assert!(summary.is_empty([2, 2, 2]));
    assert!(
        Summary::stored(l).unwrap().is_none(),
        "zarr-python stores no summary"
    );
}

/// The mean of each 2×2×2 block, edge voxels repeated, rounded half away from zero: written
/// out here independently of the library's downsampler.
fn halve_u16(v: &[u16], d: [usize; 3]) -> (Vec<u16>, [usize; 3]) {
    let h = d.map(|n| n.div_ceil(2));
    let mut out = Vec::new();
    for z in 0..h[2] {
        for y in 0..h[1] {
            for x in 0..h[0] {
                let mut sum = 0.0;
                for dz in 0..2 {
                    for dy in 0..2 {
                        for dx in 0..2 {
                            let (i, j, k) = (
                                (2 * x + dx).min(d[0] - 1),
                                (2 * y + dy).min(d[1] - 1),
                                (2 * z + dz).min(d[2] - 1),
                            );
                            sum += v[i + d[0] * (j + d[1] * k)] as f64;
                        }
                    }
                }
                out.push((sum / 8.0).round() as u16);
            }
        }
    }
    (out, h)
}

#[test]
fn written_pyramids_round_trip_in_both_ngff_versions_and_every_codec() {
    let d = tmpdir("roundtrip");
    let dims = [37usize, 20, 11];
    let n = dims[0] * dims[1] * dims[2];
    let values: Vec<u16> = (0..n).map(|i| ((i * 7919) % 4001) as u16).collect();
    let grid = Grid::new(dims, [0.5, 1.0, 2.5], [3.0, -1.0, 7.0]).unwrap();
    let volume = Volume::from_vec(grid, values.clone()).unwrap();
    for (ngff, compression) in [
        (Ngff::V04, Compression::Zstd),
        (Ngff::V04, Compression::Blosc),
        (Ngff::V05, Compression::None),
        (Ngff::V05, Compression::Blosc),
    ] {
        let out = d.join(format!("{ngff:?}-{compression:?}.ome.zarr"));
        let opts = WriteOptions {
            chunk: 8,
            levels: Levels::Auto,
            compression,
            ngff,
            ..WriteOptions::default()
        };
        let w = write_volume(&volume, &out, opts).unwrap();
        let s = Store::open(&out).unwrap();
        // 37 → 19 → 10 → 5 (5 ≤ 8 … but 11 → 6 → 3: stop before an axis drops below 2).
        assert_eq!(s.levels.len(), w.levels);
        assert_eq!(
            s.levels.iter().map(|l| l.dims).collect::<Vec<_>>()[..3],
            [[37, 20, 11], [19, 10, 6], [10, 5, 3]]
        );
        let back = s.read_level(0, 1 << 30).unwrap();
        assert_same_voxels(&back, &volume, "level 0");
        close(back.grid().spacing, [0.5, 1.0, 2.5]);
        close(back.grid().origin, [3.0, -1.0, 7.0]);
        let (mut want, mut wd) = (values.clone(), dims);
        for k in 1..s.levels.len() {
            (want, wd) = halve_u16(&want, wd);
            let got = s.read_level(k, 1 << 30).unwrap();
            let grid = Grid::new(wd, [1.0; 3], [0.0; 3]).unwrap();
            assert_same_voxels(
                &got,
                &Volume::from_vec(grid, want.clone()).unwrap(),
                &format!("level {k}"),
            );
            let f = (1u64 << k) as f64;
            close(got.grid().spacing, [0.5 * f, f, 2.5 * f]);
            close(
                got.grid().origin,
                [
                    3.0 + 0.25 * (f - 1.0),
                    -1.0 + 0.5 * (f - 1.0),
                    7.0 + 1.25 * (f - 1.0),
                ],
            );
            let stored = Summary::stored(&s.levels[k])
                .unwrap()
                .expect("voxcast stores summaries");
            assert_eq!(
                stored,
                Summary::compute(&s.levels[k]).unwrap(),
                "summary of level {k}"
            );
        }
    }
}

#[test]
fn label_maps_keep_their_labels() {
    let d = tmpdir("labels");
    let dims = [16usize, 16, 16];
    let labels: Vec<u8> = (0..4096).map(|i| [0u8, 3, 7][(i / 5) % 3]).collect();
    let volume = Volume::from_vec(Grid::new(dims, [1.0; 3], [0.0; 3]).unwrap(), labels).unwrap();
    let out = d.join("labels.ome.zarr");
    let opts = WriteOptions {
        chunk: 8,
        labels: true,
        ..WriteOptions::default()
    };
    write_volume(&volume, &out, opts).unwrap();
    let s = Store::open(&out).unwrap();
    let coarse = s.read_level(1, 1 << 30).unwrap();
    for i in 0..coarse.data().len() {
        assert!(
            [0.0, 3.0, 7.0].contains(&coarse.data().get_f32(i)),
            "a label that was never there"
        );
    }
}

#[test]
fn generated_marschner_lobb_equals_the_engines_generator() {
    let d = tmpdir("generate");
    let out = d.join("ml.ome.zarr");
    let opts = WriteOptions {
        chunk: 16,
        ..WriteOptions::default()
    };
    let g = generate(
        Signal::MarschnerLobb,
        [33, 33, 33],
        VoxelType::U16,
        &out,
        opts,
    )
    .unwrap();
    assert_eq!((g.chunks, g.stored), (27, 27));
    let s = Store::open(&out).unwrap();
    let got = s.read_level(0, 1 << 30).unwrap();
    let want = Generator::MarschnerLobb
        .generate([33; 3], VoxelType::U16)
        .unwrap();
    assert_same_voxels(&got, &want, "marschner-lobb");
    close(got.grid().spacing, want.grid().spacing);
    close(got.grid().origin, want.grid().origin);
}

#[test]
fn sparse_blobs_store_only_the_chunks_they_touch() {
    let d = tmpdir("sparse");
    let out = d.join("blobs.ome.zarr");
    let opts = WriteOptions {
        chunk: 16,
        ..WriteOptions::default()
    };
    let g = generate(
        Signal::SparseBlobs,
        [256, 256, 256],
        VoxelType::U8,
        &out,
        opts,
    )
    .unwrap();
    assert!(
        g.stored > 0 && g.stored * 20 < g.chunks,
        "{} of {}",
        g.stored,
        g.chunks
    );
    let s = Store::open(&out).unwrap();
    let summary = Summary::stored(&s.levels[0]).unwrap().unwrap();
    assert_eq!(summary.occupied(), g.stored);
    // Every chunk the summary calls empty is absent on disk, and reads as zeros.
    let l = &s.levels[0];
    let grid = l.chunk_grid();
    let mut files = 0;
    for z in 0..grid[2] {
        for y in 0..grid[1] {
            for x in 0..grid[0] {
                let stored = l.chunk_stored([x, y, z]);
                files += stored as usize;
                assert_eq!(stored, !summary.is_empty([x, y, z]), "chunk {x},{y},{z}");
            }
        }
    }
    assert_eq!(files, g.stored);
    // The coarsest level still shows the blobs (the mean of a blob is not zero).
    let top = s.levels.len() - 1;
    let v = s.read_level(top, 1 << 30).unwrap();
    assert!(v.range().max > 0.0);
}

/// Runs `f` on a copy of a fixture and returns the error opening or reading it gives.
fn broken(name: &str, tag: &str, f: impl FnOnce(&Path)) -> String {
    let d = tmpdir(tag).join(name);
    copy_tree(&fixture(name), &d);
    f(&d);
    let result = Store::open(&d).and_then(|s| {
        for k in 0..s.levels.len() {
            s.read_level(k, 1 << 30)?;
        }
        Ok(())
    });
    match result {
        Ok(()) => panic!("{tag}: the broken store was read"),
        Err(e) => {
            let msg = e.to_string();
            assert!(
                msg.contains(&d.display().to_string()),
                "{tag}: store not named: {msg}"
            );
            msg
        }
    }
}

fn edit_json(path: &Path, edit: impl FnOnce(&mut serde_json::Value)) {
    let mut v: serde_json::Value = serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap();
    edit(&mut v);
    std::fs::write(path, serde_json::to_vec(&v).unwrap()).unwrap();
}

#[test]
fn broken_stores_are_refused_naming_store_and_chunk() {
    let v2 = "ome04-v2-blosc.ome.zarr";
    // A truncated chunk.
    let e = broken(v2, "truncated", |d| {
        let f = d.join("0/0.0.0");
        let bytes = std::fs::read(&f).unwrap();
        std::fs::write(&f, &bytes[..bytes.len() / 2]).unwrap();
    });
    assert!(e.contains("chunk '0/0.0.0'"), "{e}");
    // Garbage in place of a chunk.
    let e = broken("plain-v3-gzip.zarr", "garbage", |d| {
        std::fs::write(d.join("c/1/0/1"), b"not gzip at all").unwrap();
    });
    assert!(e.contains("chunk 'c/1/0/1'"), "{e}");
    // A sharded chunk whose index is cut off.
    let e = broken("ome05-v3-sharded.ome.zarr", "shard", |d| {
        let f = d.join("0/c/0/0/1/0/1");
        let bytes = std::fs::read(&f).unwrap();
        std::fs::write(&f, &bytes[..bytes.len() - 10]).unwrap();
    });
    assert!(e.contains("0/c/0/0/1/0/1"), "{e}");
    // Metadata that lies about the type: the chunks decode to the wrong size.
    let e = broken(v2, "dtype-lie", |d| {
        edit_json(&d.join("0/.zarray"), |v| v["dtype"] = "<u4".into())
    });
    assert!(e.contains("level 1") || e.contains("chunk"), "{e}");
    // Absurd shapes and chunk sizes.
    let e = broken(v2, "absurd-shape", |d| {
        edit_json(&d.join("0/.zarray"), |v| {
            v["shape"] = serde_json::json!([13, -17, 20])
        })
    });
    assert!(e.contains("shape"), "{e}");
    let e = broken(v2, "absurd-chunks", |d| {
        edit_json(&d.join("0/.zarray"), |v| {
            v["chunks"] = serde_json::json!([1 << 20, 1 << 20, 1 << 20])
        })
    });
    assert!(e.contains("voxels a chunk"), "{e}");
    // Levels that disagree: level 1 larger than level 0.
    let e = broken(v2, "levels", |d| {
        edit_json(&d.join("1/.zarray"), |v| {
            v["shape"] = serde_json::json!([13, 17, 40])
        })
    });
    assert!(e.contains("disagrees"), "{e}");
    // A level whose array is missing, metadata that is not JSON, a 2-D image.
    let e = broken(v2, "missing", |d| {
        std::fs::remove_dir_all(d.join("2")).unwrap()
    });
    assert!(e.contains("level 2"), "{e}");
    let e = broken(v2, "json", |d| {
        std::fs::write(d.join(".zattrs"), b"{\"multiscales\": [").unwrap()
    });
    assert!(e.contains("not JSON"), "{e}");
    let e = broken(v2, "2d", |d| {
        edit_json(&d.join(".zattrs"), |v| {
            v["multiscales"][0]["axes"] = serde_json::json!(["y", "x", "c"]);
        })
    });
    assert!(e.contains("2-D") || e.contains("no x, y and z"), "{e}");
    // A level too large for the memory it may take is refused before reading.
    let s = Store::open(&fixture(v2)).unwrap();
    let e = s.read_level(0, 1000).unwrap_err().to_string();
    assert!(e.contains("coarser level"), "{e}");
}
