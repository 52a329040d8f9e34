//! `NativeRenderer`: a scene resolved against a volume on the CPU or the GPU, rendering
//! frames with the GIL released — interruptible (Ctrl-C) and reporting progress on the CPU.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{mpsc, Mutex};
use std::time::Duration;

use numpy::{PyArray1, PyArrayMethods};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use voxcast::{Frame, Image, Renderer};
use voxcast_gpu::{AnyRenderer, GpuRenderer};

use crate::{parse_scene, to_py, NativeVolume};

/// How often a waiting render looks at Python's signals and reports progress.
const POLL: Duration = Duration::from_millis(100);

/// The renderer on its backend: the CPU one renders from several Python threads at once, the
/// GPU one (which needs `&mut` for its device buffers) one frame at a time.
enum Backend {
    Cpu(Renderer),
    Gpu(Mutex<Box<GpuRenderer>>),
}

/// A scene resolved against a volume, ready to render frames (tables, prefilter, camera).
#[pyclass(frozen, module = "voxcast._voxcast")]
pub(crate) struct NativeRenderer {
    backend: Backend,
    /// What opening the backend had to say (adapter, techniques the GPU lacks, a fallback).
    notes: Vec<String>,
    /// "cpu" or "gpu:<adapter>".
    describe: String,
}

/// A frame's pixels in the requested layout.
enum Pixels {
    U8(Vec<u8>),
    F32(Vec<f32>),
}

fn convert(image: &Image, kind: &str, background: [f32; 3]) -> PyResult<Pixels> {
    Ok(match kind {
        "rgba8" => Pixels::U8(image.to_rgba8()),
        "over8" => {
            let rgb = image.to_rgb8_over(background);
            let mut out = Vec::with_capacity(image.pixels.len() * 4);
            for p in rgb.chunks_exact(3) {
                out.extend_from_slice(&[p[0], p[1], p[2], 255]);
            }
            Pixels::U8(out)
        }
        "premultiplied32" => Pixels::F32(image.pixels.iter().flat_map(|p| p.to_array()).collect()),
        "straight32" => Pixels::F32(
            image
                .pixels
                .iter()
                .flat_map(|p| {
                    let a = p.w.clamp(0.0, 1.0);
                    let rgb = if a > 0.0 {
                        (p.truncate() / a).clamp(glam::Vec3::ZERO, glam::Vec3::ONE)
                    } else {
                        glam::Vec3::ZERO
                    };
                    [rgb.x, rgb.y, rgb.z, a]
                })
                .collect(),
        ),
        "over32" => Pixels::F32(
            image
                .pixels
                .iter()
                .flat_map(|p| {
                    let t = 1.0 - p.w.clamp(0.0, 1.0);
                    let c = |i: usize| (p[i] + t * background[i]).clamp(0.0, 1.0);
                    [c(0), c(1), c(2), 1.0]
                })
                .collect(),
        ),
        other => {
            return Err(PyValueError::new_err(format!(
                "unknown pixel layout '{other}'"
            )))
        }
    })
}

impl NativeRenderer {
    fn engine(&self) -> EngineRef<'_> {
        match &self.backend {
            Backend::Cpu(r) => EngineRef::Cpu(r),
            Backend::Gpu(m) => EngineRef::Gpu(m),
        }
    }

    /// One frame. On the CPU the frame renders on a scoped thread while this one (with the
    /// GIL released) wakes every [`POLL`] to look at Python's signals — Ctrl-C cancels the
    /// frame at its next tile and raises `KeyboardInterrupt` — and to call `progress(done,
    /// total)` with the tiles finished.
    fn frame(&self, py: Python<'_>, progress: Option<&Py<PyAny>>) -> PyResult<Frame> {
        match self.engine() {
            EngineRef::Gpu(m) => py.detach(|| {
                let mut r = m.lock().map_err(|_| {
                    PyRuntimeError::new_err("the GPU renderer failed in another thread")
                })?;
                r.render()
                    .map_err(|e| PyRuntimeError::new_err(e.to_string()))
            }),
            EngineRef::Cpu(r) => py.detach(|| {
                let cancel = AtomicBool::new(false);
                let done = AtomicUsize::new(0);
                let total = AtomicUsize::new(0);
                let report = |d: usize, t: usize| {
                    done.store(d, Ordering::Relaxed);
                    total.store(t, Ordering::Relaxed);
                };
                let (tx, rx) = mpsc::channel();
                let (cancel_flag, report) = (&cancel, &report);
                std::thread::scope(|scope| {
                    let worker = scope.spawn(move || {
                        let frame = r.render_cancellable(Some(report), cancel_flag);
                        let _ = tx.send(());
                        frame
                    });
                    // Joined, not only waited for: the OS thread is gone when this returns
                    // (the scope alone waits for the closure, not for the thread's exit).
                    let finish = |worker: std::thread::ScopedJoinHandle<'_, Option<Frame>>| {
                        worker
                            .join()
                            .map_err(|_| PyRuntimeError::new_err("the render thread panicked"))
                    };
                    loop {
                        match rx.recv_timeout(POLL) {
                            Ok(()) | Err(mpsc::RecvTimeoutError::Disconnected) => {
                                return finish(worker)?.ok_or_else(|| {
                                    PyRuntimeError::new_err("the render was cancelled")
                                });
                            }
                            Err(mpsc::RecvTimeoutError::Timeout) => {}
                        }
                        let checked = Python::attach(|py| -> PyResult<()> {
                            py.check_signals()?;
                            if let Some(cb) = progress {
                                let t = total.load(Ordering::Relaxed);
                                cb.call1(py, (done.load(Ordering::Relaxed), t))?;
                            }
                            Ok(())
                        });
                        if let Err(e) = checked {
                            // The frame ends at its next tile.
                            cancel.store(true, Ordering::Relaxed);
                            finish(worker)?;
                            return Err(e);
                        }
                    }
                })
            }),
        }
    }

    fn scene(&self) -> voxcast::Scene {
        match self.engine() {
            EngineRef::Cpu(r) => r.scene().clone(),
            EngineRef::Gpu(m) => match m.lock() {
                Ok(g) => g.cpu().scene().clone(),
                Err(p) => p.into_inner().cpu().scene().clone(),
            },
        }
    }
}

