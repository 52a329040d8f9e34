//! The adapter and device: found once, shared by every renderer made on it.

use std::sync::Arc;

use crate::error::{GpuError, Result};

/// Which adapters a context may open.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum AdapterChoice {
    /// Any adapter, software rasterizers (Mesa llvmpipe) included: what `--backend gpu` asks.
    #[default]
    Any,
    /// Hardware adapters only: what `--backend auto` asks (a software Vulkan driver is no
    /// faster than the CPU path, so `auto` falls back to the CPU rather than use one).
    Hardware,
}

/// How to open the GPU.
#[derive(Clone, Copy, Debug, Default)]
pub struct GpuOptions {
    /// Which adapters qualify.
    pub adapter: AdapterChoice,
    /// Caps the 3D texture edge below the adapter's own limit (to test the bricked path).
    pub max_texture_size: Option<u32>,
    /// Filters in the shader from eight texel loads even where the hardware could (the path
    /// adapters without FLOAT32_FILTERABLE take; also a way to test it anywhere).
    pub manual_filtering: bool,
}

/// An open device and what it can do.
pub struct GpuContext {
    pub(crate) device: wgpu::Device,
    pub(crate) queue: wgpu::Queue,
    pub(crate) info: wgpu::AdapterInfo,
    pub(crate) features: wgpu::Features,
    pub(crate) limits: wgpu::Limits,
    pub(crate) max_texture_size: u32,
    pub(crate) manual_filtering: bool,
    lost: Arc<std::sync::Mutex<Option<String>>>,
}

impl GpuContext {
    /// Finds an adapter (the `WGPU_BACKEND` / `WGPU_ADAPTER_NAME` environment variables pick
    /// one, as everywhere in wgpu) and opens a device with its own limits.
    pub fn new(options: &GpuOptions) -> Result<GpuContext> {
        let instance =
            wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
        let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            force_fallback_adapter: false,
            compatible_surface: None,
            apply_limit_buckets: false,
        }))
        .map_err(|e| GpuError::NoAdapter(format!(": {e}")))?;
        let info = adapter.get_info();
        if options.adapter == AdapterChoice::Hardware && info.device_type == wgpu::DeviceType::Cpu {
            return Err(GpuError::NoAdapter(format!(
                " (only the software adapter '{}', which is no faster than the CPU path)",
                info.name
            )));
        }
        let wanted = wgpu::Features::FLOAT32_FILTERABLE | wgpu::Features::TEXTURE_FORMAT_16BIT_NORM;
        let features = adapter.features() & wanted;
        // The adapter's own limits, not the downlevel defaults (those cap 3D textures at 256).
        let limits = adapter.limits();
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("voxcast"),
            required_features: features,
            required_limits: limits.clone(),
            experimental_features: wgpu::ExperimentalFeatures::disabled(),
            memory_hints: wgpu::MemoryHints::Performance,
            trace: wgpu::Trace::Off,
        }))
        .map_err(|e| GpuError::Device {
            adapter: info.name.clone(),
            message: e.to_string(),
        })?;
        let lost = Arc::new(std::sync::Mutex::new(None));
        let flag = lost.clone();
        device.set_device_lost_callback(move |reason, message| {
            if let Ok(mut l) = flag.lock() {
                *l = Some(format!("device lost ({reason:?}): {message}"));
            }
        });
        // wgpu panics on an error no scope catches; keep it for the next check instead, so a
        // device problem is an error message, never a crash.
        let uncaptured = lost.clone();
        device.on_uncaptured_error(Arc::new(move |e: wgpu::Error| {
            if let Ok(mut l) = uncaptured.lock() {
                l.get_or_insert_with(|| e.to_string());
            }
        }));
        let max_texture_size = options
            .max_texture_size
            .map_or(limits.max_texture_dimension_3d, |m| {
                m.min(limits.max_texture_dimension_3d)
            });
        Ok(GpuContext {
            device,
            queue,
            info,
            features,
            limits,
            max_texture_size,
            manual_filtering: options.manual_filtering,
            lost,
        })
    }

    /// The adapter's name and backend, e.g. "llvmpipe (LLVM 15.0.6, 256 bits) (Vulkan)".
    pub fn adapter_name(&self) -> String {
        format!("{} ({:?})", self.info.name, self.info.backend)
    }

    /// Whether the adapter is a software rasterizer.
    pub fn is_software(&self) -> bool {
        self.info.device_type == wgpu::DeviceType::Cpu
    }

    /// The 3D texture edge the renderer works within (the adapter's, or the cap).
    pub fn max_texture_size(&self) -> u32 {
        self.max_texture_size
    }

    /// Whether 32-bit float textures can be filtered in hardware.
    pub fn float_filterable(&self) -> bool {
        self.features.contains(wgpu::Features::FLOAT32_FILTERABLE)
    }

    /// Whether 16-bit normalized textures exist here (16-bit data then takes 2 bytes a voxel).
    pub fn norm16(&self) -> bool {
        self.features
            .contains(wgpu::Features::TEXTURE_FORMAT_16BIT_NORM)
    }

    /// The device-lost message once the device is gone, or the first error no scope caught.
    pub(crate) fn lost(&self) -> Option<String> {
        self.lost.lock().ok().and_then(|l| l.clone())
    }

    /// Turns an error scope's result into a clear error.
    pub(crate) fn check(&self, error: Option<wgpu::Error>, doing: &str) -> Result<()> {
        if let Some(lost) = self.lost() {
            return Err(GpuError::Render {
                adapter: self.info.name.clone(),
                message: format!("{doing}: {lost}"),
            });
        }
        match error {
            None => Ok(()),
            Some(wgpu::Error::OutOfMemory { .. }) => Err(GpuError::Limit(format!(
                "{doing}: the GPU '{}' is out of memory",
                self.info.name
            ))),
            Some(e) => Err(GpuError::Render {
                adapter: self.info.name.clone(),
                message: format!("{doing}: {e}"),
            }),
        }
    }
}
