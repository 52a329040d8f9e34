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

use dicom_core::{PrimitiveValue, VR};
use dicom_dictionary_std::tags;
use dicom_object::InMemDicomObject;
use rayon::prelude::*;
use voxcast::{Error, Result};

use crate::decode::{Buf, Endian, Scalar};
use crate::geom;
use crate::{Loaded, ReadOptions};

mod codec;
mod jpeg12;
mod pixels;
mod scan;
mod source;

/// Allowed variation of the gaps between slice positions, relative to their mean.
const GAP_TOLERANCE: f64 = 0.02;
/// Files more than this are not searched for (a hostile tree).
const MAX_FILES: usize = 100_000;

/// What one file's header says.
struct Header {
    path: PathBuf,
    series: String,
    instance: i64,
    rows: usize,
    cols: usize,
    frames: usize,
    bits: u16,
    stored_bits: u16,
    signed: bool,
    iop: Option<[f64; 6]>,
    spacing: Option<[f64; 2]>,
    /// One position per frame (or none known).
    positions: Vec<[f64; 3]>,
    slope: f64,
    inter: f64,
    between: Option<f64>,
    /// What the pre-flight walk found, and what dicom-rs is to read.
    plan: scan::Plan,
    /// PhotometricInterpretation.
    photometric: String,
    /// A ModalityLUTSequence (a lookup table in place of RescaleSlope/Intercept).
    modality_lut: bool,
    /// The file's length in bytes.
    file_len: u64,
}

/// A file of a folder that could not be used, and the series the walk saw it in.
struct Skipped {
    error: Error,
    series: Option<String>,
}

/// The value of element `t`. An element of VR UN with a standard tag (written by a tool
/// that did not know it, as in pydicom's `explicit_VR-UN.dcm`) is decoded by the
/// dictionary's VR, as pydicom does: its bytes are the value in little endian.
fn prim(obj: &InMemDicomObject, t: dicom_object::Tag) -> Option<PrimitiveValue> {
    use dicom_core::dictionary::{DataDictionary, DataDictionaryEntry};
    let e = obj.element_opt(t).ok().flatten()?;
    if e.vr() != VR::UN {
        return e.value().primitive().cloned();
    }
    let b = e.to_bytes().ok()?;
    let vr = dicom_dictionary_std::StandardDataDictionary
        .by_tag(t)?
        .vr()
        .relaxed();
    let words = |n: usize| b.chunks_exact(n);
    Some(match vr {
        VR::US => PrimitiveValue::U16(words(2).map(|w| u16::from_le_bytes([w[0], w[1]])).collect()),
        VR::SS => PrimitiveValue::I16(words(2).map(|w| i16::from_le_bytes([w[0], w[1]])).collect()),
        VR::UL => PrimitiveValue::U32(
            words(4)
                .map(|w| u32::from_le_bytes([w[0], w[1], w[2], w[3]]))
                .collect(),
        ),
        VR::SL => PrimitiveValue::I32(
            words(4)
                .map(|w| i32::from_le_bytes([w[0], w[1], w[2], w[3]]))
                .collect(),
        ),
        VR::FD => PrimitiveValue::F64(
            words(8)
                .map(|w| f64::from_le_bytes(w.try_into().unwrap_or([0; 8])))
                .collect(),
        ),
        VR::FL => PrimitiveValue::F32(
            words(4)
                .map(|w| f32::from_le_bytes([w[0], w[1], w[2], w[3]]))
                .collect(),
        ),
        VR::SQ | VR::OB | VR::OW | VR::UN | VR::OF | VR::OD | VR::OL | VR::OV => return None,
        // text
        _ => {
            let text = String::from_utf8_lossy(&b).to_string();
            PrimitiveValue::Strs(text.split('\\').map(str::to_string).collect())
        }
    })
}
fn s(obj: &InMemDicomObject, t: dicom_object::Tag) -> Option<String> {
    prim(obj, t).map(|v| v.to_str().trim().trim_end_matches('\0').to_string())
}
fn fs(obj: &InMemDicomObject, t: dicom_object::Tag) -> Option<Vec<f64>> {
    prim(obj, t)
        .and_then(|v| v.to_multi_float64().ok())
        .filter(|v| v.iter().all(|x| x.is_finite()))
}
fn int(obj: &InMemDicomObject, t: dicom_object::Tag) -> Option<i64> {
    prim(obj, t).and_then(|v| v.to_int::<i64>().ok())
}
fn items(obj: &InMemDicomObject, t: dicom_object::Tag) -> &[InMemDicomObject] {
    obj.element_opt(t)
        .ok()
        .flatten()
        .and_then(|e| e.items())
        .unwrap_or(&[])
}
/// The first item of sequence `seq` in `obj` that holds `t`, searched as functional groups.
fn in_group(
    obj: &InMemDicomObject,
    seq: dicom_object::Tag,
    t: dicom_object::Tag,
) -> Option<Vec<f64>> {
    items(obj, seq).iter().find_map(|i| fs(i, t))
}

fn header(path: &Path) -> std::result::Result<Option<Header>, Skipped> {
    let mut series = None;
    header_in(path, &mut series).map_err(|error| Skipped { error, series })
}

