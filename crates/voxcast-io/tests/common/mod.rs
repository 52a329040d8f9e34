//! Small test files of every format, built byte by byte (not with voxcast's writers, so that
//! reading them tests the readers against the formats' specifications).
#![allow(dead_code)]

use std::io::Write;
use std::path::{Path, PathBuf};

/// The value at grid point (i, j, k) in every fixture: distinct, exact in 16-bit types.
pub fn value(i: usize, j: usize, k: usize) -> i64 {
    (i + 10 * j + 100 * k) as i64
}

pub const DIMS: [usize; 3] = [4, 3, 2];

/// The fixture values, x fastest.
pub fn values(dims: [usize; 3]) -> Vec<i64> {
    let mut v = Vec::new();
    for k in 0..dims[2] {
        for j in 0..dims[1] {
            for i in 0..dims[0] {
                v.push(value(i, j, k));
            }
        }
    }
    v
}

pub fn i16_le(v: &[i64]) -> Vec<u8> {
    v.iter().flat_map(|&x| (x as i16).to_le_bytes()).collect()
}
pub fn i16_be(v: &[i64]) -> Vec<u8> {
    v.iter().flat_map(|&x| (x as i16).to_be_bytes()).collect()
}
pub fn f32_le(v: &[i64]) -> Vec<u8> {
    v.iter().flat_map(|&x| (x as f32).to_le_bytes()).collect()
}

pub fn gzip(b: &[u8]) -> Vec<u8> {
    let mut z = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
    z.write_all(b).unwrap();
    z.finish().unwrap()
}
pub fn zlib(b: &[u8]) -> Vec<u8> {
    let mut z = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::default());
    z.write_all(b).unwrap();
    z.finish().unwrap()
}
pub fn bzip2(b: &[u8]) -> Vec<u8> {
    let mut z = bzip2::write::BzEncoder::new(Vec::new(), bzip2::Compression::default());
    z.write_all(b).unwrap();
    z.finish().unwrap()
}

