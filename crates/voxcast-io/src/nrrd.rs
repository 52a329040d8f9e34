//! NRRD (`.nrrd` with attached data, `.nhdr` with a detached data file).
//!
//! Reads every scalar type, both endians, raw / gzip / bzip2 / ascii encodings, `space`,
//! `space directions`, `space origin` (converted to LPS), `spacings` when there are no space
//! directions, `byte skip` (including −1) and `line skip`. 2-D images load as one slice. A
//! leading non-spatial axis (`kinds` vector/RGB-color/list…, or `none` in space directions)
//! of 2 to 4 components is read as channels (one volume per component, see
//! `voxcast::channel`); more are refused.

use std::io::Write;
use std::path::{Path, PathBuf};

use voxcast::{Error, Result, Volume, VoxelType};

use crate::decode::{self, Codec, Endian, Payload, Scalar};
use crate::geom;
use crate::write_util::{le_bytes, werr};
use crate::{Loaded, ReadOptions};

/// Headers larger than this are not NRRD headers.
const MAX_HEADER: usize = 1 << 20;

fn scalar(t: &str, path: &Path) -> Result<Scalar> {
    Ok(match t.trim() {
        "signed char" | "int8" | "int8_t" => Scalar::I8,
        "uchar" | "unsigned char" | "uint8" | "uint8_t" => Scalar::U8,
        "short" | "short int" | "signed short" | "signed short int" | "int16" | "int16_t" => {
            Scalar::I16
        }
        "ushort" | "unsigned short" | "unsigned short int" | "uint16" | "uint16_t" => Scalar::U16,
        "int" | "signed int" | "int32" | "int32_t" => Scalar::I32,
        "uint" | "unsigned int" | "uint32" | "uint32_t" => Scalar::U32,
        "longlong"
        | "long long"
        | "long long int"
        | "signed long long"
        | "signed long long int"
        | "int64"
        | "int64_t" => Scalar::I64,
        "ulonglong" | "unsigned long long" | "unsigned long long int" | "uint64" | "uint64_t" => {
            Scalar::U64
        }
        "float" => Scalar::F32,
        "double" => Scalar::F64,
        other => {
            return Err(Error::file(
                path,
                format!(
                    "type: '{}' is not a scalar type voxcast reads",
                    other.chars().take(40).collect::<String>()
                ),
            ))
        }
    })
}

/// Parses "(a,b,c)" vectors or "none" from a `space directions` value.
fn vectors(s: &str, path: &Path) -> Result<Vec<Option<[f64; 3]>>> {
    let mut out = Vec::new();
    let mut rest = s.trim();
    while !rest.is_empty() {
        if let Some(r) = rest.strip_prefix("none") {
            out.push(None);
            rest = r.trim_start();
            continue;
        }
        let inner = rest
            .strip_prefix('(')
            .and_then(|r| r.find(')').map(|e| (&r[..e], &r[e + 1..])));
        let Some((v, r)) = inner else {
            return Err(Error::file(
                path,
                format!(
                    "space directions: cannot parse '{}'",
                    s.chars().take(80).collect::<String>()
                ),
            ));
        };
        let c: Vec<f64> = v
            .split(',')
            .map(|t| geom::num(t, path, "space directions"))
            .collect::<Result<_>>()?;
        if c.len() != 3 {
            return Err(Error::file(
                path,
                format!(
                    "space directions: vector ({v}) has {} components, 3 expected",
                    c.len()
                ),
            ));
        }
        out.push(Some([c[0], c[1], c[2]]));
        rest = r.trim_start();
    }
    Ok(out)
}

/// Sign flips from the file's `space` to LPS, and whether the space is anatomical.
fn space_to_lps(space: &str, path: &Path) -> Result<([f64; 3], bool)> {
    Ok(match space.trim().to_lowercase().as_str() {
        "left-posterior-superior" | "lps" => ([1.0, 1.0, 1.0], true),
        "right-anterior-superior" | "ras" => ([-1.0, -1.0, 1.0], true),
        "left-anterior-superior" | "las" => ([1.0, -1.0, 1.0], true),
        "right-posterior-superior" | "rps" => ([-1.0, 1.0, 1.0], true),
        "scanner-xyz" | "3d-right-handed" | "3d-left-handed" => ([1.0, 1.0, 1.0], false),
        other => {
            return Err(Error::file(
                path,
                format!(
                    "space: '{}' is not a 3-D space voxcast knows",
                    other.chars().take(40).collect::<String>()
                ),
            ))
        }
    })
}

