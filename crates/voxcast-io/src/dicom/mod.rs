//! DICOM series: a folder (searched four levels deep) or one file (multi-frame or a single
//! slice), read with the dicom-rs crates.
//!
//! Policy:
//! * Files are grouped by SeriesInstanceUID, and within a series by image size and
//!   ImageOrientationPatient (a localizer series mixes planes); the series asked for in
//!   [`ReadOptions::series`] is loaded, else the group with the most slices (with a warning
//!   naming the others). DICOMDIR, non-DICOM and non-image files are skipped.
//! * Slices (files, or frames of an enhanced multi-frame file with per-frame
//!   PlanePositionSequence) are ordered by ImagePositionPatient projected on the slice normal
//!   (row × column direction of ImageOrientationPatient). Spacing along k comes from those
//!   positions, never from SliceThickness: k = (last position − first) / (n − 1).
//! * Gaps may vary by up to 2 % of their mean (rounded positions): the series loads on the
//!   uniform grid with a warning. Larger irregularity (missing slices, mixed spacing) and
//!   duplicate positions are refused with a message naming the files; voxcast does not
//!   resample.
//! * A stack whose positions move sideways along the slices (gantry tilt) keeps that offset in
//!   a sheared affine (k is not perpendicular to the slices), with a warning.
//! * RescaleSlope/Intercept are applied by [`crate::rescale::apply`] (uint16 CT with intercept
//!   −1024 becomes int16 Hounsfield units); slices with different rescales become float32.
//! * Pixel data: native (little and big endian, read straight from the file), RLE (decoded
//!   here), JPEG baseline/extended/lossless (pure Rust; 12-bit lossy JPEG through
//!   libjpeg-turbo) and JPEG 2000 (the C OpenJPEG, built from source by `openjpeg-sys`).
//!   JPEG-LS needs CharLS (C++). Greyscale only (SamplesPerPixel 1), BitsAllocated 1
//!   (bit-packed), 8, 16 or 32. MONOCHROME1 and PALETTE COLOR keep their stored values, with a
//!   warning; see docs/formats.md.
//! * Hostile or unusual files: see [`scan`] (the pre-flight walk) and [`source`] (what
//!   dicom-rs is given to parse).

use std::path::{Path, PathBuf};

use rayon::prelude::*;
use voxcast::{Error, Result};

use crate::decode::{Buf, Endian, Scalar};
use crate::geom;
use crate::{Loaded, ReadOptions};
use header::{header, Header, Skipped};

mod codec;
mod header;
mod jpeg12;
mod pixels;
mod scan;
mod source;

/// Allowed variation of the gaps between slice positions, relative to their mean.
const GAP_TOLERANCE: f64 = 0.02;
/// Files more than this are not searched for (a hostile tree).
const MAX_FILES: usize = 100_000;

/// The warnings about the files of a series: what the pre-flight walk coped with, and
/// photometric interpretations whose values are not grey levels; each once, with a count.
fn file_notes(hs: &[Header]) -> Vec<String> {
    fn add<'a>(notes: &mut Vec<(String, &'a Path, usize)>, note: String, path: &'a Path) {
        match notes.iter_mut().find(|n| n.0 == note) {
            Some(n) => n.2 += 1,
            None => notes.push((note, path, 1)),
        }
    }
    let mut notes: Vec<(String, &Path, usize)> = Vec::new();
    for h in hs {
        for n in &h.plan.notes {
            add(&mut notes, n.clone(), &h.path);
        }
        match h.photometric.as_str() {
            "MONOCHROME1" => add(
                &mut notes,
                "PhotometricInterpretation MONOCHROME1 (the lowest value displays white): values kept as stored, so that rescaled units survive; a transfer function that maps high values to dark gives the modality's own look".to_string(),
                &h.path,
            ),
            "PALETTE COLOR" => add(
                &mut notes,
                "PhotometricInterpretation PALETTE COLOR: the volume holds the stored palette indices, not intensities (the colour palette is not applied)".to_string(),
                &h.path,
            ),
            _ => {}
        }
        if h.modality_lut {
            add(
                &mut notes,
                "a ModalityLUTSequence maps the stored values to output units: it is not applied (stored values loaded)".to_string(),
                &h.path,
            );
        }
    }
    notes
        .into_iter()
        .map(|(note, path, n)| {
            if n == 1 {
                format!("{}: {note}", path.display())
            } else {
                format!("{n} files (e.g. {}): {note}", path.display())
            }
        })
        .collect()
}

