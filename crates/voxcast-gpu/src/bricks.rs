//! Bricks: a volume larger than the adapter's 3D texture limit is cut into boxes that each
//! fit, overlapping by enough voxels that every sample a brick owns (with its filter
//! footprint, gradient and one step of slack) reads only that brick's texture.

use voxcast::volume::{Voxel, VoxelData};

use crate::error::{GpuError, Result};

/// Stands for "unbounded" in an owned box (the outer faces of the outer bricks).
pub(crate) const BIG: f32 = 1e30;

/// One brick: the index box it owns and the voxels its texture holds.
#[derive(Clone, Debug, PartialEq)]
pub struct Brick {
    /// Position in the brick grid.
    pub index: [usize; 3],
    /// Owned box, low corner (grid index units; −BIG on the volume's low faces).
    pub owned_lo: [f32; 3],
    /// Owned box, high corner (+BIG on the volume's high faces).
    pub owned_hi: [f32; 3],
    /// Global grid index of the texture's first voxel.
    pub origin: [usize; 3],
    /// The texture's size in voxels.
    pub dims: [usize; 3],
}

/// How a volume is cut into bricks.
#[derive(Clone, Debug, PartialEq)]
pub struct BrickPlan {
    /// Bricks per axis.
    pub counts: [usize; 3],
    /// The bricks, x fastest.
    pub bricks: Vec<Brick>,
}

impl BrickPlan {
    /// Whether the volume needs more than one brick.
    pub fn is_bricked(&self) -> bool {
        self.bricks.len() > 1
    }
}

/// Cuts a `dims` volume into bricks whose edges are at most `limit` voxels, overlapping by
/// `pad` voxels on each side; one brick when the volume fits.
pub fn plan_bricks(dims: [usize; 3], limit: u32, pad: usize) -> Result<BrickPlan> {
    let limit = limit as usize;
    if dims.iter().all(|&n| n <= limit) {
        return Ok(BrickPlan {
            counts: [1, 1, 1],
            bricks: vec![Brick {
                index: [0, 0, 0],
                owned_lo: [-BIG; 3],
                owned_hi: [BIG; 3],
                origin: [0; 3],
                dims,
            }],
        });
    }
    // Owned extent per brick along each axis: the texture holds it plus the pad both sides
    // and the closing grid point.
    let mut axes: Vec<Vec<(f32, f32, usize, usize)>> = Vec::new();
    for &n in &dims {
        if n <= limit {
            axes.push(vec![(-BIG, BIG, 0, n)]);
            continue;
        }
        let owned = limit
            .checked_sub(2 * pad + 1)
            .filter(|&o| o >= 1)
            .ok_or_else(|| {
                GpuError::Limit(format!(
                    "the adapter's 3D texture limit ({limit} voxels) is too small to brick this \
                 volume (each brick needs a {pad}-voxel overlap on both sides)"
                ))
            })?;
        let count = (n - 1).div_ceil(owned);
        let axis = (0..count)
            .map(|b| {
                let lo = b * owned;
                let hi = ((b + 1) * owned).min(n - 1);
                let tex_lo = lo.saturating_sub(pad);
                let tex_hi = (hi + pad).min(n - 1);
                (
                    if b == 0 { -BIG } else { lo as f32 },
                    if b + 1 == count { BIG } else { hi as f32 },
                    tex_lo,
                    tex_hi - tex_lo + 1,
                )
            })
            .collect();
        axes.push(axis);
    }
    let counts = [axes[0].len(), axes[1].len(), axes[2].len()];
    let mut bricks = Vec::with_capacity(counts.iter().product());
    for (k, z) in axes[2].iter().enumerate() {
        for (j, y) in axes[1].iter().enumerate() {
            for (i, x) in axes[0].iter().enumerate() {
                bricks.push(Brick {
                    index: [i, j, k],
                    owned_lo: [x.0, y.0, z.0],
                    owned_hi: [x.1, y.1, z.1],
                    origin: [x.2, y.2, z.2],
                    dims: [x.3, y.3, z.3],
                });
            }
        }
    }
    Ok(BrickPlan { counts, bricks })
}

/// The texel format a volume is stored in, and how a texel maps back to data values.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct TexelFormat {
    /// The texture format.
    pub format: wgpu::TextureFormat,
    /// data = texel · scale + offset (exact for every stored integer).
    pub scale: f32,
    /// See `scale`.
    pub offset: f32,
    /// Bytes per voxel on the device.
    pub bytes: usize,
    /// Whether the hardware filters it.
    pub filterable: bool,
}