/// Reads an NRRD file.
pub fn read(path: &Path, opts: &ReadOptions) -> Result<Loaded> {
    let head = decode::read_head(path, MAX_HEADER)?;
    if !head.starts_with(b"NRRD000") {
        return Err(crate::sniff::not_format(
            path,
            "NRRD",
            "no NRRD000x magic at the start",
            &head,
        ));
    }
    // The header ends at the first empty line; everything after is attached data.
    let mut fields: Vec<(String, String)> = Vec::new();
    let mut pos = 0usize;
    let mut data_offset = None;
    let mut first = true;
    while pos < head.len() {
        let end = head[pos..]
            .iter()
            .position(|&b| b == b'\n')
            .map(|e| pos + e);
        let line_end = end.unwrap_or(head.len());
        let line = String::from_utf8_lossy(&head[pos..line_end]);
        let line = line.trim_end_matches('\r');
        pos = end.map_or(head.len(), |e| e + 1);
        if first {
            first = false;
            continue;
        }
        if line.is_empty() {
            data_offset = Some(pos as u64);
            break;
        }
        if line.starts_with('#') || line.contains(":=") {
            continue; // comments and key/value pairs carry nothing voxcast needs
        }
        if let Some((k, v)) = line.split_once(": ") {
            fields.push((k.trim().to_lowercase(), v.trim().to_string()));
        } else {
            return Err(Error::file(
                path,
                format!(
                    "header line '{}' is not 'field: value'",
                    line.chars().take(60).collect::<String>()
                ),
            ));
        }
        if end.is_none() {
            break;
        }
    }
    let get = |k: &str| fields.iter().find(|(f, _)| f == k).map(|(_, v)| v.as_str());
    let need =
        |k: &str| get(k).ok_or_else(|| Error::file(path, format!("{k}: required field missing")));

    let sc = scalar(need("type")?, path)?;
    let dim = geom::size(need("dimension")?, path, "dimension")?;
    let sizes: Vec<usize> = need("sizes")?
        .split_whitespace()
        .map(|s| geom::size(s, path, "sizes"))
        .collect::<Result<_>>()?;
    if sizes.len() != dim {
        return Err(Error::file(
            path,
            format!("sizes: {} sizes for dimension {dim}", sizes.len()),
        ));
    }
    let kinds: Vec<String> = get("kinds")
        .map(|k| k.split_whitespace().map(|s| s.to_lowercase()).collect())
        .unwrap_or_default();
    let dirs = get("space directions")
        .map(|s| vectors(s, path))
        .transpose()?;
    // Find the spatial axes: drop a leading non-spatial axis of size 1, refuse one larger.
    let mut axes: Vec<usize> = (0..dim).collect();
    let non_spatial = |a: usize| {
        let kind_ns = kinds
            .get(a)
            .is_some_and(|k| !matches!(k.as_str(), "domain" | "space" | "time" | "???" | "none"));
        let dir_ns = dirs
            .as_ref()
            .is_some_and(|d| d.get(a).is_some_and(|v| v.is_none()));
        kind_ns || dir_ns
    };
    let mut channels = 1;
    if dim >= 1 && non_spatial(0) {
        if sizes[0] > crate::channels::MAX_CHANNELS {
            return Err(Error::file(
                path,
                format!(
                    "kinds/sizes: the first axis is non-spatial ({}) with {} components per voxel; voxcast reads up to {} as channels — extract the ones wanted first",
                    kinds.first().map_or("none in space directions", |k| k.as_str()),
                    sizes[0],
                    crate::channels::MAX_CHANNELS
                ),
            ));
        }
        channels = sizes[0].max(1);
        axes.remove(0);
    }
    if axes.is_empty() || axes.len() > 3 {
        return Err(Error::file(
            path,
            format!(
                "dimension: {dim} axes ({} spatial); voxcast reads 2-D and 3-D images",
                axes.len()
            ),
        ));
    }
    let count = decode::voxel_count(&sizes, path, "sizes")?;
    let mut dims = [1usize; 3];
    for (n, &a) in axes.iter().enumerate() {
        dims[n] = sizes[a];
    }

    // Geometry.
    let mut oriented = false;
    let mut warnings = Vec::new();
    let (flip, anatomical) = match get("space") {
        Some(s) => space_to_lps(s, path)?,
        None => ([1.0; 3], false),
    };
    let mut axis_vecs = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    let mut origin = [0.0; 3];
    if let Some(d) = &dirs {
        if d.len() != dim {
            return Err(Error::file(
                path,
                format!("space directions: {} entries for dimension {dim}", d.len()),
            ));
        }
        for (n, &a) in axes.iter().enumerate() {
            let v = d[a].ok_or_else(|| {
                Error::file(
                    path,
                    format!("space directions: spatial axis {a} is 'none'"),
                )
            })?;
            axis_vecs[n] = [v[0] * flip[0], v[1] * flip[1], v[2] * flip[2]];
        }
        if axes.len() == 2 {
            // a 2-D image in 3-D space: the slice normal, unit length, for the missing axis
            let (u, v) = (axis_vecs[0], axis_vecs[1]);
            let c = [
                u[1] * v[2] - u[2] * v[1],
                u[2] * v[0] - u[0] * v[2],
                u[0] * v[1] - u[1] * v[0],
            ];
            let n = (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt();
            axis_vecs[2] = if n > 0.0 {
                [c[0] / n, c[1] / n, c[2] / n]
            } else {
                [0.0, 0.0, 1.0]
            };
        }
        oriented = anatomical;
    } else if let Some(sp) = get("spacings") {
        let parts: Vec<&str> = sp.split_whitespace().collect();
        for (n, &a) in axes.iter().enumerate() {
            let s = parts.get(a).map_or(Ok(1.0), |t| {
                if *t == "nan" || *t == "NaN" {
                    Ok(1.0)
                } else {
                    geom::num(t, path, "spacings")
                }
            })?;
            axis_vecs[n][n] = s.abs();
        }
    }
    if let Some(o) = get("space origin") {
        let inner = o.trim().trim_start_matches('(').trim_end_matches(')');
        let c: Vec<f64> = inner
            .split(',')
            .map(|t| geom::num(t, path, "space origin"))
            .collect::<Result<_>>()?;
        if c.len() != 3 {
            return Err(Error::file(
                path,
                format!("space origin: {} components, 3 expected", c.len()),
            ));
        }
        origin = [c[0] * flip[0], c[1] * flip[1], c[2] * flip[2]];
    }
    if get("space").is_some() && dirs.is_none() {
        warnings
            .push("space given without space directions: identity orientation assumed".to_string());
    }
    let grid = geom::grid_from_axes(dims, axis_vecs, origin, path, "space directions")?;

    // Data.
    let endian = match get("endian") {
        Some("big") => Endian::Big,
        Some("little") | None => Endian::Little,
        Some(e) => {
            return Err(Error::file(
                path,
                format!("endian: '{e}' is neither little nor big"),
            ))
        }
    };
    if get("endian").is_none()
        && sc.size() > 1
        && get("encoding").is_some_and(|e| e != "ascii" && e != "text" && e != "txt")
    {
        return Err(Error::file(path, "endian: required for multi-byte types"));
    }
    let codec = match need("encoding")? {
        "raw" => Codec::Raw,
        "gzip" | "gz" => Codec::Gzip,
        "bzip2" | "bz2" => Codec::Bzip2,
        "ascii" | "text" | "txt" => Codec::Ascii,
        e => {
            return Err(Error::file(
                path,
                format!(
                    "encoding: '{}' is not supported (raw, gzip, bzip2, ascii)",
                    e.chars().take(40).collect::<String>()
                ),
            ))
        }
    };
    let data_file = get("data file").or_else(|| get("datafile"));
    let (data_path, mut offset): (PathBuf, u64) = match data_file {
        Some(df) => {
            if df.starts_with("LIST") || df.split_whitespace().count() > 1 {
                return Err(Error::file(path, "data file: lists and patterns of data files are not supported; use one data file"));
            }
            let p = Path::new(df);
            let p = if p.is_absolute() {
                p.to_path_buf()
            } else {
                path.parent().unwrap_or(Path::new(".")).join(p)
            };
            (p, 0)
        }
        None => {
            let off = data_offset.ok_or_else(|| {
                Error::file(
                    path,
                    "no blank line ends the header and no data file is named",
                )
            })?;
            (path.to_path_buf(), off)
        }
    };
    let line_skip = get("line skip").map_or(Ok(0), |s| geom::size(s, path, "line skip"))?;
    if line_skip > 0 {
        let chunk = decode::read_head(&data_path, MAX_HEADER + offset as usize)?;
        let mut p = offset as usize;
        for _ in 0..line_skip {
            let nl = chunk
                .get(p..)
                .and_then(|c| c.iter().position(|&b| b == b'\n'));
            p += nl.ok_or_else(|| {
                Error::file(
                    path,
                    format!("line skip: fewer than {line_skip} lines in the data file"),
                )
            })? + 1;
        }
        offset = p as u64;
    }
    match get("byte skip").map(str::trim) {
        Some("-1") => {
            if codec != Codec::Raw {
                return Err(Error::file(
                    path,
                    "byte skip: -1 is allowed only with raw encoding",
                ));
            }
            let len = std::fs::metadata(&data_path)
                .map_err(|e| Error::io(&data_path, e))?
                .len();
            let bytes = (count as u64).saturating_mul(sc.size() as u64);
            offset = len.checked_sub(bytes).ok_or_else(|| {
                Error::file(
                    &data_path,
                    format!(
                        "sizes: {count} voxels of {} need {bytes} bytes, the data file has {len}",
                        sc.name()
                    ),
                )
            })?;
        }
        Some(s) => offset = offset.saturating_add(geom::size(s, path, "byte skip")? as u64),
        None => {}
    }
    let p = Payload {
        path: &data_path,
        offset,
        codec,
        scalar: sc,
        endian,
        count,
        field: "sizes",
        mmap: opts.memory_map,
    };
    let data = decode::load_data(&p, &mut warnings)?;
    let volume = match channels {
        1 => crate::make_volume(grid, data, path)?,
        // The component axis is the first, so it varies fastest.
        n => crate::channels::volume_of(grid, crate::channels::split(&data, n, 1), path)?,
    };
    Ok(Loaded::plain(volume, oriented, sc.name(), warnings))
}

/// Every channel's little-endian voxels, interleaved per voxel (channel fastest).
fn interleaved(v: &Volume) -> Vec<u8> {
    let parts: Vec<_> = std::iter::once(le_bytes(v))
        .chain(v.extra_channels().iter().map(|c| le_bytes(c)))
        .collect();
    let size = v.data().voxel_type().size();
    let mut out = Vec::with_capacity(parts.iter().map(|p| p.len()).sum());
    for i in (0..parts[0].len()).step_by(size) {
        for p in &parts {
            out.extend_from_slice(&p[i..i + size]);
        }
    }
    out
}

fn type_name(t: VoxelType) -> &'static str {
    match t {
        VoxelType::U8 => "uint8",
        VoxelType::I8 => "int8",
        VoxelType::U16 => "uint16",
        VoxelType::I16 => "int16",
        VoxelType::U32 => "uint32",
        VoxelType::I32 => "int32",
        VoxelType::F32 => "float",
        VoxelType::F64 => "double",
    }
}

