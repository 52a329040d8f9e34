//! Images: the renderer's opacity-weighted RGBA pixels, and PNG output written atomically.

use std::io::Write;
use std::path::Path;

use glam::Vec4;

use crate::error::{Error, Result};

/// A rendered image: opacity-weighted (premultiplied) RGBA in 0..1, row 0 at the top.
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Pixels, row-major.
    pub pixels: Vec<Vec4>,
}

#[inline]
fn to_u8(v: f32) -> u8 {
    (v.clamp(0.0, 1.0) * 255.0).round() as u8
}

impl Image {
    /// A transparent image.
    pub fn new(width: u32, height: u32) -> Image {
        Image {
            width,
            height,
            pixels: vec![Vec4::ZERO; width as usize * height as usize],
        }
    }

    /// 8-bit RGBA with straight (un-premultiplied) alpha, as PNG stores it.
    pub fn to_rgba8(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(self.pixels.len() * 4);
        for p in &self.pixels {
            let a = p.w.clamp(0.0, 1.0);
            let rgb = if a > 0.0 {
                p.truncate() / a
            } else {
                glam::Vec3::ZERO
            };
            out.extend_from_slice(&[to_u8(rgb.x), to_u8(rgb.y), to_u8(rgb.z), to_u8(a)]);
        }
        out
    }

    /// 8-bit RGB composited over `background`: C + (1 − α)·background.
    pub fn to_rgb8_over(&self, background: [f32; 3]) -> Vec<u8> {
        let mut out = Vec::with_capacity(self.pixels.len() * 3);
        for p in &self.pixels {
            let t = 1.0 - p.w.clamp(0.0, 1.0);
            out.extend_from_slice(&[
                to_u8(p.x + t * background[0]),
                to_u8(p.y + t * background[1]),
                to_u8(p.z + t * background[2]),
            ]);
        }
        out
    }

    /// Writes a PNG: opaque RGB over `background` when given, else straight-alpha RGBA. The
    /// file appears whole or not at all (written to a temporary file, then renamed).
    pub fn write_png(&self, path: &Path, background: Option<[f32; 3]>) -> Result<()> {
        write_atomically(path, |w| self.encode_png(w, background))
    }

    /// Encodes the PNG that [`Image::write_png`] writes into `w` (the viewer sends these
    /// bytes, so its lossless frames and the CLI's files are the same image).
    pub fn encode_png(
        &self,
        w: &mut dyn Write,
        background: Option<[f32; 3]>,
    ) -> std::io::Result<()> {
        let (data, color) = match background {
            Some(bg) => (self.to_rgb8_over(bg), png::ColorType::Rgb),
            None => (self.to_rgba8(), png::ColorType::Rgba),
        };
        let mut enc = png::Encoder::new(w, self.width, self.height);
        enc.set_color(color);
        enc.set_depth(png::BitDepth::Eight);
        let mut writer = enc.write_header().map_err(std::io::Error::other)?;
        writer
            .write_image_data(&data)
            .map_err(std::io::Error::other)?;
        writer.finish().map_err(std::io::Error::other)
    }
}

/// PSNR in dB of the RGB channels of `a` against `b` (same size), each clamped to 0..1 and
/// scaled to 0..255, as `../shared/peers/compare.py` computes it; infinite when identical.
pub fn psnr(a: &Image, b: &Image) -> f64 {
    assert_eq!(
        (a.width, a.height),
        (b.width, b.height),
        "psnr needs images of one size"
    );
    let mut se = 0.0f64;
    for (p, q) in a.pixels.iter().zip(&b.pixels) {
        for c in 0..3 {
            let d = (p[c].clamp(0.0, 1.0) - q[c].clamp(0.0, 1.0)) as f64 * 255.0;
            se += d * d;
        }
    }
    let mse = se / (a.pixels.len() * 3) as f64;
    10.0 * (255.0f64 * 255.0 / mse).log10()
}

/// Writes `path` through a temporary file beside it, renamed into place once complete, so a
/// crash or a full disk never leaves a truncated output (and never touches an input).
pub fn write_atomically(
    path: &Path,
    write: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => std::path::PathBuf::from("."),
    };
    let name = path
        .file_name()
        .ok_or_else(|| Error::file(path, "is not a file path"))?;
    let tmp = dir.join(format!(
        ".{}.tmp{}",
        name.to_string_lossy(),
        std::process::id()
    ));
    let result = (|| {
        let file = std::fs::File::create(&tmp)?;
        let mut buf = std::io::BufWriter::new(file);
        write(&mut buf)?;
        let file = buf.into_inner().map_err(|e| e.into_error())?;
        file.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    result.map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        Error::io(path, e)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn straight_alpha_and_background_compositing() {
        let mut img = Image::new(2, 1);
        img.pixels[0] = Vec4::new(0.25, 0.0, 0.5, 0.5);
        assert_eq!(&img.to_rgba8()[..4], &[128, 0, 255, 128]);
        assert_eq!(&img.to_rgb8_over([1.0, 1.0, 1.0])[..3], &[191, 128, 255]);
        assert_eq!(&img.to_rgb8_over([0.0, 0.2, 0.0])[3..], &[0, 51, 0]);
    }

    #[test]
    fn png_is_written_whole() {
        let dir = std::env::temp_dir().join(format!("voxcast-img-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("x.png");
        Image::new(3, 2).write_png(&path, None).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        assert_eq!(&bytes[1..4], b"PNG");
        assert_eq!(
            std::fs::read_dir(&dir).unwrap().count(),
            1,
            "no temporary file left behind"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
