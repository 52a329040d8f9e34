//! MetaImage (`.mha` with the data after the header, `.mhd` with `ElementDataFile`).
//!
//! ITK's world is LPS, so `Offset` (or `Position`/`Origin`) and `TransformMatrix` (or
//! `Rotation`/`Orientation`) are used as they are. `TransformMatrix` lists the direction of
//! grid axis i first, then j, then k (each a world unit vector), as ITK writes it.
//! `CompressedData = True` is zlib; `HeaderSize` skips bytes (−1: the data end the file).
//! Multi-channel images (`ElementNumberOfChannels` 2 to 4, interleaved per voxel) are read
//! as channels (see `voxcast::channel`); more are refused.

use std::path::{Path, PathBuf};

use voxcast::{Error, Result};

use crate::decode::{self, Codec, Endian, Payload, Scalar};
use crate::geom;
use crate::{Loaded, ReadOptions};

fn scalar(t: &str, path: &Path) -> Result<Scalar> {
    Ok(match t {
        "MET_UCHAR" => Scalar::U8,
        "MET_CHAR" => Scalar::I8,
        "MET_USHORT" => Scalar::U16,
        "MET_SHORT" => Scalar::I16,
        "MET_UINT" | "MET_ULONG" => Scalar::U32,
        "MET_INT" | "MET_LONG" => Scalar::I32,
        "MET_LONG_LONG" => Scalar::I64,
        "MET_ULONG_LONG" => Scalar::U64,
        "MET_FLOAT" => Scalar::F32,
        "MET_DOUBLE" => Scalar::F64,
        _ => {
            return Err(Error::file(
                path,
                format!(
                    "ElementType: '{}' is not a scalar type voxcast reads",
                    t.chars().take(40).collect::<String>()
                ),
            ))
        }
    })
}

fn truthy(v: &str) -> bool {
    matches!(v.to_lowercase().as_str(), "true" | "1" | "yes")
}

