//! One file's header: what the pre-flight walk planned, then the elements voxcast uses, as
//! dicom-rs parses them up to the pixel data.

use std::path::{Path, PathBuf};

use dicom_core::{PrimitiveValue, VR};
use dicom_dictionary_std::tags;
use dicom_object::InMemDicomObject;
use voxcast::{Error, Result};

use super::{scan, source};

/// What one file's header says.
pub(super) struct Header {
    pub(super) path: PathBuf,
    pub(super) series: String,
    /// Modality (0008,0060), e.g. `CT`.
    pub(super) modality: Option<String>,
    pub(super) instance: i64,
    pub(super) rows: usize,
    pub(super) cols: usize,
    pub(super) frames: usize,
    pub(super) bits: u16,
    pub(super) stored_bits: u16,
    pub(super) signed: bool,
    pub(super) iop: Option<[f64; 6]>,
    pub(super) spacing: Option<[f64; 2]>,
    /// One position per frame (or none known).
    pub(super) positions: Vec<[f64; 3]>,
    pub(super) slope: f64,
    pub(super) inter: f64,
    pub(super) between: Option<f64>,
    /// What the pre-flight walk found, and what dicom-rs is to read.
    pub(super) plan: scan::Plan,
    /// PhotometricInterpretation.
    pub(super) photometric: String,
    /// A ModalityLUTSequence (a lookup table in place of RescaleSlope/Intercept).
    pub(super) modality_lut: bool,
    /// The file's length in bytes.
    pub(super) file_len: u64,
}

/// A file of a folder that could not be used, and the series the walk saw it in.
pub(super) struct Skipped {
    pub(super) error: Error,
    pub(super) series: Option<String>,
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

pub(super) fn header(path: &Path) -> std::result::Result<Option<Header>, Skipped> {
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
        modality: s(&obj, tags::MODALITY)
            .map(|m| m.to_ascii_uppercase())
            .filter(|m| !m.is_empty()),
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
