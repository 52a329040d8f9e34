//! Hostile input: thousands of seeded mutations of small valid files (and of the real data
//! sets when `$VOXCAST_DATA` has them) — truncations, flipped header bytes, huge / zero /
//! negative sizes, wrong type names, corrupt and lying compressed streams. Every read must
//! return a volume or a clean error within a time bound, and never panic.

mod common;

use std::panic::AssertUnwindSafe;
use std::path::Path;
use std::time::{Duration, Instant};

use voxcast_io::{read, ReadOptions};

/// splitmix64: tiny, seedable, good enough to spread mutations.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    fn below(&mut self, n: usize) -> usize {
        if n == 0 {
            0
        } else {
            (self.next() % n as u64) as usize
        }
    }
}

const NUMBERS: &[&str] = &[
    "0",
    "-1",
    "-100000",
    "100000",
    "4294967296",
    "99999999999999999999",
    "2147483647",
    "1e308",
    "nan",
    "",
    "3.5",
    "65536",
];
const WORDS: &[&str] = &[
    "double",
    "int64",
    "block",
    "uchar",
    "vector",
    "gzip",
    "bzip2",
    "raw",
    "ascii",
    "big",
    "LOCAL",
    "MET_DOUBLE",
    "Float64",
    "UInt64",
    "appended",
    "binary",
    "none",
    "RGB-color",
    "list",
    "LIST",
    "True",
    "False",
    "vtkLZ4DataCompressor",
    "float",
    "(1,0)",
];

/// Replaces one number or word in the (text) header with a hostile one.
fn token_mutation(b: &mut Vec<u8>, r: &mut Rng) {
    let head = b.len().min(1024);
    let text = &b[..head];
    // token boundaries: runs of alphanumerics, '-', '.'
    let mut toks = Vec::new();
    let mut s = None;
    for (i, &c) in text.iter().enumerate() {
        let tc = c.is_ascii_alphanumeric() || c == b'-' || c == b'.' || c == b'_';
        match (tc, s) {
            (true, None) => s = Some(i),
            (false, Some(st)) => {
                toks.push((st, i));
                s = None;
            }
            _ => {}
        }
    }
    if toks.is_empty() {
        return;
    }
    let (st, en) = toks[r.below(toks.len())];
    let is_num = b[st..en]
        .iter()
        .all(|c| c.is_ascii_digit() || *c == b'-' || *c == b'.');
    let rep = if is_num || r.below(2) == 0 {
        NUMBERS[r.below(NUMBERS.len())]
    } else {
        WORDS[r.below(WORDS.len())]
    };
    b.splice(st..en, rep.bytes());
}

/// Sets an aligned binary header word to an extreme value (sizes, offsets, types).
fn word_mutation(b: &mut [u8], r: &mut Rng) {
    let head = b.len().min(1024);
    let w = [2usize, 4, 8][r.below(3)];
    if head < w {
        return;
    }
    let o = r.below(head / w) * w;
    let vals: [i64; 8] = [
        0,
        -1,
        i16::MAX as i64,
        i32::MAX as i64,
        i64::MAX,
        1 << 31,
        65535,
        -32768,
    ];
    let v = vals[r.below(vals.len())];
    let le = v.to_le_bytes();
    let be = v.to_be_bytes();
    let src = if r.below(2) == 0 {
        &le[..w]
    } else {
        &be[8 - w..]
    };
    b[o..o + w].copy_from_slice(src);
}

fn mutate(orig: &[u8], r: &mut Rng) -> Vec<u8> {
    let mut b = orig.to_vec();
    let rounds = 1 + r.below(3);
    for _ in 0..rounds {
        match r.below(7) {
            0 => {
                // truncate: mostly within the header or near the end of the data
                let n = if r.below(2) == 0 {
                    r.below(b.len().min(600) + 1)
                } else {
                    b.len().saturating_sub(1 + r.below(64))
                };
                b.truncate(n);
            }
            1 | 2 => {
                if !b.is_empty() {
                    let o = r.below(b.len().min(1100));
                    b[o] ^= 1 << r.below(8);
                }
            }
            3 => token_mutation(&mut b, r),
            4 => word_mutation(&mut b, r),
            5 => {
                // corrupt the payload (compressed streams: lying lengths, bad blocks)
                if b.len() > 8 {
                    let o = b.len() / 2 + r.below(b.len() / 2);
                    let o = o.min(b.len() - 1);
                    b[o] = r.next() as u8;
                }
            }
            _ => {
                // duplicate or delete a chunk: shifts every offset after it
                if b.len() > 16 {
                    let o = r.below(b.len() - 8);
                    let n = 1 + r.below(8);
                    if r.below(2) == 0 {
                        b.drain(o..o + n);
                    } else {
                        let c: Vec<u8> = b[o..o + n].to_vec();
                        b.splice(o..o, c);
                    }
                }
            }
        }
    }
    b
}

