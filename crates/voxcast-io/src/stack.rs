//! A folder of numbered 2-D slices (TIFF or PNG, grey, 8/16/32-bit or float) as one volume,
//! slice k = the k-th file in numeric order of the last number in its name (`img_2.png`
//! before `img_10.png`). Slices carry no spacing: it comes from [`ReadOptions::spacing`]
//! (default 1), and a stack is not oriented. Each slice is decoded on its own, so memory grows
//! with the data actually decoded. Colour slices are read as grey where that loses nothing
//! (see [`crate::colour`]), with a note.

use std::path::{Path, PathBuf};

use voxcast::{Error, Result};

use crate::colour::{to_grey, Samples};
use crate::decode::{Buf, Scalar};
use crate::{Loaded, ReadOptions};

/// Slices pushed one after another, all of one size and type.
pub(crate) struct Slices {
    w: usize,
    h: usize,
    n: usize,
    data: Option<Buf>,
    notes: Vec<String>,
}

impl Slices {
    pub(crate) fn new() -> Slices {
        Slices {
            w: 0,
            h: 0,
            n: 0,
            data: None,
            notes: Vec::new(),
        }
    }

    /// A warning for the whole stack, given once however many slices repeat it.
    pub(crate) fn note(&mut self, note: Option<String>) {
        if let Some(n) = note {
            if !self.notes.contains(&n) {
                self.notes.push(n);
            }
        }
    }

    /// Appends one `w`×`h` slice; `src` names it in errors.
    pub(crate) fn push(&mut self, w: usize, h: usize, s: Buf, src: &Path) -> Result<()> {
        if s.len() != w * h {
            return Err(Error::file(
                src,
                format!("slice holds {} pixels, {w}×{h} expected", s.len()),
            ));
        }
        let Some(d) = self.data.as_mut() else {
            (self.w, self.h, self.n, self.data) = (w, h, 1, Some(s));
            return Ok(());
        };
        if (w, h) != (self.w, self.h) {
            return Err(Error::file(
                src,
                format!("slice is {w}×{h}, the first slice is {}×{}", self.w, self.h),
            ));
        }
        if (self.n as u64 + 1) * (w * h) as u64 > voxcast::volume::MAX_VOXELS {
            return Err(Error::file(
                src,
                "too many slices: more voxels than voxcast accepts",
            ));
        }
        match (d, s) {
            (Buf::U8(a), Buf::U8(b)) => a.extend(b),
            (Buf::I8(a), Buf::I8(b)) => a.extend(b),
            (Buf::U16(a), Buf::U16(b)) => a.extend(b),
            (Buf::I16(a), Buf::I16(b)) => a.extend(b),
            (Buf::U32(a), Buf::U32(b)) => a.extend(b),
            (Buf::I32(a), Buf::I32(b)) => a.extend(b),
            (Buf::I64(a), Buf::I64(b)) => a.extend(b),
            (Buf::U64(a), Buf::U64(b)) => a.extend(b),
            (Buf::F32(a), Buf::F32(b)) => a.extend(b),
            (Buf::F64(a), Buf::F64(b)) => a.extend(b),
            _ => {
                return Err(Error::file(
                    src,
                    "slice has another pixel type than the first slice",
                ))
            }
        }
        self.n += 1;
        Ok(())
    }

    /// The stacked volume, spacing and origin from the options.
    pub(crate) fn finish(self, path: &Path, opts: &ReadOptions, stored: Scalar) -> Result<Loaded> {
        self.finish_channels(path, opts, stored, 1)
    }

    /// The stacked volume of `channels` channels whose slices alternate (channel fastest).
    pub(crate) fn finish_channels(
        self,
        path: &Path,
        opts: &ReadOptions,
        stored: Scalar,
        channels: usize,
    ) -> Result<Loaded> {
        let channels = channels.max(1);
        if self.n % channels != 0 {
            return Err(Error::file(
                path,
                format!("{} slices do not divide into {channels} channels", self.n),
            ));
        }
        let data = self.data.ok_or_else(|| Error::file(path, "no slices"))?;
        let mut warnings = self.notes;
        let data = data.finish(&mut warnings);
        if opts.spacing.is_none() {
            warnings.push("slices carry no spacing: 1 assumed (give the spacing to set it)".into());
        }
        let grid = crate::geom::plain_grid(
            [self.w, self.h, self.n / channels],
            opts.spacing.unwrap_or([1.0; 3]),
            opts.origin.unwrap_or([0.0; 3]),
            path,
            "spacing",
        )?;
        let volume = match channels {
            1 => crate::make_volume(grid, data, path)?,
            n => {
                let parts = crate::channels::split(&data, n, self.w * self.h);
                crate::channels::volume_of(grid, parts, path)?
            }
        };
        Ok(Loaded::plain(volume, false, stored.name(), warnings))
    }
}

