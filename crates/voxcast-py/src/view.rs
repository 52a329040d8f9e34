//! `ViewSession`: the interactive viewer's session (`voxcast-view`) embedded in the Python
//! process, for the Jupyter widget: the page's messages in, frames, slices and replies out,
//! rendered by the viewer's own worker with the GIL released while Python waits.

use std::time::Duration;

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyString};
use voxcast_view::{BackendChoice, Outbound, Session, ViewerConfig};

use crate::{parse_scene, NativeVolume};

/// One page's session on a volume: `send` the page's JSON messages, `recv` what the
/// viewer answers (JSON text or binary frames and slices).
#[pyclass(frozen, module = "voxcast._voxcast")]
pub(crate) struct ViewSession {
    session: Session,
}

fn to_python(py: Python<'_>, m: Outbound) -> Py<PyAny> {
    match m {
        Outbound::Text(t) => PyString::new(py, &t).into_any().unbind(),
        Outbound::Binary(b) => PyBytes::new(py, &b).into_any().unbind(),
    }
}

#[pymethods]
impl ViewSession {
    /// Starts a session for the scene (JSON) on the volume (shared, not copied), rendering
    /// on `backend` (cpu, gpu or auto) with `threads` CPU threads (0 = one per core).
    #[new]
    #[pyo3(signature = (scene_json, volume, backend="cpu", threads=0))]
    fn new(
        py: Python<'_>,
        scene_json: &str,
        volume: &NativeVolume,
        backend: &str,
        threads: usize,
    ) -> PyResult<ViewSession> {
        let scene = parse_scene(scene_json)?;
        let backend = BackendChoice::parse(backend).map_err(|_| {
            PyValueError::new_err(format!("backend must be cpu, gpu or auto, not '{backend}'"))
        })?;
        let mut config = ViewerConfig::new(scene, volume.volume.clone());
        config.backend = backend;
        config.threads = threads;
        let session = py
            .detach(|| Session::start(config))
            .map_err(|e| PyValueError::new_err(format!("{e:#}")))?;
        Ok(ViewSession { session })
    }

    /// The hello message (JSON): scene, volume geometry, histogram, presets, views, limits.
    fn hello(&self) -> &str {
        self.session.hello()
    }

    /// Hands one page message (JSON text) to the session; returns its direct reply (JSON
    /// text: an error, a probe, a saved scene) or None. Never raises for a bad message.
    fn send(&self, py: Python<'_>, text: &str) -> Option<Py<PyAny>> {
        let reply = py.detach(|| self.session.receive(text));
        reply.map(|m| to_python(py, m))
    }

    /// The next message from the session's threads (str for JSON, bytes for a frame or a
    /// slice), waiting at most `timeout_s` seconds with the GIL released; None on timeout
    /// or after `close`.
    #[pyo3(signature = (timeout_s=0.1))]
    fn recv(&self, py: Python<'_>, timeout_s: f64) -> PyResult<Option<Py<PyAny>>> {
        if !(timeout_s.is_finite() && timeout_s >= 0.0) {
            return Err(PyValueError::new_err(format!(
                "timeout_s must be a finite number ≥ 0, got {timeout_s}"
            )));
        }
        let timeout = Duration::from_secs_f64(timeout_s.min(3600.0));
        let m = py.detach(|| self.session.next(timeout));
        Ok(m.map(|m| to_python(py, m)))
    }

    /// Ends the session (cancels the frame in flight, stops the worker). Idempotent.
    fn close(&self, py: Python<'_>) {
        py.detach(|| self.session.close());
    }
}

/// The viewer's built-in page assets, as `voxcast view` serves them: `script` (defines
/// `mountViewer(root, host)`), `css` and `html` (the page, with placeholders).
#[pyfunction]
pub(crate) fn viewer_assets(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("script", voxcast_view::assets::script())?;
    d.set_item("css", voxcast_view::assets::css())?;
    d.set_item("html", voxcast_view::assets::html())?;
    Ok(d)
}

/// Registers the class and the function in the native module.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<ViewSession>()?;
    m.add_function(wrap_pyfunction!(viewer_assets, m)?)?;
    Ok(())
}
