//! Files with a channel axis (fluorescence stacks: one channel per stain): the readers
//! decode the voxels as the file orders them, then split them into one volume per channel
//! on the same grid (see `voxcast::channel`). Splitting copies once: for a moment the
//! file's voxels are held twice.

use std::path::Path;

use voxcast::volume::{IntoVoxelData, Voxels};
use voxcast::{Error, Grid, Result, Volume, VoxelData};

/// The most channels a file may have.
pub const MAX_CHANNELS: usize = voxcast::channel::MAX_CHANNELS;

/// The voxels of `data` as `channels` separate channels, the file storing them in runs of
/// `run` values per channel, channels cycling: `run = 1` when the channel varies fastest
/// (NRRD's leading vector axis, MetaImage's `ElementNumberOfChannels`), one slice's pixels
/// when whole slices alternate (an ImageJ hyperstack's planes), one volume's voxels when the
/// channel is the slowest axis (OME-Zarr's `c`).
pub fn split(data: &VoxelData, channels: usize, run: usize) -> Vec<VoxelData> {
    voxcast::with_voxels!(data, |v| split_typed(v, channels, run)
        .into_iter()
        .map(|c| Voxels::from_vec(c).into_voxel_data())
        .collect())
}

fn split_typed<T: Copy>(v: &[T], channels: usize, run: usize) -> Vec<Vec<T>> {
    let run = run.max(1);
    let per_channel = v.len() / channels.max(1);
    let mut out: Vec<Vec<T>> = (0..channels)
        .map(|_| Vec::with_capacity(per_channel))
        .collect();
    for group in v.chunks(run * channels) {
        for (c, part) in group.chunks(run).enumerate() {
            out[c].extend_from_slice(part);
        }
    }
    out
}

/// One volume of `parts.len()` channels on `grid` (the first is the volume's own voxels).
pub fn volume_of(grid: Grid, parts: Vec<VoxelData>, path: &Path) -> Result<Volume> {
    let mut parts = parts.into_iter();
    let first = parts
        .next()
        .ok_or_else(|| Error::file(path, "no channel in the file"))?;
    let first = crate::make_volume(grid, first, path)?;
    let rest = parts
        .enumerate()
        .map(|(i, d)| {
            Volume::new(grid, d)
                .map(std::sync::Arc::new)
                .map_err(|e| Error::file(path, format!("channel {}: {e}", i + 1)))
        })
        .collect::<Result<Vec<_>>>()?;
    first
        .with_channels(rest)
        .map_err(|e| Error::file(path, e.to_string()))
}

/// Checks a file's channel count against what voxcast renders; `field` names where the
/// file says it.
pub fn check_count(channels: usize, path: &Path, field: &str) -> Result<()> {
    if channels == 0 || channels > MAX_CHANNELS {
        return Err(Error::file(
            path,
            format!(
                "{field}: {channels} channels; voxcast renders 1 to {MAX_CHANNELS} (extract the ones wanted first)"
            ),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn split_undoes_each_layout() {
        // Two channels of six values: a = 0..6, b = 10..16.
        let a: Vec<u16> = (0..6).collect();
        let b: Vec<u16> = (10..16).collect();
        let interleaved: Vec<u16> = a.iter().zip(&b).flat_map(|(x, y)| [*x, *y]).collect();
        let planes: Vec<u16> = [&a[0..3], &b[0..3], &a[3..6], &b[3..6]].concat();
        let stacked: Vec<u16> = [&a[..], &b[..]].concat();
        for (data, run) in [(interleaved, 1), (planes, 3), (stacked, 6)] {
            let parts = split(&VoxelData::U16(Voxels::from_vec(data)), 2, run);
            let got: Vec<Vec<f32>> = parts
                .iter()
                .map(|p| (0..p.len()).map(|i| p.get_f32(i)).collect())
                .collect();
            let want = |v: &[u16]| v.iter().map(|&x| x as f32).collect::<Vec<_>>();
            assert_eq!(got, vec![want(&a), want(&b)], "run {run}");
        }
    }

    #[test]
    fn channel_counts_beyond_four_are_refused_by_field() {
        let err = check_count(5, Path::new("cells.nrrd"), "sizes").unwrap_err();
        assert!(
            err.to_string()
                .contains("sizes: 5 channels; voxcast renders 1 to 4"),
            "{err}"
        );
        assert!(check_count(3, Path::new("x"), "sizes").is_ok());
    }
}