fn walk(dir: &Path, depth: usize, out: &mut Vec<PathBuf>) -> Result<()> {
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| Error::io(dir, e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .collect();
    entries.sort();
    for p in entries {
        if out.len() >= MAX_FILES {
            return Err(Error::file(
                dir,
                format!("more than {MAX_FILES} files: point voxcast at the series folder"),
            ));
        }
        if p.is_dir() {
            if depth < 4 {
                walk(&p, depth + 1, out)?;
            }
        } else if p
            .file_name()
            .is_some_and(|n| n != "DICOMDIR" && !n.to_string_lossy().starts_with('.'))
        {
            out.push(p);
        }
    }
    Ok(())
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
fn norm(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}

/// Reads a DICOM series from a folder or a single (multi-frame) file.
pub fn read(path: &Path, opts: &ReadOptions) -> Result<Loaded> {
    let mut files = Vec::new();
    if path.is_dir() {
        walk(path, 0, &mut files)?;
    } else {
        files.push(path.to_path_buf());
    }
    let heads: Vec<_> = files.par_iter().map(|f| header(f)).collect();
    let mut all = Vec::new();
    let mut skipped: Vec<Skipped> = Vec::new();
    for h in heads {
        match h {
            Ok(Some(h)) => all.push(h),
            Ok(None) => {}
            // in a folder, a file that is not a usable image (a report, a broken file) is
            // skipped, with a warning (naming the series it belonged to, when known)
            Err(s) if path.is_dir() => skipped.push(s),
            Err(s) => return Err(s.error),
        }
    }
    if all.is_empty() {
        return Err(match skipped.into_iter().next() {
            Some(s) => s.error,
            None => Error::file(path, "no DICOM image files found"),
        });
    }
    let mut warnings = Vec::new();
    // Group by series, and within a series by image size and orientation (as GDCM does): a
    // localizer series holds planes of several orientations, which are no volume together.
    let key = |h: &Header| {
        format!(
            "{} {}x{} {:?}",
            h.series,
            h.cols,
            h.rows,
            h.iop.map(|o| o.map(|x| (x * 1000.0).round() as i64))
        )
    };
    let mut groups: Vec<(String, String, usize)> = Vec::new(); // (key, uid, slices)
    for h in &all {
        let k = key(h);
        match groups.iter_mut().find(|g| g.0 == k) {
            Some(g) => g.2 += h.frames,
            None => groups.push((k, h.series.clone(), h.frames)),
        }
    }
    groups.sort_by(|a, b| b.2.cmp(&a.2).then(a.0.cmp(&b.0)));
    let candidates: Vec<&(String, String, usize)> = match &opts.series {
        Some(uid) => groups.iter().filter(|g| &g.1 == uid).collect(),
        None => groups.iter().collect(),
    };
    let Some(chosen) = candidates.first() else {
        let uids: Vec<&str> = groups.iter().map(|g| g.1.as_str()).collect();
        return Err(Error::file(
            path,
            format!(
                "SeriesInstanceUID: {} not found; series here: {}",
                opts.series.as_deref().unwrap_or(""),
                uids.join(", ")
            ),
        ));
    };
    let (chosen, chosen_uid) = (chosen.0.clone(), chosen.1.clone());
    // a slice of the loaded series that could not be read: the series is incomplete
    let (ours, others): (Vec<&Skipped>, Vec<&Skipped>) = skipped
        .iter()
        .partition(|s| s.series.as_deref() == Some(chosen_uid.as_str()));
    for s in &ours {
        warnings.push(format!(
            "series {chosen_uid} is incomplete: a slice was skipped: {}",
            s.error
        ));
    }
    if let Some(s) = others.first() {
        warnings.push(format!(
            "{} DICOM files skipped{}, e.g. {}",
            others.len(),
            if ours.is_empty() {
                ""
            } else {
                " (other series or none known)"
            },
            s.error
        ));
    }
    if groups.len() > 1 {
        warnings.push(format!(
            "{} series (or orientations within one) in {}: loading {} ({} slices); others: {}",
            groups.len(),
            path.display(),
            groups
                .iter()
                .find(|g| g.0 == chosen)
                .map_or("", |g| g.1.as_str()),
            groups.iter().find(|g| g.0 == chosen).map_or(0, |g| g.2),
            groups
                .iter()
                .filter(|g| g.0 != chosen)
                .map(|g| format!("{} ({})", g.1, g.2))
                .collect::<Vec<_>>()
                .join(", ")
        ));
    }
    let hs: Vec<Header> = all.into_iter().filter(|h| key(h) == chosen).collect();
    let first = &hs[0];
    warnings.extend(file_notes(&hs));
    for h in &hs[1..] {
        if (h.rows, h.cols, h.bits, h.signed) != (first.rows, first.cols, first.bits, first.signed)
        {
            return Err(Error::file(
                &h.path,
                format!(
                    "Rows/Columns/BitsAllocated: {}×{} {}-bit differs from {} in the same series",
                    h.cols,
                    h.rows,
                    h.bits,
                    first.path.display()
                ),
            ));
        }
        let same_iop = match (h.iop, first.iop) {
            (Some(a), Some(b)) => (0..6).all(|i| (a[i] - b[i]).abs() < 1e-3),
            (None, None) => true,
            _ => false,
        };
        if !same_iop {
            return Err(Error::file(
                &h.path,
                format!(
                    "ImageOrientationPatient differs from {} in the same series",
                    first.path.display()
                ),
            ));
        }
    }
    let (rows, cols) = (first.rows, first.cols);
    let iop = first.iop;
    let ps = first.spacing;
    if ps.is_none() {
        warnings.push("PixelSpacing missing: 1 mm assumed".into());
    }
    let [row_sp, col_sp] = ps.unwrap_or([1.0, 1.0]);
    // one entry per slice: (header index, frame, position)
    let mut slices: Vec<(usize, usize, Option<[f64; 3]>)> = Vec::new();
    for (hi, h) in hs.iter().enumerate() {
        for f in 0..h.frames {
            slices.push((hi, f, h.positions.get(f).copied()));
        }
    }
    let n = slices.len();
    let (u, v) = match iop {
        Some(o) => ([o[0], o[1], o[2]], [o[3], o[4], o[5]]),
        None => ([1.0, 0.0, 0.0], [0.0, 1.0, 0.0]),
    };
    let normal = cross(u, v);
    if !(norm(normal) > 0.5) {
        return Err(Error::file(
            &first.path,
            format!(
                "ImageOrientationPatient: {:?} is not two perpendicular unit vectors",
                iop
            ),
        ));
    }
    let positioned = slices.iter().all(|s| s.2.is_some()) && iop.is_some();
    let mut k_axis = [
        normal[0] * first.between.unwrap_or(1.0),
        normal[1] * first.between.unwrap_or(1.0),
        normal[2] * first.between.unwrap_or(1.0),
    ];
    let mut origin = first.positions.first().copied().unwrap_or([0.0; 3]);
    if positioned && n > 1 {
        let proj = |s: &(usize, usize, Option<[f64; 3]>)| s.2.map_or(0.0, |p| dot(p, normal));
        slices.sort_by(|a, b| proj(a).total_cmp(&proj(b)));
        let z: Vec<f64> = slices.iter().map(proj).collect();
        let mean = (z[n - 1] - z[0]) / (n - 1) as f64;
        let name = |i: usize| {
            hs[slices[i].0]
                .path
                .file_name()
                .map(|f| f.to_string_lossy().to_string())
                .unwrap_or_default()
        };
        for i in 1..n {
            if z[i] - z[i - 1] < 1e-3 * mean.abs().max(1e-3) {
                return Err(Error::file(
                    path,
                    format!("ImagePositionPatient: slices {} and {} are at the same position (several acquisitions in one series?)", name(i - 1), name(i)),
                ));
            }
        }
        let (mut worst, mut at) = (0.0f64, 1);
        for i in 1..n {
            let dev = ((z[i] - z[i - 1]) - mean).abs();
            if dev > worst {
                (worst, at) = (dev, i);
            }
        }
        if worst > GAP_TOLERANCE * mean {
            return Err(Error::file(
                path,
                format!(
                    "ImagePositionPatient: irregular slice spacing: the gap between {} and {} is {:.4} mm, the mean is {:.4} mm (more than {}% apart: missing slices?); voxcast does not resample",
                    name(at - 1),
                    name(at),
                    z[at] - z[at - 1],
                    mean,
                    GAP_TOLERANCE * 100.0
                ),
            ));
        }
        if worst > 1e-4 * mean {
            warnings.push(format!(
                "slice gaps vary by up to {:.3} mm around {:.4} mm: loaded at the mean spacing",
                worst, mean
            ));
        }
        let (p0, p1) = (
            slices[0].2.unwrap_or_default(),
            slices[n - 1].2.unwrap_or_default(),
        );
        k_axis = sub(p1, p0).map(|c| c / (n - 1) as f64);
        origin = p0;
        let cos = dot(k_axis, normal) / norm(k_axis);
        if cos < (0.1f64).to_radians().cos() {
            warnings.push(format!("slice positions step {:.2}° off the slice normal (gantry tilt): the affine is sheared", cos.clamp(-1.0, 1.0).acos().to_degrees()));
        }
    } else if n > 1 {
        slices.sort_by_key(|s| (hs[s.0].instance, s.1));
        warnings.push(format!(
            "no slice positions: slices ordered by InstanceNumber/frame, spacing {} ({}), not oriented",
            norm(k_axis),
            if first.between.is_some() { "SpacingBetweenSlices" } else { "1 assumed" }
        ));
    }
    let dims = [cols, rows, n];
    let count = crate::decode::voxel_count(&dims, path, "Rows/Columns/slices")?;
    let axes = [u.map(|c| c * col_sp), v.map(|c| c * row_sp), k_axis];
    let grid = geom::grid_from_axes(
        dims,
        axes,
        origin,
        path,
        "ImageOrientationPatient/ImagePositionPatient",
    )?;

    // decode every file (in parallel), each checked against its header
    let sc = match (first.bits, first.signed) {
        (1, _) | (8, false) => Scalar::U8,
        (8, true) => Scalar::I8,
        (16, false) => Scalar::U16,
        (16, true) => Scalar::I16,
        (32, false) => Scalar::U32,
        _ => Scalar::I32,
    };
    let frame_bytes = rows * cols * sc.size();
    // what the headers claim, against the bytes the files hold, before anything is allocated
    pixels::check_sizes(&hs, frame_bytes, path)?;
    let mut buf = Buf::zeroed(sc, count, path)?;
    {
        // each slice's place in the volume goes to the file that holds it: the files (and
        // the frames of a multi-frame file) decode in parallel straight into the volume
        let mut places: Vec<Option<&mut [u8]>> = buf
            .bytes_mut()
            .chunks_exact_mut(frame_bytes)
            .map(Some)
            .collect();
        let mut jobs: Vec<Vec<(usize, &mut [u8])>> = hs.iter().map(|_| Vec::new()).collect();
        for (k, (hi, f, _)) in slices.iter().enumerate() {
            if let Some(dst) = places.get_mut(k).and_then(Option::take) {
                jobs[*hi].push((*f, dst));
            }
        }
        hs.par_iter()
            .zip(jobs.into_par_iter())
            .try_for_each(|(h, frames)| pixels::decode_file(h, frames))?;
    }
    buf.to_native(Endian::Little);
    pixels::mask_bits(&mut buf, first.stored_bits, first.bits);
    let same_rescale = hs
        .iter()
        .all(|h| h.slope == first.slope && h.inter == first.inter);
    let mut w2 = Vec::new();
    let data = buf.finish(&mut w2);
    let (data, rescale) = if same_rescale {
        crate::rescale::apply(data, first.slope, first.inter)
    } else {
        warnings.push("slices have different RescaleSlope/Intercept: each applied, float32".into());
        pixels::per_slice_rescale(data, &slices, &hs, rows * cols)
    };
    let volume = crate::make_volume(grid, data, path)?;
    Ok(Loaded {
        volume,
        oriented: positioned || (iop.is_some() && n == 1 && !first.positions.is_empty()),
        stored_type: sc.name().into(),
        rescale,
        warnings,
        modality: first.modality.clone(),
    })
}
