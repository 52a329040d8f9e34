//! VTK XML image data (`.vti`): one piece, one-component point scalars (the array named by
//! `PointData Scalars=`, else the first one-component array; a file with cell data only loads
//! as the grid of cell centres, one fewer point per axis, origin moved half a cell), `ascii`, inline `binary`
//! (base64) and `appended` (raw or base64) arrays, uncompressed or `vtkZLibDataCompressor`,
//! `header_type` UInt32 or UInt64, either byte order. `Origin`, `Spacing` and `Direction`
//! (row-major, columns = axis directions) give the geometry, used as LPS millimetres;
//! the file is called oriented only when it has a non-identity `Direction`.

use std::io::Read;
use std::path::Path;

use base64::engine::{DecodePaddingMode, GeneralPurpose, GeneralPurposeConfig};
use base64::Engine;
use voxcast::{Error, Result};

use crate::decode::{self, Buf, Endian, Scalar};
use crate::geom;
use crate::{Loaded, ReadOptions};

const B64: GeneralPurpose = GeneralPurpose::new(
    &base64::alphabet::STANDARD,
    GeneralPurposeConfig::new()
        .with_decode_padding_mode(DecodePaddingMode::Indifferent)
        .with_decode_allow_trailing_bits(true),
);

fn scalar(t: &str, path: &Path) -> Result<Scalar> {
    Ok(match t {
        "Int8" | "Char" => Scalar::I8,
        "UInt8" | "UnsignedChar" => Scalar::U8,
        "Int16" => Scalar::I16,
        "UInt16" => Scalar::U16,
        "Int32" => Scalar::I32,
        "UInt32" => Scalar::U32,
        "Int64" => Scalar::I64,
        "UInt64" => Scalar::U64,
        "Float32" => Scalar::F32,
        "Float64" => Scalar::F64,
        _ => {
            return Err(Error::file(
                path,
                format!(
                    "DataArray type: '{}' is not a scalar type voxcast reads",
                    t.chars().take(30).collect::<String>()
                ),
            ))
        }
    })
}

struct Ctx<'a> {
    path: &'a Path,
    endian: Endian,
    hsize: usize,
    compressed: bool,
}