/// The last run of digits in a file name, for numeric ordering.
fn number(name: &str) -> Option<u64> {
    let digits: Vec<&str> = name
        .split(|c: char| !c.is_ascii_digit())
        .filter(|s| !s.is_empty())
        .collect();
    digits.last().and_then(|d| d.parse().ok())
}

/// The TIFF/PNG files in a folder, in slice order.
pub(crate) fn slice_files(dir: &Path) -> Result<Vec<PathBuf>> {
    let rd = std::fs::read_dir(dir).map_err(|e| Error::io(dir, e))?;
    let mut files: Vec<(Option<u64>, String, PathBuf)> = Vec::new();
    for e in rd {
        let p = e.map_err(|e| Error::io(dir, e))?.path();
        let name = p
            .file_name()
            .map(|n| n.to_string_lossy().to_string())
            .unwrap_or_default();
        let l = name.to_lowercase();
        if p.is_file()
            && !name.starts_with('.')
            && (l.ends_with(".png") || l.ends_with(".tif") || l.ends_with(".tiff"))
        {
            let stem = l.rsplit_once('.').map_or(l.as_str(), |s| s.0).to_string();
            files.push((number(&stem), name, p));
        }
    }
    files.sort();
    Ok(files.into_iter().map(|f| f.2).collect())
}

fn png_slice(p: &Path) -> Result<(usize, usize, Buf, Scalar, Option<String>)> {
    let f = std::fs::File::open(p).map_err(|e| Error::io(p, e))?;
    let mut d = png::Decoder::new(std::io::BufReader::new(f));
    d.set_transformations(png::Transformations::EXPAND);
    let mut r = d
        .read_info()
        .map_err(|e| Error::file(p, format!("PNG: {e}")))?;
    let mut buf = vec![0u8; r.output_buffer_size()];
    let info = r
        .next_frame(&mut buf)
        .map_err(|e| Error::file(p, format!("PNG: {e}")))?;
    let (w, h) = (info.width as usize, info.height as usize);
    let buf = &buf[..info.buffer_size()];
    let (samples, s) = match info.bit_depth {
        png::BitDepth::Sixteen => (
            Samples::U16(
                buf.chunks_exact(2)
                    .map(|b| u16::from_be_bytes([b[0], b[1]]))
                    .collect(),
            ),
            Scalar::U16,
        ),
        _ => (Samples::U8(buf.to_vec()), Scalar::U8),
    };
    let kind = match info.color_type {
        png::ColorType::Grayscale => "PNG grey",
        png::ColorType::GrayscaleAlpha => "PNG grey+alpha",
        png::ColorType::Rgb => "PNG RGB",
        png::ColorType::Rgba => "PNG RGBA",
        png::ColorType::Indexed => "PNG palette",
    };
    let (b, note) = to_grey(samples, info.color_type.samples(), w, kind, p)?;
    Ok((w, h, b, s, note))
}

/// Reads a folder of numbered slices.
pub fn read(dir: &Path, opts: &ReadOptions) -> Result<Loaded> {
    let files = slice_files(dir)?;
    let mut st = Slices::new();
    let mut stored = Scalar::U8;
    for f in &files {
        let is_png = f.extension().is_some_and(|e| e.eq_ignore_ascii_case("png"));
        if is_png {
            let (w, h, b, s, note) = png_slice(f)?;
            stored = s;
            st.note(note);
            st.push(w, h, b, f)?;
        } else {
            let mut inner = Slices::new();
            stored = crate::tiff::pages(f, &mut inner)?;
            let (w, h, n) = (inner.w, inner.h, inner.n);
            for note in std::mem::take(&mut inner.notes) {
                st.note(Some(note));
            }
            let d = inner.data.ok_or_else(|| Error::file(f, "TIFF: no image"))?;
            if n != 1 {
                return Err(Error::file(
                    f,
                    format!("TIFF: {n} pages in a slice of a stack; one expected"),
                ));
            }
            st.push(w, h, d, f)?;
        }
    }
    st.finish(dir, opts, stored)
}
