//! OME-Zarr / Zarr stores from Python (`voxcast-zarr`): a store's levels with their geometry,
//! any box of a level as a numpy array (what napari's multiscale layers slice), and a whole
//! level as a volume, read as `voxcast render STORE` reads it.

use std::path::PathBuf;

use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use voxcast_zarr::{Store, StoreKind};

use crate::{to_py, NativeVolume};

/// An opened store: its metadata only; voxels are read on request.
#[pyclass(frozen, module = "voxcast._voxcast")]
struct NativeStore {
    store: Store,
}

#[pymethods]
impl NativeStore {
    /// Opens a store (metadata only; every level checked before anything is decoded).
    #[staticmethod]
    fn open(py: Python<'_>, path: PathBuf) -> PyResult<NativeStore> {
        let store = py.detach(|| Store::open(&path)).map_err(to_py)?;
        Ok(NativeStore { store })
    }

    /// "ome-zarr" or "zarr-array".
    #[getter]
    fn kind(&self) -> &'static str {
        match self.store.kind {
            StoreKind::OmeZarr => "ome-zarr",
            StoreKind::PlainArray => "zarr-array",
        }
    }

    /// The image's name from the multiscales metadata, if any.
    #[getter]
    fn name(&self) -> Option<String> {
        self.store.name.clone()
    }

    /// The spatial unit of the axes ("micrometer", …), if any.
    #[getter]
    fn unit(&self) -> Option<String> {
        self.store.unit.clone()
    }

    /// What the reader wants the user to know (a time or channel axis read at index 0).
    #[getter]
    fn warnings(&self) -> Vec<String> {
        self.store.warnings.clone()
    }

    /// The levels, finest first: (path, dims (x, y, z), spacing (x, y, z), origin (x, y, z),
    /// numpy dtype name).
    #[getter]
    #[allow(clippy::type_complexity)]
    fn levels(&self) -> Vec<(String, [u64; 3], [f64; 3], [f64; 3], &'static str)> {
        self.store
            .levels
            .iter()
            .map(|l| {
                (
                    l.path.clone(),
                    l.dims,
                    l.spacing,
                    l.origin,
                    l.voxel_type.numpy_name(),
                )
            })
            .collect()
    }

    /// The box `[lo, hi)` (x, y, z grid points) of level `level` as a new numpy array indexed
    /// [z, y, x] (missing chunks as the fill value), read with the GIL released.
    fn read_region<'py>(
        &self,
        py: Python<'py>,
        level: usize,
        lo: [u64; 3],
        hi: [u64; 3],
    ) -> PyResult<Bound<'py, PyAny>> {
        let l = self.store.level(level).map_err(to_py)?;
        let shape = [2, 1, 0].map(|a| hi[a].saturating_sub(lo[a]) as usize);
        voxcast_zarr::with_type!(l.voxel_type, T, {
            let v = py.detach(|| l.read_region::<T>(lo, hi)).map_err(to_py)?;
            PyArray1::from_vec(py, v)
                .reshape(shape)
                .map(|a| a.into_any())
        })
    }

    /// Level `level` as an engine volume, refused above `budget` bytes.
    fn read_level(&self, py: Python<'_>, level: usize, budget: u64) -> PyResult<NativeVolume> {
        let volume = py
            .detach(|| self.store.read_level(level, budget))
            .map_err(to_py)?;
        Ok(NativeVolume::owned(volume))
    }
}

/// Is `path` a Zarr store voxcast opens (a folder with Zarr metadata at its top)?
#[pyfunction]
fn is_zarr_store(path: PathBuf) -> bool {
    voxcast_zarr::is_store(&path)
}

/// Adds this file's class and functions to the module.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<NativeStore>()?;
    m.add_function(wrap_pyfunction!(is_zarr_store, m)?)
}