impl Ctx<'_> {
    fn word(&self, b: &[u8], i: usize) -> Result<u64> {
        let s = b
            .get(i * self.hsize..(i + 1) * self.hsize)
            .ok_or_else(|| Error::file(self.path, "DataArray: binary block header is truncated"))?;
        let mut a = [0u8; 8];
        if self.endian == Endian::Little {
            a[..self.hsize].copy_from_slice(s);
            Ok(u64::from_le_bytes(a))
        } else {
            a[8 - self.hsize..].copy_from_slice(s);
            Ok(u64::from_be_bytes(a))
        }
    }

    fn err(&self, m: String) -> Error {
        Error::file(self.path, format!("DataArray: {m}"))
    }

    /// Header words of a block: 1 (byte count) or 3 + nblocks (compressed).
    fn header_len(&self, first: &[u8]) -> Result<usize> {
        if !self.compressed {
            return Ok(self.hsize);
        }
        let n = self.word(first, 0)?;
        let n = usize::try_from(n)
            .ok()
            .filter(|&n| n < (1 << 40))
            .ok_or_else(|| self.err(format!("{n} compressed blocks is absurd")))?;
        n.checked_add(3)
            .and_then(|k| k.checked_mul(self.hsize))
            .ok_or_else(|| self.err("block count overflows".into()))
    }

    /// Decodes one binary block (header + data, raw bytes) into `need` bytes of voxels.
    fn block(&self, b: &[u8], need: usize) -> Result<Vec<u8>> {
        let hl = self.header_len(b)?;
        if hl > b.len() {
            return Err(self.err(format!(
                "block header of {hl} bytes, only {} bytes there",
                b.len()
            )));
        }
        let data = &b[hl..];
        if !self.compressed {
            let n = self.word(b, 0)?;
            if n != need as u64 {
                return Err(self.err(format!("block holds {n} bytes, the extent needs {need}")));
            }
            if data.len() < need {
                return Err(self.err(format!(
                    "block claims {need} bytes, only {} follow",
                    data.len()
                )));
            }
            return Ok(data[..need].to_vec());
        }
        let nb = self.word(b, 0)? as usize;
        let bs = self.word(b, 1)?;
        let last = self.word(b, 2)?;
        let last = if last == 0 { bs } else { last };
        let total = if nb == 0 {
            0
        } else {
            (nb as u64 - 1).saturating_mul(bs).saturating_add(last)
        };
        if total != need as u64 || (nb > 1 && last > bs) {
            return Err(self.err(format!(
                "compressed blocks give {total} bytes, the extent needs {need}"
            )));
        }
        let mut csum: u64 = 0;
        for i in 0..nb {
            csum = csum.saturating_add(self.word(b, 3 + i)?);
        }
        if csum > data.len() as u64 {
            return Err(self.err(format!(
                "compressed sizes add up to {csum} bytes, only {} follow",
                data.len()
            )));
        }
        if need as u64 > csum.saturating_mul(1100).saturating_add(1 << 16) {
            return Err(self.err(format!(
                "{csum} compressed bytes cannot hold {need} bytes (more than deflate's ratio)"
            )));
        }
        let mut out = vec![0u8; need];
        let (mut src, mut dst) = (0usize, 0usize);
        for i in 0..nb {
            let c = self.word(b, 3 + i)? as usize;
            let n = if i + 1 == nb { last } else { bs } as usize;
            let mut z = flate2::read::ZlibDecoder::new(&data[src..src + c]);
            z.read_exact(&mut out[dst..dst + n])
                .map_err(|e| self.err(format!("zlib block {i}: {e}")))?;
            src += c;
            dst += n;
        }
        Ok(out)
    }

    /// Bytes of the base64 text holding one block, and the block decoded. VTK encodes the
    /// header and the data separately (two padded runs) or together: both are accepted.
    fn b64_block(&self, text: &[u8], need: usize) -> Result<Vec<u8>> {
        let enc = |n: usize| n.div_ceil(3) * 4;
        let dec = |t: &[u8]| B64.decode(t).map_err(|e| self.err(format!("base64: {e}")));
        let first_words = if self.compressed { 3 } else { 1 };
        let probe = text
            .get(..enc(first_words * self.hsize))
            .ok_or_else(|| self.err("base64 block too short".into()))?;
        let hl = self.header_len(&dec(probe)?)?;
        let hl_enc = enc(hl);
        if hl_enc > text.len() {
            return Err(self.err(format!(
                "base64 header of {hl} bytes, the text is {} characters",
                text.len()
            )));
        }
        let separate = hl % 3 != 0 && text[hl_enc - 1] == b'=';
        let header = dec(&text[..hl_enc])?;
        let header = header
            .get(..hl)
            .ok_or_else(|| self.err("base64 header too short".into()))?
            .to_vec();
        let payload = if self.compressed {
            let nb = self.word(&header, 0)? as usize;
            let mut s: u64 = 0;
            for i in 0..nb {
                s = s.saturating_add(self.word(&header, 3 + i)?);
            }
            s
        } else {
            self.word(&header, 0)?
        };
        if payload > text.len() as u64 {
            return Err(self.err(format!(
                "block claims {payload} bytes, the base64 text is {} characters",
                text.len()
            )));
        }
        let payload = payload as usize;
        let all = if separate {
            let t = &text[hl_enc..];
            let mut h = header;
            h.extend(dec(&t[..enc(payload).min(t.len())])?);
            h
        } else {
            dec(&text[..enc(hl + payload).min(text.len())])?
        };
        self.block(&all, need)
    }
}

fn attr3(node: roxmltree::Node, name: &str, default: [f64; 3], path: &Path) -> Result<[f64; 3]> {
    match node.attribute(name) {
        None => Ok(default),
        Some(s) => {
            let v = geom::nums(s, 3, path, name)?;
            Ok([v[0], v[1], v[2]])
        }
    }
}