/// Reads `n` mutations of `orig` saved as `name`; panics (failing the test) with the seed on
/// a panic inside the reader or a read slower than `limit`.
fn run(name: &str, orig: &[u8], n: usize, seed: u64, limit: Duration) -> (usize, usize) {
    let dir = common::tmpdir(&format!("mut-{}", name.replace('.', "_")));
    let path = dir.join(name);
    let (mut ok, mut err) = (0, 0);
    for s in 0..n {
        let seed = seed.wrapping_mul(1_000_003).wrapping_add(s as u64);
        let mut r = Rng(seed);
        let b = mutate(orig, &mut r);
        std::fs::write(&path, &b).unwrap();
        let t = Instant::now();
        let res =
            std::panic::catch_unwind(AssertUnwindSafe(|| read(&path, &ReadOptions::default())));
        let dt = t.elapsed();
        match res {
            Ok(Ok(_)) => ok += 1,
            Ok(Err(e)) => {
                let m = e.to_string();
                assert!(!m.is_empty());
                err += 1;
            }
            Err(_) => {
                let keep = std::env::temp_dir().join(format!("voxcast-crash-{name}-{seed}"));
                let _ = std::fs::write(&keep, &b);
                panic!(
                    "reader panicked on {name} mutation seed {seed} (input kept at {})",
                    keep.display()
                );
            }
        }
        assert!(dt < limit, "{name} mutation seed {seed} took {dt:?}");
    }
    let _ = std::fs::remove_dir_all(&dir);
    (ok, err)
}

fn fixtures(filter: impl Fn(&str) -> bool, per_file: usize, seed: u64) {
    let mut total = 0;
    for (name, bytes) in common::all().into_iter().filter(|(n, _)| filter(n)) {
        let (ok, err) = run(&name, &bytes, per_file, seed, Duration::from_secs(2));
        assert_eq!(ok + err, per_file);
        assert!(
            err > 0,
            "{name}: no mutation was rejected, the mutator is not reaching the reader"
        );
        total += per_file;
    }
    assert!(total >= per_file);
}

#[test]
fn mutations_nrrd() {
    fixtures(|n| n.ends_with(".nrrd"), 400, 1);
}

#[test]
fn mutations_nifti_npy_mrc() {
    fixtures(
        |n| {
            n.ends_with(".nii")
                || n.ends_with(".nii.gz")
                || n.ends_with(".npy")
                || n.ends_with(".mrc")
        },
        400,
        2,
    );
}

#[test]
fn mutations_metaimage_vtk() {
    fixtures(
        |n| n.ends_with(".mha") || n.ends_with(".vtk") || n.ends_with(".vti"),
        300,
        3,
    );
}

/// The real data sets, where fetched: fewer mutations each (they are larger), and only the
/// smaller files so the suite stays fast.
#[test]
fn mutations_real_files_when_present() {
    let Some(root) = common::data_root() else {
        eprintln!("note: no data folder (VOXCAST_DATA): real-file mutations skipped");
        return;
    };
    let files = [
        "t1-small/KmeansTest_T1UCharRaw.nii.gz",
        "mr-nrrd/breast1_image.nrrd",
        "cryo-em/EMD-3197.map",
        "geology-vti/channels.vti",
        "dicom-small/CT_small.dcm",
    ];
    let mut done = 0;
    for f in files {
        let p = root.join(f);
        let Ok(bytes) = std::fs::read(&p) else {
            eprintln!("note: {} absent: skipped", p.display());
            continue;
        };
        if bytes.len() > 8 << 20 {
            continue;
        }
        let name = Path::new(f)
            .file_name()
            .unwrap()
            .to_string_lossy()
            .to_string();
        run(&name, &bytes, 200, 7, Duration::from_secs(10));
        done += 1;
    }
    eprintln!("real-file mutations on {done} files");
}