/// Writes an attached NRRD in LPS space, raw or gzip-compressed, little-endian.
pub(crate) fn write(w: &mut dyn Write, v: &Volume, gzip: bool) -> Result<()> {
    let g = v.grid();
    // Channels go on a leading vector axis (interleaved per voxel), as they are read.
    let channels = v.channel_count();
    let (dimension, size, direction, kind) = match channels {
        1 => (3, String::new(), "", ""),
        n => (4, format!("{n} "), "none ", "vector "),
    };
    let mut h = String::from("NRRD0004\n# written by voxcast\n");
    h += &format!(
        "type: {}\ndimension: {dimension}\nspace: left-posterior-superior\n",
        type_name(v.data().voxel_type())
    );
    h += &format!("sizes: {size}{} {} {}\n", g.dims[0], g.dims[1], g.dims[2]);
    let vec = |a: usize| {
        let d = g.direction[a];
        let s = g.spacing[a];
        format!("({:?},{:?},{:?})", d[0] * s, d[1] * s, d[2] * s)
    };
    h += &format!(
        "space directions: {direction}{} {} {}\n",
        vec(0),
        vec(1),
        vec(2)
    );
    h += &format!("kinds: {kind}domain domain domain\nendian: little\n");
    h += &format!("encoding: {}\n", if gzip { "gzip" } else { "raw" });
    h += &format!(
        "space origin: ({:?},{:?},{:?})\n",
        g.origin[0], g.origin[1], g.origin[2]
    );
    // a comment pads the header so that raw voxels start 64-byte aligned: readers (voxcast
    // included) can then memory-map them instead of copying
    let pad = (64 - (h.len() + 3) % 64) % 64;
    h += &format!("#{}\n\n", " ".repeat(pad));
    w.write_all(h.as_bytes()).map_err(werr)?;
    let bytes = match channels {
        1 => le_bytes(v),
        _ => std::borrow::Cow::Owned(interleaved(v)),
    };
    if gzip {
        let mut z = flate2::write::GzEncoder::new(w, flate2::Compression::new(4));
        z.write_all(&bytes).map_err(werr)?;
        z.finish().map_err(werr)?;
    } else {
        w.write_all(&bytes).map_err(werr)?;
    }
    Ok(())
}
