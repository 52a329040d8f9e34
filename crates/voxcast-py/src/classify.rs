//! Material classification from Python (`voxcast.classify`): the histogram model's fit and
//! every voxel's material fractions, as `voxcast classify` computes them.

use numpy::{PyArray1, PyArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyBytes;
use voxcast::material::{self, Basis, Init, MaterialModel, Method, ValueBins};

use crate::{to_py, NativeVolume};

/// The fit's start and the way fractions are read off, from their CLI names.
fn options(init: &str, method: &str) -> PyResult<(Init, Method, Basis)> {
    let init = match init {
        "auto" => Init::Auto,
        "ct" => Init::Ct,
        other => {
            return Err(PyValueError::new_err(format!(
                "init: unknown start '{other}' (auto or ct)"
            )))
        }
    };
    let (method, basis) = match method {
        "model" => (Method::Model, Basis::WithMixtures),
        "value-only" => (Method::ModelValueOnly, Basis::WithMixtures),
        "gmm" => (Method::PurePosterior, Basis::PureOnly),
        "threshold" => (Method::HardThreshold, Basis::WithMixtures),
        other => {
            return Err(PyValueError::new_err(format!(
                "method: unknown method '{other}' (model, value-only, gmm, threshold)"
            )))
        }
    };
    Ok((init, method, basis))
}

/// Fits `materials` materials to the volume's histogram and classifies every voxel: the
/// model as JSON (materials with `volume_share`, `mixture_shares`) and the fractions,
/// float32 `[z, y, x, K]`. The GIL is released while it works.
#[pyfunction]
pub(crate) fn classify_materials<'py>(
    py: Python<'py>,
    volume: &NativeVolume,
    materials: usize,
    init: &str,
    method: &str,
) -> PyResult<(String, Bound<'py, PyAny>)> {
    if materials == 0 || materials > 16 {
        return Err(PyValueError::new_err(format!(
            "materials: must be 1..=16, got {materials}"
        )));
    }
    let (init, method, basis) = options(init, method)?;
    let v = volume.volume.clone();
    let [nx, ny, nz] = v.grid().dims;
    let voxels = (nx as u128) * (ny as u128) * (nz as u128);
    if voxels * materials as u128 * 4 > isize::MAX as u128 {
        return Err(PyValueError::new_err(
            "materials: the fractions would not fit in memory",
        ));
    }
    let (model, fractions) = py
        .detach(|| -> voxcast::Result<_> {
            let bins = ValueBins::of(&v);
            let model = MaterialModel::fit(&bins, materials, init, basis)?;
            let fractions = material::classify(&v, &model, method);
            Ok((model, fractions))
        })
        .map_err(to_py)?;
    let shares = model.volume_shares();
    let report = serde_json::json!({
        "materials": model.materials.iter().zip(&shares).map(|(m, s)| serde_json::json!({
            "mean": m.mean, "sigma": m.sigma, "share": m.share, "volume_share": s,
        })).collect::<Vec<_>>(),
        "mixture_shares": model.mixture_shares,
    });
    let array = PyArray1::from_vec(py, fractions)
        .reshape([nz, ny, nx, materials])?
        .into_any();
    Ok((report.to_string(), array))
}

/// A PNG of the volume's histogram with the fitted model drawn over it (as
/// `voxcast classify --plot` draws it); `model_json` holds `materials` and `mixture_shares`.
#[pyfunction]
pub(crate) fn plot_materials<'py>(
    py: Python<'py>,
    volume: &NativeVolume,
    model_json: &str,
    width: u32,
    height: u32,
) -> PyResult<Bound<'py, PyBytes>> {
    if !(64..=4096).contains(&width) || !(64..=4096).contains(&height) {
        return Err(PyValueError::new_err(format!(
            "size: {width}×{height} is outside 64..=4096 per side"
        )));
    }
    let model: MaterialModel = serde_json::from_str(model_json)
        .map_err(|e| PyValueError::new_err(format!("the material model: {e}")))?;
    let v = volume.volume.clone();
    let png = py.detach(|| {
        let bins = ValueBins::of(&v);
        let mut out = Vec::new();
        material::plot::plot(&bins, &model, width, height)
            .encode_png(&mut out, None)
            .map(|_| out)
    });
    let png = png.map_err(|e| PyValueError::new_err(e.to_string()))?;
    Ok(PyBytes::new(py, &png))
}