/// A fresh empty directory under the system temp dir.
pub fn tmpdir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("voxcast-io-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// NRRD: LPS, a negative first axis, origin (10, 20, 30), spacing (0.5, 0.75, 2).
pub fn nrrd(encoding: &str, big: bool) -> Vec<u8> {
    let v = values(DIMS);
    let data = if encoding == "ascii" {
        v.iter()
            .map(|x| x.to_string())
            .collect::<Vec<_>>()
            .join(" ")
            .into_bytes()
    } else {
        let raw = if big { i16_be(&v) } else { i16_le(&v) };
        match encoding {
            "gzip" => gzip(&raw),
            "bzip2" => bzip2(&raw),
            _ => raw,
        }
    };
    let mut h = format!(
        "NRRD0004\n# test\ntype: short\ndimension: 3\nspace: left-posterior-superior\nsizes: 4 3 2\n\
         space directions: (-0.5,0,0) (0,0.75,0) (0,0,2)\nkinds: domain domain domain\nendian: {}\n\
         encoding: {encoding}\nspace origin: (10,20,30)\nkey:=value\n\n",
        if big { "big" } else { "little" }
    )
    .into_bytes();
    h.extend(data);
    h
}

/// NIfTI-1 single file: int16, sform with RAS spacing (2, 3, 4), origin RAS (-1, -2, -3),
/// scl_slope 2, scl_inter -5, big- or little-endian.
pub fn nifti(big: bool) -> Vec<u8> {
    let mut h = vec![0u8; 352];
    let w16 = |h: &mut Vec<u8>, o: usize, x: i16| {
        h[o..o + 2].copy_from_slice(&if big {
            x.to_be_bytes()
        } else {
            x.to_le_bytes()
        })
    };
    let w32 = |h: &mut Vec<u8>, o: usize, x: i32| {
        h[o..o + 4].copy_from_slice(&if big {
            x.to_be_bytes()
        } else {
            x.to_le_bytes()
        })
    };
    let wf = |h: &mut Vec<u8>, o: usize, x: f32| {
        h[o..o + 4].copy_from_slice(&if big {
            x.to_be_bytes()
        } else {
            x.to_le_bytes()
        })
    };
    w32(&mut h, 0, 348);
    for (i, d) in [3i16, 4, 3, 2, 1, 1, 1, 1].iter().enumerate() {
        w16(&mut h, 40 + 2 * i, *d);
    }
    w16(&mut h, 70, 4);
    w16(&mut h, 72, 16);
    for (i, p) in [1f32, 2., 3., 4., 1., 1., 1., 1.].iter().enumerate() {
        wf(&mut h, 76 + 4 * i, *p);
    }
    wf(&mut h, 108, 352.0);
    wf(&mut h, 112, 2.0);
    wf(&mut h, 116, -5.0);
    w16(&mut h, 254, 1);
    let srow = [[2f32, 0., 0., -1.], [0., 3., 0., -2.], [0., 0., 4., -3.]];
    for (r, row) in srow.iter().enumerate() {
        for (c, x) in row.iter().enumerate() {
            wf(&mut h, 280 + 16 * r + 4 * c, *x);
        }
    }
    h[344..348].copy_from_slice(b"n+1\0");
    let v = values(DIMS);
    h.extend(if big { i16_be(&v) } else { i16_le(&v) });
    h
}

/// `.npy` of shape (2, 3, 4) = [z, y, x], C or Fortran order, `<i2`.
pub fn npy(fortran: bool) -> Vec<u8> {
    let mut h = format!(
        "{{'descr': '<i2', 'fortran_order': {}, 'shape': (2, 3, 4), }}",
        if fortran { "True" } else { "False" }
    );
    while (10 + h.len() + 1) % 64 != 0 {
        h.push(' ');
    }
    h.push('\n');
    let mut b = b"\x93NUMPY\x01\x00".to_vec();
    b.extend((h.len() as u16).to_le_bytes());
    b.extend(h.as_bytes());
    let mut vals = Vec::new();
    if fortran {
        for i in 0..4 {
            for j in 0..3 {
                for k in 0..2 {
                    vals.push(value(i, j, k)); // a[k, j, i] with k fastest
                }
            }
        }
    } else {
        vals = values(DIMS);
    }
    b.extend(i16_le(&vals));
    b
}

/// MetaImage `.mha` with a rotation (axis i along +y, j along −x), raw or zlib.
pub fn mha(compressed: bool) -> Vec<u8> {
    let raw = i16_le(&values(DIMS));
    let data = if compressed { zlib(&raw) } else { raw };
    let mut h = format!(
        "ObjectType = Image\nNDims = 3\nBinaryData = True\nBinaryDataByteOrderMSB = False\nCompressedData = {}\n{}\
         TransformMatrix = 0 1 0 -1 0 0 0 0 1\nOffset = 5 6 7\nElementSpacing = 1 2 3\nDimSize = 4 3 2\n\
         ElementType = MET_SHORT\nElementDataFile = LOCAL\n",
        if compressed { "True" } else { "False" },
        if compressed { format!("CompressedDataSize = {}\n", data.len()) } else { String::new() }
    )
    .into_bytes();
    h.extend(data);
    h
}

/// VTK XML image data: `kind` is ascii, binary, binary-zlib, appended or appended-zlib;
/// Int64 values (the geology file's type), UInt64 headers.
pub fn vti(kind: &str) -> Vec<u8> {
    use base64::Engine;
    let b64 = base64::engine::general_purpose::STANDARD;
    let v = values(DIMS);
    let raw: Vec<u8> = v.iter().flat_map(|x| x.to_le_bytes()).collect();
    let zl = kind.ends_with("zlib");
    let block = |raw: &[u8]| -> (Vec<u8>, Vec<u8>) {
        if zl {
            let c = zlib(raw);
            let mut h = Vec::new();
            for w in [1u64, raw.len() as u64, raw.len() as u64, c.len() as u64] {
                h.extend(w.to_le_bytes());
            }
            (h, c)
        } else {
            ((raw.len() as u64).to_le_bytes().to_vec(), raw.to_vec())
        }
    };
    let comp = if zl {
        " compressor=\"vtkZLibDataCompressor\""
    } else {
        ""
    };
    let (fmt, inline, appended) = match kind {
        "ascii" => (
            "ascii",
            v.iter()
                .map(|x| x.to_string())
                .collect::<Vec<_>>()
                .join(" "),
            None,
        ),
        k if k.starts_with("binary") => {
            let (h, d) = block(&raw);
            (
                "binary",
                format!("{}{}", b64.encode(h), b64.encode(d)),
                None,
            )
        }
        _ => {
            let (h, d) = block(&raw);
            let mut a = h;
            a.extend(d);
            ("appended", String::new(), Some(a))
        }
    };
    let mut s = format!(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"ImageData\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\"{comp}>\n\
         <ImageData WholeExtent=\"0 3 0 2 0 1\" Origin=\"1 2 3\" Spacing=\"0.5 0.25 2\">\n<Piece Extent=\"0 3 0 2 0 1\">\n\
         <PointData Scalars=\"values\">\n<DataArray type=\"Int64\" Name=\"values\" format=\"{fmt}\" offset=\"0\">{inline}</DataArray>\n\
         </PointData>\n<CellData>\n</CellData>\n</Piece>\n</ImageData>\n"
    )
    .into_bytes();
    if let Some(a) = appended {
        s.extend(b"<AppendedData encoding=\"raw\">\n_");
        s.extend(a);
        s.extend(b"\n</AppendedData>\n");
    }
    s.extend(b"</VTKFile>\n");
    s
}

/// Legacy VTK structured points, binary (big-endian) float or ASCII.
pub fn vtk_legacy(binary: bool) -> Vec<u8> {
    let v = values(DIMS);
    let mut s = format!(
        "# vtk DataFile Version 3.0\ntest\n{}\nDATASET STRUCTURED_POINTS\nDIMENSIONS 4 3 2\nSPACING 1 2 3\nORIGIN -1 -2 -3\n\
         POINT_DATA 24\nSCALARS values float 1\nLOOKUP_TABLE default\n",
        if binary { "BINARY" } else { "ASCII" }
    )
    .into_bytes();
    if binary {
        s.extend(v.iter().flat_map(|&x| (x as f32).to_be_bytes()));
    } else {
        s.extend(
            v.iter()
                .map(|x| x.to_string())
                .collect::<Vec<_>>()
                .join("\n")
                .into_bytes(),
        );
    }
    s
}

/// MRC2014 map: file columns = Y, rows = X, sections = Z (mapc 2, mapr 1, maps 3), float32,
/// voxel size (0.5, 1.5, 2) Å, nxstart (cols) 1, nystart (rows) 2, nzstart 3, an extended
/// header of 80 bytes.
pub fn mrc() -> Vec<u8> {
    let mut h = vec![0u8; 1024];
    let wi =
        |h: &mut Vec<u8>, w: usize, x: i32| h[4 * w..4 * w + 4].copy_from_slice(&x.to_le_bytes());
    let wf =
        |h: &mut Vec<u8>, w: usize, x: f32| h[4 * w..4 * w + 4].copy_from_slice(&x.to_le_bytes());
    // world X has 4 points, Y 3, Z 2; columns run along Y
    wi(&mut h, 0, 3);
    wi(&mut h, 1, 4);
    wi(&mut h, 2, 2);
    wi(&mut h, 3, 2);
    wi(&mut h, 4, 1);
    wi(&mut h, 5, 2);
    wi(&mut h, 6, 3);
    wi(&mut h, 7, 4);
    wi(&mut h, 8, 3);
    wi(&mut h, 9, 2);
    wf(&mut h, 10, 2.0);
    wf(&mut h, 11, 4.5);
    wf(&mut h, 12, 4.0);
    for w in 13..16 {
        wf(&mut h, w, 90.0);
    }
    wi(&mut h, 16, 2);
    wi(&mut h, 17, 1);
    wi(&mut h, 18, 3);
    wi(&mut h, 23, 80);
    h[208..212].copy_from_slice(b"MAP ");
    h[212] = 0x44;
    h[213] = 0x44;
    h.extend(vec![0u8; 80]);
    let mut vals = Vec::new();
    for k in 0..2 {
        for i in 0..4 {
            for j in 0..3 {
                vals.push(value(i, j, k)); // columns (Y) fastest, then rows (X)
            }
        }
    }
    h.extend(f32_le(&vals));
    h
}

pub fn save(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, bytes).unwrap();
    p
}