/// Inputs that once crashed a reader (from fuzzing or bug reports) must now read cleanly.
#[test]
fn regressions_never_panic() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/regressions");
    let mut n = 0;
    for e in std::fs::read_dir(&dir).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "md") {
            continue;
        }
        let r = std::panic::catch_unwind(|| read(&p, &ReadOptions::default()));
        assert!(r.is_ok(), "{} panics", p.display());
        n += 1;
    }
    assert!(n > 0, "no regression inputs in {}", dir.display());
}

fn fuzz_target_of(name: &str) -> Option<&'static str> {
    let n = name.to_lowercase();
    Some(match () {
        _ if n.ends_with(".nii.gz") => "nifti_gz",
        _ if n.ends_with(".nii") => "nifti",
        _ if n.ends_with(".nrrd") => "nrrd",
        _ if n.ends_with(".mha") => "metaimage",
        _ if n.ends_with(".vti") => "vti",
        _ if n.ends_with(".vtk") => "vtk_legacy",
        _ if n.ends_with(".npy") => "npy",
        _ if n.ends_with(".mrc") || n.ends_with(".map") => "mrc",
        _ if n.ends_with(".dcm") => "dicom",
        _ if n.ends_with(".tif") => "tiff",
        _ => return None,
    })
}

/// Writes seed corpora for `fuzz/` into `$VOXCAST_FUZZ_SEEDS/<target>/` (run with --ignored).
#[test]
#[ignore]
fn write_fuzz_seeds() {
    let out = std::path::PathBuf::from(
        std::env::var_os("VOXCAST_FUZZ_SEEDS").expect("set VOXCAST_FUZZ_SEEDS"),
    );
    let mut seeds = common::all();
    let root = common::data_root();
    for f in [
        "dicom-small/CT_small.dcm",
        "dicom-small/MR_small_RLE.dcm",
        "dicom-small/MR_small_jp2klossless.dcm",
        "dicom-small/emri_small_jpeg_ls_lossless.dcm",
        "dicom-small/emri_small_jpeg_2k_lossless.dcm",
        "cryo-em/EMD-3197.map",
        "mr-nrrd/breast1_image.nrrd",
    ] {
        if let Some(b) = root.as_ref().and_then(|r| std::fs::read(r.join(f)).ok()) {
            seeds.push((
                Path::new(f)
                    .file_name()
                    .unwrap()
                    .to_string_lossy()
                    .to_string(),
                b,
            ));
        }
    }
    let mut t = std::io::Cursor::new(Vec::new());
    {
        let mut e = tiff::encoder::TiffEncoder::new(&mut t).unwrap();
        for k in 0..2u16 {
            e.write_image::<tiff::encoder::colortype::Gray16>(4, 3, &[k; 12])
                .unwrap();
        }
    }
    seeds.push(("stack.tif".into(), t.into_inner()));
    // and the inputs that once failed (hostile shapes the fuzzer should start from)
    let regressions = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/regressions");
    for e in std::fs::read_dir(regressions).unwrap() {
        let p = e.unwrap().path();
        let name = p.file_name().unwrap().to_string_lossy().to_string();
        seeds.push((name, std::fs::read(&p).unwrap()));
    }
    for (name, b) in seeds {
        if let Some(target) = fuzz_target_of(&name) {
            let d = out.join(target);
            std::fs::create_dir_all(&d).unwrap();
            std::fs::write(d.join(&name), b).unwrap();
        }
    }
}

#[test]
fn mutations_dicom() {
    let s = common::DicomSlice {
        series: "1.2.3",
        iop: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0],
        ipp: [0.0, 0.0, 0.0],
        spacing: [1.0, 1.0],
        rows: 4,
        cols: 5,
        instance: 1,
        pixels: (0..20).collect(),
    };
    let b = common::dicom_slice(&s);
    let (_, err) = run("slice.dcm", &b, 500, 4, Duration::from_secs(2));
    assert!(err > 0);
}
