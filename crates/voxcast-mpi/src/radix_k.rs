//! Radix-k compositing [Peterka et al. 2009, as IceT]: each round, the ranks of a group (the
//! slabs one tree node split into) divide the image region they share into as many bands as
//! they are, each keeps one and receives that band from every other member, and combines the
//! pieces in the node's visibility order. After the last round each rank holds its band of
//! the finished image; the bands are gathered at rank 0. Binary swap is radix-k with groups of
//! two, direct send with one group of all. Only the non-empty rectangle of each piece is sent.

use glam::{DVec3, Vec4};
use voxcast::portion::{Combine, PartialImage};

use crate::comm::Comm;
use crate::decompose::Decomposition;
use crate::error::{Error, Result};

/// Rows `y0..y1` of an image, full width.
#[derive(Clone, Debug)]
pub struct Band {
    /// First row.
    pub y0: u32,
    /// One past the last row.
    pub y1: u32,
    /// The rows' pixels.
    pub pixels: Vec<Vec4>,
}

/// What compositing sent.
#[derive(Clone, Copy, Debug, Default)]
pub struct Traffic {
    /// Bytes this rank sent (headers included).
    pub bytes: u64,
    /// Messages this rank sent.
    pub messages: u64,
}

/// Composites this rank's `partial` with the other ranks' over `comm`; returns the band of
/// the finished image this rank holds afterwards. `eye` is the camera's eye in grid indices
/// (an orthographic eye far behind its image plane).
pub fn composite(
    comm: &dyn Comm,
    decomposition: &Decomposition,
    partial: PartialImage,
    eye: DVec3,
    traffic: &mut Traffic,
) -> Result<Band> {
    let (width, height) = (partial.width, partial.height);
    let combine = partial.combine;
    let factors = decomposition.factors();
    let rank = comm.rank();
    let digits = decomposition.digits(rank);
    let mut band = Band {
        y0: 0,
        y1: height,
        pixels: partial.pixels,
    };
    for level in (0..factors.len()).rev() {
        let k = factors[level];
        let me = digits[level];
        let stride: usize = factors[level + 1..].iter().product();
        let member = |j: usize| rank + j * stride - me * stride;
        let cuts = split(band.y0, band.y1, k);
        let mut pieces: Vec<Option<Piece>> = (0..k).map(|_| None).collect();
        pieces[me] = Some(Piece::of(&band, cuts[me], cuts[me + 1], width, combine));
        for s in 1..k {
            let (to, from) = ((me + s) % k, (me + k - s) % k);
            let out = Piece::of(&band, cuts[to], cuts[to + 1], width, combine).encode();
            traffic.bytes += out.len() as u64;
            traffic.messages += 1;
            let got = comm.exchange(member(to), &out, member(from))?;
            pieces[from] = Some(Piece::decode(&got)?);
        }
        let (y0, y1) = (cuts[me], cuts[me + 1]);
        let mut acc = vec![combine.empty(); ((y1 - y0) * width) as usize];
        for j in decomposition.visibility(rank, level, eye) {
            let piece = pieces[j].as_ref().expect("every member's piece arrived");
            piece.under(&mut acc, y0, width, combine)?;
        }
        band = Band {
            y0,
            y1,
            pixels: acc,
        };
    }
    Ok(band)
}

/// Every rank's band at rank 0, assembled into the image's pixels (`None` elsewhere).
pub fn gather(
    comm: &dyn Comm,
    band: &Band,
    width: u32,
    height: u32,
    combine: Combine,
    traffic: &mut Traffic,
) -> Result<Option<Vec<Vec4>>> {
    let own = Piece::of(band, band.y0, band.y1, width, combine).encode();
    if comm.rank() != 0 {
        traffic.bytes += own.len() as u64;
        traffic.messages += 1;
    }
    let Some(all) = comm.gather(&own)? else {
        return Ok(None);
    };
    let mut image = vec![combine.empty(); (width * height) as usize];
    for bytes in all {
        let piece = Piece::decode(&bytes)?;
        piece.under(&mut image, 0, width, combine)?;
    }
    Ok(Some(image))
}

/// `k` bands of rows `y0..y1`, as even as rows allow: the k + 1 row boundaries.
fn split(y0: u32, y1: u32, k: usize) -> Vec<u32> {
    let rows = (y1 - y0) as u64;
    (0..=k as u64)
        .map(|i| y0 + (rows * i / k as u64) as u32)
        .collect()
}

/// The non-empty rectangle of a band's rows `y0..y1`: `(x0, y0, x1, y1)` and its pixels.
struct Piece {
    rect: [u32; 4],
    pixels: Vec<Vec4>,
}