/// Every fixture: (file name, bytes).
pub fn all() -> Vec<(String, Vec<u8>)> {
    let mut v = vec![
        ("raw.nrrd".to_string(), nrrd("raw", false)),
        ("big.nrrd".into(), nrrd("raw", true)),
        ("gz.nrrd".into(), nrrd("gzip", false)),
        ("bz.nrrd".into(), nrrd("bzip2", true)),
        ("ascii.nrrd".into(), nrrd("ascii", false)),
        ("le.nii".into(), nifti(false)),
        ("be.nii".into(), nifti(true)),
        ("gz.nii.gz".into(), gzip(&nifti(false))),
        ("two.nii".into(), nifti2()),
        ("c.npy".into(), npy(false)),
        ("f.npy".into(), npy(true)),
        ("raw.mha".into(), mha(false)),
        ("zlib.mha".into(), mha(true)),
        ("bin.vtk".into(), vtk_legacy(true)),
        ("ascii.vtk".into(), vtk_legacy(false)),
        ("map.mrc".into(), mrc()),
    ];
    for k in [
        "ascii",
        "binary",
        "binary-zlib",
        "appended",
        "appended-zlib",
    ] {
        v.push((format!("{k}.vti"), vti(k)));
    }
    v
}

/// One DICOM slice (explicit VR little endian CT): uint16 pixels `pixels` (cols × rows, x
/// fastest), RescaleIntercept −1024, SliceThickness 5 (deliberately not the spacing).
pub struct DicomSlice<'a> {
    pub series: &'a str,
    pub iop: [f64; 6],
    pub ipp: [f64; 3],
    pub spacing: [f64; 2],
    pub rows: u16,
    pub cols: u16,
    pub instance: i32,
    pub pixels: Vec<u16>,
}