/// Reads a `.vti` file.
pub fn read(path: &Path, _opts: &ReadOptions) -> Result<Loaded> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    // Appended raw data are not XML: parse only what comes before them.
    let app = find(&bytes, b"<AppendedData");
    let xml_end = app.unwrap_or(bytes.len());
    let mut xml = String::from_utf8_lossy(&bytes[..xml_end]).into_owned();
    if app.is_some() {
        xml.push_str("</VTKFile>");
    }
    let doc = roxmltree::Document::parse(&xml).map_err(|e| {
        if xml
            .trim_start_matches('\u{feff}')
            .trim_start()
            .starts_with('<')
        {
            Error::file(path, format!("XML: {e}"))
        } else {
            let head = &bytes[..bytes.len().min(256)];
            crate::sniff::not_format(path, "VTK XML", "it does not start with '<'", head)
        }
    })?;
    let root = doc.root_element();
    if root.tag_name().name() != "VTKFile" || root.attribute("type") != Some("ImageData") {
        return Err(Error::file(path, "VTKFile: not a VTK ImageData file"));
    }
    let endian = match root.attribute("byte_order") {
        Some("BigEndian") => Endian::Big,
        _ => Endian::Little,
    };
    let hsize = match root.attribute("header_type") {
        None | Some("UInt32") => 4,
        Some("UInt64") => 8,
        Some(h) => {
            return Err(Error::file(
                path,
                format!("header_type: '{h}' is neither UInt32 nor UInt64"),
            ))
        }
    };
    let compressed = match root.attribute("compressor") {
        None | Some("") => false,
        Some("vtkZLibDataCompressor") => true,
        Some(c) => {
            return Err(Error::file(
                path,
                format!("compressor: '{c}' is not supported (zlib only)"),
            ))
        }
    };
    let cx = Ctx {
        path,
        endian,
        hsize,
        compressed,
    };
    let img = root
        .children()
        .find(|n| n.has_tag_name("ImageData"))
        .ok_or_else(|| Error::file(path, "ImageData: element missing"))?;
    let ext: Vec<i64> = img
        .attribute("WholeExtent")
        .ok_or_else(|| Error::file(path, "WholeExtent: missing"))?
        .split_whitespace()
        .map(|s| {
            s.parse::<i64>()
                .map_err(|_| Error::file(path, format!("WholeExtent: '{s}' is not an integer")))
        })
        .collect::<Result<_>>()?;
    if ext.len() != 6 {
        return Err(Error::file(path, "WholeExtent: six integers expected"));
    }
    let mut dims = [0usize; 3];
    for a in 0..3 {
        let n = ext[2 * a + 1]
            .checked_sub(ext[2 * a])
            .and_then(|d| d.checked_add(1))
            .filter(|&d| d >= 1);
        dims[a] = n.and_then(|n| usize::try_from(n).ok()).ok_or_else(|| {
            Error::file(
                path,
                format!(
                    "WholeExtent: axis {a} runs {}..{}",
                    ext[2 * a],
                    ext[2 * a + 1]
                ),
            )
        })?;
    }
    decode::voxel_count(&dims, path, "WholeExtent")?;
    let spacing = attr3(img, "Spacing", [1.0; 3], path)?;
    let origin = attr3(img, "Origin", [0.0; 3], path)?;
    let mut axes = [
        [spacing[0], 0.0, 0.0],
        [0.0, spacing[1], 0.0],
        [0.0, 0.0, spacing[2]],
    ];
    let mut oriented = false;
    if let Some(d) = img.attribute("Direction") {
        let m = geom::nums(d, 9, path, "Direction")?;
        for a in 0..3 {
            axes[a] = [
                m[a] * spacing[a],
                m[3 + a] * spacing[a],
                m[6 + a] * spacing[a],
            ];
        }
        oriented = m != [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0];
    }
    // VTK puts grid point (0,0,0) of the extent at Origin + extent_start * spacing
    let o =
        [0, 1, 2].map(|r| origin[r] + (0..3).map(|a| axes[a][r] * ext[2 * a] as f64).sum::<f64>());
    let pieces: Vec<_> = img.children().filter(|n| n.has_tag_name("Piece")).collect();
    if pieces.len() != 1 {
        return Err(Error::file(
            path,
            format!(
                "Piece: {} pieces; voxcast reads single-piece image data",
                pieces.len()
            ),
        ));
    }
    let ncomp = |n: &roxmltree::Node| n.attribute("NumberOfComponents").unwrap_or("1") == "1";
    // The scalars: the PointData array named by Scalars= (else the first one-component one);
    // files with only cell data (pyvista's geology examples) give a grid of cell centres.
    let pick = |tag: &str| -> Option<roxmltree::Node> {
        let d = pieces[0].children().find(|n| n.has_tag_name(tag))?;
        let arrays: Vec<_> = d
            .children()
            .filter(|n| n.has_tag_name("DataArray"))
            .collect();
        match d.attribute("Scalars") {
            Some(name) => arrays
                .into_iter()
                .find(|n| n.attribute("Name") == Some(name)),
            None => arrays.into_iter().find(|n| ncomp(n)),
        }
    };
    let mut warnings = Vec::new();
    let (arr, dims, o) = match pick("PointData") {
        Some(a) => (a, dims, o),
        None => {
            let a = pick("CellData").ok_or_else(|| {
                Error::file(
                    path,
                    "PointData/CellData: no one-component scalar DataArray",
                )
            })?;
            let cd = dims.map(|d| (d - 1).max(1));
            let mut c = o;
            for a in 0..3 {
                if dims[a] > 1 {
                    for r in 0..3 {
                        c[r] += 0.5 * axes[a][r];
                    }
                }
            }
            warnings.push(format!(
                "cell data read as a {}×{}×{} grid of cell centres",
                cd[0], cd[1], cd[2]
            ));
            (a, cd, c)
        }
    };
    let count = decode::voxel_count(&dims, path, "WholeExtent")?;
    let grid = geom::grid_from_axes(dims, axes, o, path, "Spacing/Direction")?;
    if !ncomp(&arr) {
        return Err(Error::file(
            path,
            "DataArray NumberOfComponents: voxcast renders one-component scalars",
        ));
    }
    let sc = scalar(arr.attribute("type").unwrap_or(""), path)?;
    let need = count
        .checked_mul(sc.size())
        .ok_or_else(|| Error::file(path, "WholeExtent: too many bytes"))?;
    let raw = match arr.attribute("format").unwrap_or("ascii") {
        "ascii" => {
            let t = arr.text().unwrap_or("");
            let b = decode::parse_ascii(t.as_bytes(), sc, count, path, "DataArray")?;
            let mut w = Vec::new();
            return Ok(Loaded::plain(
                crate::make_volume(grid, b.finish(&mut w), path)?,
                oriented,
                sc.name(),
                w,
            ));
        }
        "binary" => {
            let t: Vec<u8> = arr
                .text()
                .unwrap_or("")
                .bytes()
                .filter(|b| !b.is_ascii_whitespace())
                .collect();
            cx.b64_block(&t, need)?
        }
        "appended" => {
            let at = app.ok_or_else(|| {
                Error::file(path, "DataArray: format appended but no AppendedData")
            })?;
            let start = find(&bytes[at..], b">")
                .map(|g| at + g + 1)
                .ok_or_else(|| Error::file(path, "AppendedData: unterminated tag"))?;
            let tag = String::from_utf8_lossy(&bytes[at..start]);
            let us = find(&bytes[start..], b"_")
                .map(|u| start + u + 1)
                .ok_or_else(|| Error::file(path, "AppendedData: no '_' before the data"))?;
            let off: usize = arr
                .attribute("offset")
                .unwrap_or("0")
                .trim()
                .parse()
                .map_err(|_| Error::file(path, "DataArray offset: not a size"))?;
            let region = bytes.get(us.saturating_add(off)..).ok_or_else(|| {
                Error::file(
                    path,
                    format!("DataArray offset: {off} is past the end of the file"),
                )
            })?;
            if tag.contains("base64") {
                let t: Vec<u8> = region
                    .iter()
                    .copied()
                    .take_while(|&b| b != b'<')
                    .filter(|b| !b.is_ascii_whitespace())
                    .collect();
                cx.b64_block(&t, need)?
            } else {
                cx.block(region, need)?
            }
        }
        f => {
            return Err(Error::file(
                path,
                format!("DataArray format: '{f}' is not ascii, binary or appended"),
            ))
        }
    };
    let data = Buf::from_bytes(sc, &raw, endian, path)?.finish(&mut warnings);
    Ok(Loaded::plain(
        crate::make_volume(grid, data, path)?,
        oriented,
        sc.name(),
        warnings,
    ))
}

fn find(h: &[u8], n: &[u8]) -> Option<usize> {
    h.windows(n.len()).position(|w| w == n)
}