impl Piece {
    /// Rows `y0..y1` of `band`, cut to the rectangle of the pixels that are not empty.
    fn of(band: &Band, y0: u32, y1: u32, width: u32, combine: Combine) -> Piece {
        let empty = combine.empty();
        let at = |x: u32, y: u32| band.pixels[((y - band.y0) * width + x) as usize];
        let (mut x0, mut x1, mut r0, mut r1) = (width, 0, y1, y0);
        for y in y0..y1 {
            for x in 0..width {
                let p = at(x, y);
                let filled = match combine {
                    Combine::Over => p != empty,
                    Combine::Projection => p.w > 0.0,
                };
                if filled {
                    (x0, x1) = (x0.min(x), x1.max(x + 1));
                    (r0, r1) = (r0.min(y), r1.max(y + 1));
                }
            }
        }
        if x0 >= x1 {
            return Piece {
                rect: [0, y0, 0, y0],
                pixels: Vec::new(),
            };
        }
        let mut pixels = Vec::with_capacity(((x1 - x0) * (r1 - r0)) as usize);
        for y in r0..r1 {
            for x in x0..x1 {
                pixels.push(at(x, y));
            }
        }
        Piece {
            rect: [x0, r0, x1, r1],
            pixels,
        }
    }

    fn encode(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(16 + self.pixels.len() * 16);
        for v in self.rect {
            out.extend_from_slice(&v.to_le_bytes());
        }
        for p in &self.pixels {
            for c in p.to_array() {
                out.extend_from_slice(&c.to_le_bytes());
            }
        }
        out
    }

    fn decode(bytes: &[u8]) -> Result<Piece> {
        let bad = || Error::Transport(format!("a {}-byte image piece is malformed", bytes.len()));
        let word = |i: usize| -> Result<[u8; 4]> {
            bytes
                .get(i * 4..i * 4 + 4)
                .and_then(|b| b.try_into().ok())
                .ok_or_else(bad)
        };
        let mut rect = [0u32; 4];
        for (i, r) in rect.iter_mut().enumerate() {
            *r = u32::from_le_bytes(word(i)?);
        }
        let [x0, y0, x1, y1] = rect;
        let n = (x1.checked_sub(x0).ok_or_else(bad)? as usize)
            * (y1.checked_sub(y0).ok_or_else(bad)? as usize);
        if bytes.len() != 16 + n * 16 {
            return Err(bad());
        }
        let pixels = (0..n)
            .map(|i| {
                let c = |j: usize| f32::from_le_bytes(word(4 + i * 4 + j).expect("length checked"));
                Vec4::new(c(0), c(1), c(2), c(3))
            })
            .collect();
        Ok(Piece { rect, pixels })
    }

    /// Combines this piece behind what `acc` (rows from `acc_y0`, full `width`) holds.
    fn under(&self, acc: &mut [Vec4], acc_y0: u32, width: u32, combine: Combine) -> Result<()> {
        let [x0, y0, x1, y1] = self.rect;
        let w = (x1 - x0) as usize;
        if w == 0 {
            return Ok(());
        }
        if x1 > width || y0 < acc_y0 || ((y1 - acc_y0) * width) as usize > acc.len() {
            return Err(Error::Transport(format!(
                "an image piece {:?} lies outside the band from row {acc_y0}",
                self.rect
            )));
        }
        for (r, row) in self.pixels.chunks(w).enumerate() {
            let start = ((y0 - acc_y0 + r as u32) * width + x0) as usize;
            combine.over(&mut acc[start..start + w], row);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_piece_round_trips_and_sends_only_its_rectangle() {
        let width = 10;
        let mut pixels = vec![Vec4::ZERO; 60];
        pixels[2 * 10 + 3] = Vec4::new(0.1, 0.2, 0.3, 0.5);
        pixels[4 * 10 + 6] = Vec4::splat(1.0);
        let band = Band {
            y0: 0,
            y1: 6,
            pixels,
        };
        let piece = Piece::of(&band, 1, 6, width, Combine::Over);
        assert_eq!(piece.rect, [3, 2, 7, 5]);
        let bytes = piece.encode();
        assert_eq!(bytes.len(), 16 + 4 * 3 * 16);
        let back = Piece::decode(&bytes).unwrap();
        let mut acc = vec![Vec4::ZERO; 50];
        back.under(&mut acc, 1, width, Combine::Over).unwrap();
        assert_eq!(acc[(2 - 1) * 10 + 3], Vec4::new(0.1, 0.2, 0.3, 0.5));
        assert!(Piece::decode(&bytes[..20]).is_err());
        let empty = Piece::of(&band, 0, 1, width, Combine::Over);
        assert_eq!(empty.encode().len(), 16);
    }

    #[test]
    fn bands_cover_the_rows_once() {
        assert_eq!(split(0, 10, 3), vec![0, 3, 6, 10]);
        assert_eq!(split(4, 6, 3), vec![4, 4, 5, 6]);
    }
}