pub fn dicom_slice(s: &DicomSlice) -> Vec<u8> {
    use dicom_core::{DataElement, PrimitiveValue, VR};
    use dicom_dictionary_std::tags;
    let ds = |v: &[f64]| {
        PrimitiveValue::from(
            v.iter()
                .map(|x| format!("{x}"))
                .collect::<Vec<_>>()
                .join("\\"),
        )
    };
    let mut o = dicom_object::InMemDicomObject::new_empty();
    let uid = format!("{}.{}", s.series, s.instance);
    o.put(DataElement::new(
        tags::SOP_CLASS_UID,
        VR::UI,
        PrimitiveValue::from("1.2.840.10008.5.1.4.1.1.2"),
    ));
    o.put(DataElement::new(
        tags::SOP_INSTANCE_UID,
        VR::UI,
        PrimitiveValue::from(uid.as_str()),
    ));
    o.put(DataElement::new(
        tags::MODALITY,
        VR::CS,
        PrimitiveValue::from("CT"),
    ));
    o.put(DataElement::new(
        tags::SERIES_INSTANCE_UID,
        VR::UI,
        PrimitiveValue::from(s.series),
    ));
    o.put(DataElement::new(
        tags::INSTANCE_NUMBER,
        VR::IS,
        PrimitiveValue::from(s.instance.to_string()),
    ));
    o.put(DataElement::new(
        tags::IMAGE_POSITION_PATIENT,
        VR::DS,
        ds(&s.ipp),
    ));
    o.put(DataElement::new(
        tags::IMAGE_ORIENTATION_PATIENT,
        VR::DS,
        ds(&s.iop),
    ));
    o.put(DataElement::new(tags::SLICE_THICKNESS, VR::DS, ds(&[5.0])));
    o.put(DataElement::new(
        tags::SAMPLES_PER_PIXEL,
        VR::US,
        PrimitiveValue::from(1u16),
    ));
    o.put(DataElement::new(
        tags::PHOTOMETRIC_INTERPRETATION,
        VR::CS,
        PrimitiveValue::from("MONOCHROME2"),
    ));
    o.put(DataElement::new(
        tags::ROWS,
        VR::US,
        PrimitiveValue::from(s.rows),
    ));
    o.put(DataElement::new(
        tags::COLUMNS,
        VR::US,
        PrimitiveValue::from(s.cols),
    ));
    o.put(DataElement::new(
        tags::PIXEL_SPACING,
        VR::DS,
        ds(&s.spacing),
    ));
    o.put(DataElement::new(
        tags::BITS_ALLOCATED,
        VR::US,
        PrimitiveValue::from(16u16),
    ));
    o.put(DataElement::new(
        tags::BITS_STORED,
        VR::US,
        PrimitiveValue::from(12u16),
    ));
    o.put(DataElement::new(
        tags::HIGH_BIT,
        VR::US,
        PrimitiveValue::from(11u16),
    ));
    o.put(DataElement::new(
        tags::PIXEL_REPRESENTATION,
        VR::US,
        PrimitiveValue::from(0u16),
    ));
    o.put(DataElement::new(
        tags::RESCALE_INTERCEPT,
        VR::DS,
        ds(&[-1024.0]),
    ));
    o.put(DataElement::new(tags::RESCALE_SLOPE, VR::DS, ds(&[1.0])));
    o.put(DataElement::new(
        tags::PIXEL_DATA,
        VR::OW,
        PrimitiveValue::U16(s.pixels.clone().into()),
    ));
    let meta = dicom_object::meta::FileMetaTableBuilder::new()
        .transfer_syntax("1.2.840.10008.1.2.1")
        .media_storage_sop_class_uid("1.2.840.10008.5.1.4.1.1.2")
        .media_storage_sop_instance_uid(uid.as_str());
    let f = o.with_meta(meta).unwrap();
    let mut out = Vec::new();
    f.write_all(&mut out).unwrap();
    out
}