enum EngineRef<'a> {
    Cpu(&'a Renderer),
    Gpu(&'a Mutex<Box<GpuRenderer>>),
}

#[pymethods]
impl NativeRenderer {
    /// Resolves the scene (JSON) against the volume on `threads` render threads (0 = all
    /// cores), on the backend the scene names (`render.backend`: cpu, gpu, auto).
    #[new]
    fn new(
        py: Python<'_>,
        scene_json: &str,
        volume: &NativeVolume,
        threads: usize,
    ) -> PyResult<NativeRenderer> {
        let scene = parse_scene(scene_json)?;
        let volume = match volume.volume.labels() {
            // A label file the volume does not carry yet: read it as `voxcast render` does.
            None if scene.labels_path().is_some() => {
                let read = |p: &std::path::Path| {
                    voxcast_io::read(p, &voxcast_io::ReadOptions::default()).map(|f| f.volume)
                };
                let v = (*volume.volume).clone();
                std::sync::Arc::new(py.detach(|| scene.attach_labels(v, &read)).map_err(to_py)?)
            }
            _ => volume.volume.clone(),
        };
        let wants_gpu = scene.render.backend == voxcast::scene::Backend::Gpu;
        let (opened, notes) = py.detach(move || {
            let mut notes = Vec::new();
            let r = AnyRenderer::open(&scene, volume, threads, &mut |n| notes.push(n));
            (r, notes)
        });
        let opened = opened.map_err(|e| match e {
            voxcast_gpu::GpuError::Scene(e) => to_py(e),
            e if wants_gpu => PyRuntimeError::new_err(format!("render.backend gpu: {e}")),
            e => PyRuntimeError::new_err(e.to_string()),
        })?;
        let describe = opened.describe();
        let backend = match opened {
            AnyRenderer::Cpu(r) => Backend::Cpu(r),
            AnyRenderer::Gpu(r) => Backend::Gpu(Mutex::new(r)),
        };
        Ok(NativeRenderer {
            backend,
            notes,
            describe,
        })
    }

    /// Renders one frame with the GIL released; returns ((H, W, 4) array, samples taken).
    /// `kind`: rgba8 | over8 | straight32 | over32 | premultiplied32. `progress(done, total)`
    /// is called about ten times a second while a CPU frame renders.
    #[pyo3(signature = (kind, progress=None))]
    fn render<'py>(
        &self,
        py: Python<'py>,
        kind: &str,
        progress: Option<Py<PyAny>>,
    ) -> PyResult<(Bound<'py, PyAny>, u64)> {
        let background = self.scene().image.background.map(|c| c as f32);
        let frame = self.frame(py, progress.as_ref())?;
        let (w, h) = (frame.image.width as usize, frame.image.height as usize);
        let pixels = py.detach(|| convert(&frame.image, kind, background))?;
        let array = match pixels {
            Pixels::U8(v) => PyArray1::from_vec(py, v).reshape([h, w, 4])?.into_any(),
            Pixels::F32(v) => PyArray1::from_vec(py, v).reshape([h, w, 4])?.into_any(),
        };
        Ok((array, frame.samples))
    }

    /// Renders one frame and writes it as the CLI's `render` does (RGB over the background when
    /// the scene composites, else straight-alpha RGBA). Returns the samples taken.
    #[pyo3(signature = (path, progress=None))]
    fn write_png(
        &self,
        py: Python<'_>,
        path: PathBuf,
        progress: Option<Py<PyAny>>,
    ) -> PyResult<u64> {
        let image = self.scene().image;
        let background = image
            .composite_background
            .then(|| image.background.map(|c| c as f32));
        let frame = self.frame(py, progress.as_ref())?;
        py.detach(|| {
            frame
                .image
                .write_png(&path, background)
                .map(|()| frame.samples)
        })
        .map_err(to_py)
    }

    /// The scene being rendered, as JSON.
    fn scene_json(&self) -> String {
        self.scene().to_json()
    }

    /// What opening the backend had to say (adapter, techniques the GPU lacks, a fallback).
    #[getter]
    fn notes(&self) -> Vec<String> {
        self.notes.clone()
    }

    /// The backend rendering: "cpu" or "gpu:<adapter>".
    #[getter]
    fn backend(&self) -> String {
        self.describe.clone()
    }

    /// Bytes held beyond the volume (prefilter coefficients, tables).
    #[getter]
    fn extra_bytes(&self) -> usize {
        match self.engine() {
            EngineRef::Cpu(r) => r.extra_bytes(),
            EngineRef::Gpu(m) => m.lock().map(|g| g.cpu().extra_bytes()).unwrap_or(0),
        }
    }
}