/// Reads a MetaImage file.
pub fn read(path: &Path, opts: &ReadOptions) -> Result<Loaded> {
    let head = decode::read_head(path, 1 << 20)?;
    let mut fields: Vec<(String, String)> = Vec::new();
    let mut pos = 0;
    let mut data_at = None;
    while pos < head.len() {
        let end = head[pos..]
            .iter()
            .position(|&b| b == b'\n')
            .map_or(head.len(), |e| pos + e);
        let line = String::from_utf8_lossy(&head[pos..end]).trim().to_string();
        pos = (end + 1).min(head.len());
        if line.is_empty() {
            continue;
        }
        let (k, v) = line.split_once('=').ok_or_else(|| {
            let detail = format!(
                "header line '{}' is not 'Key = Value'",
                line.chars().take(60).collect::<String>()
            );
            if fields.is_empty() {
                crate::sniff::not_format(path, "MetaImage", &detail, &head[..head.len().min(256)])
            } else {
                Error::file(path, detail)
            }
        })?;
        let (k, v) = (k.trim().to_string(), v.trim().to_string());
        let last = k == "ElementDataFile";
        fields.push((k, v));
        if last {
            data_at = Some(pos as u64);
            break; // ElementDataFile is the last field; data may follow
        }
    }
    let get = |k: &str| {
        fields
            .iter()
            .find(|(f, _)| f.eq_ignore_ascii_case(k))
            .map(|(_, v)| v.as_str())
    };
    let need =
        |k: &str| get(k).ok_or_else(|| Error::file(path, format!("{k}: required field missing")));
    if let Some(o) = get("ObjectType") {
        if !o.eq_ignore_ascii_case("Image") {
            return Err(Error::file(path, format!("ObjectType: '{o}' is not Image")));
        }
    }
    let nd = geom::size(need("NDims")?, path, "NDims")?;
    if !(2..=3).contains(&nd) {
        return Err(Error::file(
            path,
            format!("NDims: {nd}; voxcast reads 2-D and 3-D images"),
        ));
    }
    let ds: Vec<usize> = need("DimSize")?
        .split_whitespace()
        .map(|s| geom::size(s, path, "DimSize"))
        .collect::<Result<_>>()?;
    if ds.len() != nd {
        return Err(Error::file(
            path,
            format!("DimSize: {} sizes for NDims {nd}", ds.len()),
        ));
    }
    let mut dims = [1usize; 3];
    dims[..nd].copy_from_slice(&ds);
    // Channels are interleaved per voxel (ITK's vector images).
    let channels = match get("ElementNumberOfChannels") {
        None => 1,
        Some(c) => geom::size(c, path, "ElementNumberOfChannels")?,
    };
    crate::channels::check_count(channels, path, "ElementNumberOfChannels")?;
    let count = decode::voxel_count(&[dims[0], dims[1], dims[2], channels], path, "DimSize")?;
    let sc = scalar(need("ElementType")?, path)?;
    let fill = |k: &[&str], default: f64, n: usize| -> Result<Vec<f64>> {
        for key in k {
            if let Some(v) = get(key) {
                let mut x = geom::nums(v, n, path, key)?;
                x.resize(3, default);
                return Ok(x);
            }
        }
        Ok(vec![default; 3])
    };
    let spacing = fill(&["ElementSpacing", "ElementSize"], 1.0, nd)?;
    let origin = fill(&["Offset", "Position", "Origin"], 0.0, nd)?;
    let mut dir = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    let mut oriented = false;
    for key in ["TransformMatrix", "Rotation", "Orientation"] {
        if let Some(v) = get(key) {
            let m = geom::nums(v, nd * nd, path, key)?;
            for a in 0..nd {
                for r in 0..nd {
                    dir[a][r] = m[a * nd + r];
                }
            }
            oriented = true;
            break;
        }
    }
    let axes = [0, 1, 2].map(|a| dir[a].map(|x| x * spacing[a]));
    let grid = geom::grid_from_axes(
        dims,
        axes,
        [origin[0], origin[1], origin[2]],
        path,
        "ElementSpacing/TransformMatrix",
    )?;

    let msb = get("ElementByteOrderMSB")
        .or_else(|| get("BinaryDataByteOrderMSB"))
        .is_some_and(truthy);
    let endian = if msb { Endian::Big } else { Endian::Little };
    let compressed = get("CompressedData").is_some_and(truthy);
    let binary = get("BinaryData").is_none_or(truthy);
    let codec = match (compressed, binary) {
        (true, _) => Codec::Zlib,
        (false, true) => Codec::Raw,
        (false, false) => Codec::Ascii,
    };
    let edf = need("ElementDataFile")?;
    let (dpath, mut offset): (PathBuf, u64) = if edf.eq_ignore_ascii_case("LOCAL") {
        (path.to_path_buf(), data_at.unwrap_or(head.len() as u64))
    } else if edf.starts_with("LIST") || edf.contains('%') {
        return Err(Error::file(
            path,
            "ElementDataFile: lists and patterns of slice files are not supported",
        ));
    } else {
        let p = Path::new(edf);
        (
            if p.is_absolute() {
                p.to_path_buf()
            } else {
                path.parent().unwrap_or(Path::new(".")).join(p)
            },
            0,
        )
    };
    if let Some(hs) = get("HeaderSize") {
        if hs.trim() == "-1" {
            let len = std::fs::metadata(&dpath)
                .map_err(|e| Error::io(&dpath, e))?
                .len();
            let bytes = (count as u64).saturating_mul(sc.size() as u64);
            offset = len.checked_sub(bytes).ok_or_else(|| {
                Error::file(
                    &dpath,
                    format!("DimSize: {bytes} bytes of voxels, the file has {len}"),
                )
            })?;
        } else {
            offset = offset.saturating_add(geom::size(hs, path, "HeaderSize")? as u64);
        }
    }
    let p = Payload {
        path: &dpath,
        offset,
        codec,
        scalar: sc,
        endian,
        count,
        field: "DimSize",
        mmap: opts.memory_map,
    };
    let mut warnings = Vec::new();
    let data = decode::load_data(&p, &mut warnings)?;
    // `Modality = MET_MOD_CT` (ITK's spelling) names the modality as DICOM does.
    let modality = get("Modality")
        .map(|m| m.trim().trim_start_matches("MET_MOD_").to_ascii_uppercase())
        .filter(|m| !m.is_empty() && m != "UNKNOWN");
    let volume = match channels {
        1 => crate::make_volume(grid, data, path)?,
        n => crate::channels::volume_of(grid, crate::channels::split(&data, n, 1), path)?,
    };
    Ok(Loaded::plain(volume, oriented, sc.name(), warnings).with_modality(modality))
}