/// NIfTI-2 single file: float32, sform RAS diag(0.5, 0.5, 1.5), origin RAS (3, 4, 5), no rescale.
pub fn nifti2() -> Vec<u8> {
    let mut h = vec![0u8; 544];
    h[0..4].copy_from_slice(&540i32.to_le_bytes());
    h[4..12].copy_from_slice(b"n+2\0\r\n\x1a\n");
    h[12..14].copy_from_slice(&16i16.to_le_bytes());
    h[14..16].copy_from_slice(&32i16.to_le_bytes());
    for (i, d) in [3i64, 4, 3, 2, 1, 1, 1, 1].iter().enumerate() {
        h[16 + 8 * i..24 + 8 * i].copy_from_slice(&d.to_le_bytes());
    }
    for (i, p) in [1f64, 0.5, 0.5, 1.5, 1.0, 1.0, 1.0, 1.0].iter().enumerate() {
        h[104 + 8 * i..112 + 8 * i].copy_from_slice(&p.to_le_bytes());
    }
    h[168..176].copy_from_slice(&544i64.to_le_bytes());
    h[348..352].copy_from_slice(&1i32.to_le_bytes());
    let srow = [[0.5f64, 0., 0., 3.], [0., 0.5, 0., 4.], [0., 0., 1.5, 5.]];
    for (r, row) in srow.iter().enumerate() {
        for (c, x) in row.iter().enumerate() {
            h[400 + 32 * r + 8 * c..408 + 32 * r + 8 * c].copy_from_slice(&x.to_le_bytes());
        }
    }
    h.extend(f32_le(&values(DIMS)));
    h
}

