//! Reading a scene's label file and attaching it to its volume. The label grid must be the
//! volume's: the same grid points, and spacing and origin equal to within 0.1 % of a voxel
//! (labels are not resampled — a segmentation is made on its image's grid).

use std::path::{Path, PathBuf};
use std::sync::Arc;

use super::map::LabelMap;
use crate::error::{Error, Result};
use crate::scene::{data_dir, Scene};
use crate::volume::Volume;

impl Scene {
    /// Where the label file is (`labels.source`), or `None` when there is none.
    pub fn labels_path(&self) -> Option<PathBuf> {
        let spec = self.labels.as_ref()?;
        let source = spec.source.as_ref()?;
        if let Some(name) = &spec.fetch {
            return Some(data_dir().join(name).join(source));
        }
        let p = PathBuf::from(source);
        Some(match (&self.base_dir, p.is_absolute()) {
            (Some(dir), false) => dir.join(p),
            _ => p,
        })
    }

    /// `volume` with the scene's label file attached, read through `read_file`; unchanged
    /// when the scene has no `labels.source`.
    pub fn attach_labels(
        &self,
        volume: Volume,
        read_file: &dyn Fn(&Path) -> Result<Volume>,
    ) -> Result<Volume> {
        let Some(path) = self.labels_path() else {
            return Ok(volume);
        };
        if !path.exists() {
            let hint = match self.labels.as_ref().and_then(|l| l.fetch.as_ref()) {
                Some(name) => format!(
                    " (data set '{name}': run `scripts/fetch-data {name}`, or set VOXCAST_DATA)"
                ),
                None => String::new(),
            };
            return Err(Error::file(
                &path,
                format!("labels.source: the file does not exist{hint}"),
            ));
        }
        let file = read_file(&path)?;
        let map = labels_on_grid(&file, &volume, &path)?;
        volume.with_labels(Arc::new(map))
    }
}

/// The ids of `file` as a label map on `volume`'s grid, checked to be that grid.
pub fn labels_on_grid(file: &Volume, volume: &Volume, path: &Path) -> Result<LabelMap> {
    let (a, b) = (file.grid(), volume.grid());
    let at = format!("labels.source ({})", path.display());
    if a.dims != b.dims {
        return Err(Error::invalid(
            at,
            format!(
                "the label grid {:?} does not match the volume's {:?} (labels are not resampled)",
                a.dims, b.dims
            ),
        ));
    }
    let voxel = b.voxel_length();
    let close = |x: [f64; 3], y: [f64; 3], tol: f64| (0..3).all(|i| (x[i] - y[i]).abs() <= tol);
    if !close(a.spacing, b.spacing, 1e-3 * voxel) || !close(a.origin, b.origin, 1e-3 * voxel) {
        return Err(Error::invalid(
            at,
            format!(
                "spacing {:?} and origin {:?} differ from the volume's {:?} and {:?} (labels are not resampled; set volume.spacing/origin if the volume's are wrong)",
                a.spacing, a.origin, b.spacing, b.origin
            ),
        ));
    }
    LabelMap::from_voxels(file.data(), a.dims, &at)
}
