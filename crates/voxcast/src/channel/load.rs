//! Reading a scene's channels: the channels of `volume.source` itself (a 4D file with a
//! channel axis), separate files (one per stain), or both — or, as for `volume.source`, a
//! synthetic generator's name (made on the volume's grid points and voxel type). Every channel must lie on the
//! volume's grid — the same grid points, spacing and origin within 0.1 % of a voxel —
//! and hold its voxel type (channels are not resampled or converted).

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use crate::error::{Error, Result};
use crate::scene::Scene;
use crate::synthetic::Generator;
use crate::volume::Volume;

impl Scene {
    /// Where `channels[index]`'s file is, or `None` when it is a channel of `volume.source`.
    pub fn channel_path(&self, index: usize) -> Option<PathBuf> {
        let spec = self.channels.as_ref()?.get(index)?;
        let p = PathBuf::from(spec.source.as_ref()?);
        Some(match (&self.base_dir, p.is_absolute()) {
            (Some(dir), false) => dir.join(p),
            _ => p,
        })
    }

    /// `volume` (as read from `volume.source`, with all its channels) rearranged into the
    /// scene's channels: channel i is `channels[i]`'s, read from its own file through
    /// `read_file` where it names one. Without `channels`, the file's channel 0 alone.
    pub fn attach_channels(
        &self,
        volume: Volume,
        read_file: &dyn Fn(&Path) -> Result<Volume>,
    ) -> Result<Volume> {
        let Some(specs) = &self.channels else {
            return Ok(volume.without_channels());
        };
        let mut files: HashMap<PathBuf, Volume> = HashMap::new();
        let mut picked = Vec::with_capacity(specs.len());
        for (i, spec) in specs.iter().enumerate() {
            let key = format!("channels[{i}]");
            let j = spec.file_channel(i);
            let generator = spec
                .source
                .as_deref()
                .and_then(Generator::from_name)
                .filter(|_| self.channel_path(i).is_some_and(|p| !p.exists()));
            let channel = match (self.channel_path(i), generator) {
                (None, _) => pick(&volume, j, &key, "volume.source")?,
                // A generator name, as volume.source may be: on the volume's grid points.
                (Some(_), Some(g)) => {
                    let made = g.generate(volume.grid().dims, volume.data().voxel_type())?;
                    same_grid(&made, &volume, &format!("{key}.source"))?;
                    made
                }
                (Some(path), None) => {
                    if !files.contains_key(&path) {
                        if !path.exists() {
                            return Err(Error::file(
                                &path,
                                format!("{key}.source: the file does not exist"),
                            ));
                        }
                        let file = read_file(&path)?;
                        same_grid(
                            &file,
                            &volume,
                            &format!("{key}.source ({})", path.display()),
                        )?;
                        files.insert(path.clone(), file);
                    }
                    let file = &files[&path];
                    pick(file, j, &key, &path.display().to_string())?
                }
            };
            picked.push(channel);
        }
        drop(files);
        let mut picked = picked.into_iter();
        let first = picked.next().ok_or_else(|| {
            Error::invalid(
                "channels",
                "empty: give 1 to 4 channels, or leave the key out",
            )
        })?;
        // The first channel's geometry is the volume file's (a channel file may differ by
        // the tolerance): every channel takes the volume's grid.
        let grid = *volume.grid();
        let rest = picked
            .map(|c| c.with_geometry(grid).map(Arc::new))
            .collect::<Result<Vec<_>>>()?;
        first.with_geometry(grid)?.with_channels(rest)
    }
}

/// Channel `j` of `file` (as its own single-channel volume), named for errors by `key`.
fn pick(file: &Volume, j: usize, key: &str, what: &str) -> Result<Volume> {
    match j {
        0 => Ok(file.clone().without_channels()),
        _ => file
            .extra_channels()
            .get(j - 1)
            .map(|c| Volume::clone(c))
            .ok_or_else(|| {
                Error::invalid(
                    format!("{key}.channel"),
                    format!(
                        "channel {j} of {what}, which has {} (counted from 0)",
                        file.channel_count()
                    ),
                )
            }),
    }
}

/// Checks that `file` lies on `volume`'s grid.
fn same_grid(file: &Volume, volume: &Volume, at: &str) -> Result<()> {
    let (a, b) = (file.grid(), volume.grid());
    if a.dims != b.dims {
        return Err(Error::invalid(
            at,
            format!(
                "a {:?} grid, where the volume's is {:?} (channels are not resampled)",
                a.dims, b.dims
            ),
        ));
    }
    let voxel = b.voxel_length();
    let close = |x: [f64; 3], y: [f64; 3]| (0..3).all(|i| (x[i] - y[i]).abs() <= 1e-3 * voxel);
    if !close(a.spacing, b.spacing) || !close(a.origin, b.origin) {
        return Err(Error::invalid(
            at,
            format!(
                "spacing {:?} and origin {:?} differ from the volume's {:?} and {:?} (channels are not resampled; set volume.spacing/origin if the volume's are wrong)",
                a.spacing, a.origin, b.spacing, b.origin
            ),
        ));
    }
    Ok(())
}
