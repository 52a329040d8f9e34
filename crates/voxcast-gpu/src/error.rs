//! Errors of the GPU path: each says what failed on which adapter, never a device-lost panic.

/// A GPU path failure.
#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    /// No adapter (or none of the requested kind) was found.
    #[error("no GPU adapter found{0}")]
    NoAdapter(String),
    /// The adapter refused the device (features or limits).
    #[error("cannot open the GPU device on {adapter}: {message}")]
    Device {
        /// The adapter's name.
        adapter: String,
        /// What wgpu said.
        message: String,
    },
    /// The volume or image does not fit the adapter's limits or memory.
    #[error("{0}")]
    Limit(String),
    /// A validation, out-of-memory or device-lost error during rendering.
    #[error("GPU error on {adapter}: {message}")]
    Render {
        /// The adapter's name.
        adapter: String,
        /// What wgpu said.
        message: String,
    },
    /// A CPU frame of [`crate::AnyRenderer`] could not be made (a bricked volume's budget, an
    /// unreadable brick): the engine's message.
    #[error("{0}")]
    Frame(String),
    /// The scene could not be resolved (the engine's own error).
    #[error(transparent)]
    Scene(#[from] voxcast::Error),
}

/// Results of the GPU path.
pub type Result<T> = std::result::Result<T, GpuError>;