fn header_in(path: &Path, series: &mut Option<String>) -> Result<Option<Header>> {
    let f = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let file_len = f.metadata().map_err(|e| Error::io(path, e))?.len();
    if file_len == 0 {
        return Ok(None);
    }
    // SAFETY: a read-only map (voxcast never writes to its inputs)
    let m = unsafe { memmap2::Mmap::map(&f) }.map_err(|e| Error::io(path, e))?;
    let plan = match scan::check(&m, path, series)? {
        scan::Scan::NotDicom => return Ok(None),
        scan::Scan::Walked(plan) => plan,
    };
    let obj =
        source::open(&m, path, &plan, Some(tags::PIXEL_DATA)).map_err(|x| Error::file(path, x))?;
    if let Some(uid) = s(&obj, tags::SERIES_INSTANCE_UID) {
        *series = Some(uid);
    }
    if obj
        .meta()
        .media_storage_sop_class_uid()
        .trim_end_matches('\0')
        == "1.2.840.10008.1.3.10"
    {
        return Ok(None); // DICOMDIR
    }
    let e = |m: String| Error::file(path, m);
    let Some(rows) = int(&obj, tags::ROWS) else {
        // a report or other non-image object: no slice of its series is missing
        *series = None;
        return Err(e("Rows: missing (not an image)".into()));
    };
    let cols = int(&obj, tags::COLUMNS).ok_or_else(|| e("Columns: missing".into()))?;
    if !(1..=65535).contains(&rows) || !(1..=65535).contains(&cols) {
        return Err(e(format!("Rows/Columns: {rows}×{cols}")));
    }
    let frames = int(&obj, tags::NUMBER_OF_FRAMES).unwrap_or(1);
    if !(1..=1_000_000).contains(&frames) {
        return Err(e(format!("NumberOfFrames: {frames}")));
    }
    let samples = int(&obj, tags::SAMPLES_PER_PIXEL).unwrap_or(1);
    if samples != 1 {
        return Err(e(format!(
            "SamplesPerPixel: {samples}; voxcast renders greyscale series"
        )));
    }
    let bits = int(&obj, tags::BITS_ALLOCATED).unwrap_or(16);
    if ![1, 8, 16, 32].contains(&bits) {
        return Err(e(format!("BitsAllocated: {bits}; 1, 8, 16 or 32 expected")));
    }
    let stored_bits = int(&obj, tags::BITS_STORED).unwrap_or(bits).clamp(1, bits);
    let shared = tags::SHARED_FUNCTIONAL_GROUPS_SEQUENCE;
    let per = items(&obj, tags::PER_FRAME_FUNCTIONAL_GROUPS_SEQUENCE);
    let group = |seq_item: dicom_object::Tag, t: dicom_object::Tag| -> Option<Vec<f64>> {
        fs(&obj, t)
            .or_else(|| {
                items(&obj, shared)
                    .iter()
                    .find_map(|g| in_group(g, seq_item, t))
            })
            .or_else(|| per.first().and_then(|g| in_group(g, seq_item, t)))
    };
    let iop = group(
        tags::PLANE_ORIENTATION_SEQUENCE,
        tags::IMAGE_ORIENTATION_PATIENT,
    )
    .filter(|v| v.len() == 6)
    .map(|v| [v[0], v[1], v[2], v[3], v[4], v[5]]);
    let spacing = group(tags::PIXEL_MEASURES_SEQUENCE, tags::PIXEL_SPACING)
        .filter(|v| v.len() == 2 && v[0] > 0.0 && v[1] > 0.0)
        .map(|v| [v[0], v[1]]);
    let between = group(tags::PIXEL_MEASURES_SEQUENCE, tags::SPACING_BETWEEN_SLICES)
        .and_then(|v| v.first().copied())
        .filter(|&x| x > 0.0);
    let mut positions: Vec<[f64; 3]> = Vec::new();
    if per.len() == frames as usize && frames > 1 {
        for g in per {
            match in_group(
                g,
                tags::PLANE_POSITION_SEQUENCE,
                tags::IMAGE_POSITION_PATIENT,
            )
            .filter(|v| v.len() == 3)
            {
                Some(v) => positions.push([v[0], v[1], v[2]]),
                None => {
                    positions.clear();
                    break;
                }
            }
        }
    } else if frames == 1 {
        if let Some(v) = fs(&obj, tags::IMAGE_POSITION_PATIENT).filter(|v| v.len() == 3) {
            positions.push([v[0], v[1], v[2]]);
        }
    }
    let pvt = tags::PIXEL_VALUE_TRANSFORMATION_SEQUENCE;
    let slope = group(pvt, tags::RESCALE_SLOPE)
        .and_then(|v| v.first().copied())
        .unwrap_or(1.0);
    let inter = group(pvt, tags::RESCALE_INTERCEPT)
        .and_then(|v| v.first().copied())
        .unwrap_or(0.0);
    Ok(Some(Header {
        path: path.to_path_buf(),
        series: s(&obj, tags::SERIES_INSTANCE_UID).unwrap_or_default(),
        instance: int(&obj, tags::INSTANCE_NUMBER).unwrap_or(0),
        rows: rows as usize,
        cols: cols as usize,
        frames: frames as usize,
        bits: bits as u16,
        stored_bits: stored_bits as u16,
        signed: int(&obj, tags::PIXEL_REPRESENTATION) == Some(1),
        iop,
        spacing,
        positions,
        slope,
        inter,
        between,
        photometric: s(&obj, tags::PHOTOMETRIC_INTERPRETATION).unwrap_or_default(),
        modality_lut: !items(&obj, tags::MODALITY_LUT_SEQUENCE).is_empty(),
        plan,
        file_len,
    }))
}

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
    })
}