/// The data folder of `scripts/fetch-data`: `$VOXCAST_DATA`, else
/// `${XDG_CACHE_HOME:-~/.cache}/voxcast/data` when it exists.
pub fn data_root() -> Option<PathBuf> {
    if let Some(d) = std::env::var_os("VOXCAST_DATA") {
        return Some(PathBuf::from(d));
    }
    let cache = std::env::var_os("XDG_CACHE_HOME")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".cache")))?;
    let d = cache.join("voxcast").join("data");
    d.is_dir().then_some(d)
}

/// Pixel data of [`dicom_image`]: native bytes, or encapsulated fragments (one per frame).
pub enum Px {
    Native(Vec<u8>),
    Fragments(Vec<Vec<u8>>),
}

/// A DICOM file (transfer syntax `ts`) of `frames` frames of `cols`×`rows` unsigned samples
/// of `bits` bits (BitsStored = BitsAllocated), with the pixel data `px` as given: the sizes
/// need not agree, so that hostile files can be written too.
pub fn dicom_image(ts: &str, rows: u16, cols: u16, frames: u32, bits: u16, px: Px) -> Vec<u8> {
    use dicom_core::value::{PixelFragmentSequence, Value};
    use dicom_core::{DataElement, PrimitiveValue, VR};
    use dicom_dictionary_std::tags;
    let mut o = dicom_object::InMemDicomObject::new_empty();
    let us = |o: &mut dicom_object::InMemDicomObject, t, v: u16| {
        o.put(DataElement::new(t, VR::US, PrimitiveValue::from(v)));
    };
    o.put(DataElement::new(
        tags::SOP_CLASS_UID,
        VR::UI,
        PrimitiveValue::from("1.2.840.10008.5.1.4.1.1.7"),
    ));
    o.put(DataElement::new(
        tags::SOP_INSTANCE_UID,
        VR::UI,
        PrimitiveValue::from("1.2.3.4.5"),
    ));
    o.put(DataElement::new(
        tags::SERIES_INSTANCE_UID,
        VR::UI,
        PrimitiveValue::from("1.2.3.4"),
    ));
    o.put(DataElement::new(
        tags::PHOTOMETRIC_INTERPRETATION,
        VR::CS,
        PrimitiveValue::from("MONOCHROME2"),
    ));
    if frames != 1 {
        o.put(DataElement::new(
            tags::NUMBER_OF_FRAMES,
            VR::IS,
            PrimitiveValue::from(frames.to_string()),
        ));
    }
    us(&mut o, tags::SAMPLES_PER_PIXEL, 1);
    us(&mut o, tags::ROWS, rows);
    us(&mut o, tags::COLUMNS, cols);
    us(&mut o, tags::BITS_ALLOCATED, bits);
    us(&mut o, tags::BITS_STORED, bits);
    us(&mut o, tags::HIGH_BIT, bits - 1);
    us(&mut o, tags::PIXEL_REPRESENTATION, 0);
    match px {
        Px::Native(b) => o.put(DataElement::new(
            tags::PIXEL_DATA,
            VR::OB,
            PrimitiveValue::from(b),
        )),
        Px::Fragments(f) => o.put(DataElement::new(
            tags::PIXEL_DATA,
            VR::OB,
            Value::from(PixelFragmentSequence::new(vec![], f)),
        )),
    };
    let meta = dicom_object::meta::FileMetaTableBuilder::new()
        .transfer_syntax(ts)
        .media_storage_sop_class_uid("1.2.840.10008.5.1.4.1.1.7")
        .media_storage_sop_instance_uid("1.2.3.4.5");
    let f = o.with_meta(meta).unwrap();
    let mut out = Vec::new();
    f.write_all(&mut out).unwrap();
    out
}

/// The peak resident memory of this process so far, in bytes (Linux; `None` elsewhere).
pub fn peak_rss() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let l = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = l.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

mod dicom_raw;
// Each test binary uses its own part of the shared helpers.
#[allow(unused_imports)]
pub use dicom_raw::*;
