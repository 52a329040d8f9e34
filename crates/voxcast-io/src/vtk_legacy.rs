//! Legacy VTK (`.vtk`) `DATASET STRUCTURED_POINTS` with one-component `SCALARS` point data,
//! ASCII or BINARY (big-endian, as the format defines). VTK's world has no anatomical frame:
//! origin and spacing are used as LPS millimetres, not oriented. `long` is 64-bit, as VTK on
//! 64-bit Linux writes it.

use std::path::Path;

use voxcast::{Error, Result};

use crate::decode::{self, Codec, Endian, Payload, Scalar};
use crate::geom;
use crate::{Loaded, ReadOptions};

fn scalar(t: &str, path: &Path) -> Result<Scalar> {
    Ok(match t {
        "unsigned_char" | "bit" => Scalar::U8,
        "char" | "signed_char" => Scalar::I8,
        "unsigned_short" => Scalar::U16,
        "short" => Scalar::I16,
        "unsigned_int" => Scalar::U32,
        "int" => Scalar::I32,
        "unsigned_long" | "vtktypeuint64" => Scalar::U64,
        "long" | "vtktypeint64" | "vtkIdType" => Scalar::I64,
        "float" => Scalar::F32,
        "double" => Scalar::F64,
        _ => {
            return Err(Error::file(
                path,
                format!(
                    "SCALARS: type '{}' is not one voxcast reads",
                    t.chars().take(40).collect::<String>()
                ),
            ))
        }
    })
}

/// Reads a legacy VTK structured-points file.
pub fn read(path: &Path, opts: &ReadOptions) -> Result<Loaded> {
    let head = decode::read_head(path, 1 << 16)?;
    let mut pos = 0;
    let mut line = || -> Option<String> {
        if pos >= head.len() {
            return None;
        }
        let end = head[pos..]
            .iter()
            .position(|&b| b == b'\n')
            .map_or(head.len(), |e| pos + e);
        let l = String::from_utf8_lossy(&head[pos..end]).trim().to_string();
        pos = (end + 1).min(head.len());
        Some(l)
    };
    let magic = line().unwrap_or_default();
    if !magic.starts_with("# vtk DataFile") {
        return Err(crate::sniff::not_format(
            path,
            "legacy VTK",
            "the first line is not '# vtk DataFile Version …'",
            &head[..head.len().min(256)],
        ));
    }
    let _title = line();
    let enc = line().unwrap_or_default().to_uppercase();
    let codec = match enc.as_str() {
        "ASCII" => Codec::Ascii,
        "BINARY" => Codec::Raw,
        e => {
            return Err(Error::file(
                path,
                format!(
                    "encoding line: '{}' is neither ASCII nor BINARY",
                    e.chars().take(40).collect::<String>()
                ),
            ))
        }
    };
    let mut dims = None;
    let mut spacing = [1.0; 3];
    let mut origin = [0.0; 3];
    let mut sc = None;
    let mut dataset = false;
    loop {
        let Some(l) = line() else {
            return Err(Error::file(
                path,
                "SCALARS/LOOKUP_TABLE: the header ends before the data",
            ));
        };
        if l.is_empty() {
            continue;
        }
        let mut w = l.split_whitespace();
        let key = w.next().unwrap_or("").to_uppercase();
        let rest: Vec<&str> = w.collect();
        let three = |field: &str| -> Result<[f64; 3]> {
            let v = geom::nums(&rest.join(" "), 3, path, field)?;
            Ok([v[0], v[1], v[2]])
        };
        match key.as_str() {
            "DATASET" => {
                if rest.first().map(|s| s.to_uppercase()) != Some("STRUCTURED_POINTS".into()) {
                    return Err(Error::file(
                        path,
                        format!(
                            "DATASET: '{}'; voxcast reads STRUCTURED_POINTS",
                            rest.join(" ")
                        ),
                    ));
                }
                dataset = true;
            }
            "DIMENSIONS" => {
                if rest.len() != 3 {
                    return Err(Error::file(path, "DIMENSIONS: three sizes expected"));
                }
                let d: Vec<usize> = rest
                    .iter()
                    .map(|s| geom::size(s, path, "DIMENSIONS"))
                    .collect::<Result<_>>()?;
                dims = Some([d[0], d[1], d[2]]);
            }
            "SPACING" | "ASPECT_RATIO" => spacing = three("SPACING")?,
            "ORIGIN" => origin = three("ORIGIN")?,
            "POINT_DATA" | "CELL_DATA" | "FIELD" => {
                if key != "POINT_DATA" {
                    return Err(Error::file(
                        path,
                        format!("{key}: voxcast reads point SCALARS only"),
                    ));
                }
            }
            "SCALARS" => {
                sc = Some(scalar(rest.get(1).copied().unwrap_or("float"), path)?);
                if let Some(n) = rest.get(2) {
                    if *n != "1" {
                        return Err(Error::file(
                            path,
                            format!("SCALARS: {n} components; voxcast renders scalar volumes"),
                        ));
                    }
                }
            }
            "LOOKUP_TABLE" => break,
            "COLOR_SCALARS" | "VECTORS" | "NORMALS" | "TENSORS" => {
                return Err(Error::file(path, format!("{key}: not scalar point data")));
            }
            _ => {
                return Err(Error::file(
                    path,
                    format!(
                        "header keyword '{}' not understood",
                        key.chars().take(30).collect::<String>()
                    ),
                ))
            }
        }
    }
    if !dataset {
        return Err(Error::file(path, "DATASET: missing"));
    }
    let dims = dims.ok_or_else(|| Error::file(path, "DIMENSIONS: missing"))?;
    let sc = sc.ok_or_else(|| Error::file(path, "SCALARS: missing"))?;
    let count = decode::voxel_count(&dims, path, "DIMENSIONS")?;
    let p = Payload {
        path,
        offset: pos as u64,
        codec,
        scalar: sc,
        endian: Endian::Big,
        count,
        field: "DIMENSIONS",
        mmap: opts.memory_map,
    };
    let mut warnings = Vec::new();
    let data = decode::load_data(&p, &mut warnings)?;
    let grid = geom::plain_grid(dims, spacing.map(f64::abs), origin, path, "SPACING/ORIGIN")?;
    Ok(Loaded::plain(
        crate::make_volume(grid, data, path)?,
        false,
        sc.name(),
        warnings,
    ))
}