impl TexelFormat {
    /// 8-bit data in R8Unorm and 16-bit data in R16Unorm (signed types biased to unsigned, so
    /// every value stays exact); everything else, and 16-bit data where the adapter lacks
    /// 16-bit normalized formats, in R32Float, which is exact for 16-bit integers too.
    pub fn for_data(data: &VoxelData, norm16: bool, float_filterable: bool) -> TexelFormat {
        let float = TexelFormat {
            format: wgpu::TextureFormat::R32Float,
            scale: 1.0,
            offset: 0.0,
            bytes: 4,
            filterable: float_filterable,
        };
        let unorm = |format, max: f32, offset: f32, bytes| TexelFormat {
            format,
            scale: max,
            offset,
            bytes,
            filterable: true,
        };
        match data {
            VoxelData::U8(_) => unorm(wgpu::TextureFormat::R8Unorm, 255.0, 0.0, 1),
            VoxelData::I8(_) => unorm(wgpu::TextureFormat::R8Unorm, 255.0, -128.0, 1),
            VoxelData::U16(_) if norm16 => unorm(wgpu::TextureFormat::R16Unorm, 65535.0, 0.0, 2),
            VoxelData::I16(_) if norm16 => {
                unorm(wgpu::TextureFormat::R16Unorm, 65535.0, -32768.0, 2)
            }
            _ => float,
        }
    }

    /// The f32 format (prefiltered coefficients).
    pub fn float(float_filterable: bool) -> TexelFormat {
        TexelFormat {
            format: wgpu::TextureFormat::R32Float,
            scale: 1.0,
            offset: 0.0,
            bytes: 4,
            filterable: float_filterable,
        }
    }
}

/// Appends the texels of the voxels at `range` (one x-run of the volume) in `format`'s encoding.
pub(crate) fn encode_row(
    data: &VoxelData,
    range: std::ops::Range<usize>,
    format: TexelFormat,
    out: &mut Vec<u8>,
) {
    match (data, format.format) {
        (VoxelData::U8(v), wgpu::TextureFormat::R8Unorm) => {
            out.extend_from_slice(&v.as_slice()[range])
        }
        (VoxelData::I8(v), wgpu::TextureFormat::R8Unorm) => {
            out.extend(v.as_slice()[range].iter().map(|&x| (x as i16 + 128) as u8))
        }
        (VoxelData::U16(v), wgpu::TextureFormat::R16Unorm) => {
            out.extend(v.as_slice()[range].iter().flat_map(|x| x.to_le_bytes()))
        }
        (VoxelData::I16(v), wgpu::TextureFormat::R16Unorm) => out.extend(
            v.as_slice()[range]
                .iter()
                .flat_map(|&x| ((x as i32 + 32768) as u16).to_le_bytes()),
        ),
        _ => voxcast::with_voxels!(data, |v| encode_f32(&v[range], out)),
    }
}

/// Appends f32 texels.
pub(crate) fn encode_f32<T: Voxel>(values: &[T], out: &mut Vec<u8>) {
    out.extend(values.iter().flat_map(|x| x.to_f32().to_le_bytes()));
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_volume_that_fits_is_one_brick() {
        let plan = plan_bricks([100, 50, 20], 256, 4).unwrap();
        assert!(!plan.is_bricked());
        assert_eq!(plan.bricks[0].dims, [100, 50, 20]);
    }

    #[test]
    fn bricks_partition_the_grid_and_cover_their_pad() {
        let (n, limit, pad) = (100usize, 32u32, 4usize);
        let plan = plan_bricks([n, 20, n], limit, pad).unwrap();
        assert_eq!(plan.counts[1], 1);
        assert!(plan.counts[0] > 1);
        for b in &plan.bricks {
            assert!(b.dims.iter().all(|&d| d <= limit as usize), "{b:?}");
            for a in [0, 2] {
                let lo = b.owned_lo[a].max(0.0) as usize;
                let hi = b.owned_hi[a].min((n - 1) as f32) as usize;
                // Every owned point's pad lies in the texture (or outside the grid).
                assert!(b.origin[a] <= lo.saturating_sub(pad), "{b:?}");
                assert!(
                    b.origin[a] + b.dims[a] - 1 >= (hi + pad).min(n - 1),
                    "{b:?}"
                );
            }
        }
        // Owned boxes tile the axis with no gap: each brick starts where the last ended.
        let xs: Vec<_> = plan
            .bricks
            .iter()
            .filter(|b| b.index[1] == 0 && b.index[2] == 0)
            .collect();
        for w in xs.windows(2) {
            assert_eq!(w[0].owned_hi[0], w[1].owned_lo[0]);
        }
    }

    #[test]
    fn a_limit_below_the_overlap_is_a_clear_error() {
        let e = plan_bricks([100, 100, 100], 8, 4).unwrap_err().to_string();
        assert!(e.contains("texture limit (8 voxels)"), "{e}");
    }

    #[test]
    fn signed_16_bit_data_stays_exact() {
        let data = VoxelData::I16(voxcast::Voxels::from_vec(vec![-32768i16, -1, 0, 32767]));
        let f = TexelFormat::for_data(&data, true, false);
        let mut out = Vec::new();
        encode_row(&data, 0..4, f, &mut out);
        let texels: Vec<u16> = out
            .chunks(2)
            .map(|c| u16::from_le_bytes([c[0], c[1]]))
            .collect();
        let back: Vec<f32> = texels
            .iter()
            .map(|&t| (t as f32 / 65535.0) * f.scale + f.offset)
            .collect();
        // The device's unorm conversion rounds t / 65535 to f32: the round trip stays within
        // a hundredth of a data unit (LUT entries are span / 4095 apart).
        for (b, v) in back.iter().zip([-32768.0, -1.0, 0.0, 32767.0]) {
            assert!((b - v).abs() < 0.01, "{b} vs {v}");
        }
    }
}
