//! Errors of the engine: each names what was wrong and where (a scene key, a file, a field).

use std::path::PathBuf;

/// Result with the engine's error.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// An engine error.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A value that is out of range or inconsistent; `key` names it (e.g. `render.step`).
    #[error("{key}: {message}")]
    Invalid {
        /// The scene key or parameter at fault.
        key: String,
        /// What is wrong with it.
        message: String,
    },
    /// A scene file that does not parse or does not fit the schema.
    #[error("scene {path}: {message}")]
    Scene {
        /// The scene file.
        path: PathBuf,
        /// What is wrong, with the key path where known.
        message: String,
    },
    /// An input or output file that cannot be read or written.
    #[error("{path}: {message}")]
    File {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
    /// Reading or writing failed at the operating system.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// A request the engine cannot carry out in this combination.
    #[error("{0}")]
    Unsupported(String),
}

impl Error {
    /// An invalid value at `key`.
    pub fn invalid(key: impl Into<String>, message: impl Into<String>) -> Error {
        Error::Invalid {
            key: key.into(),
            message: message.into(),
        }
    }

    /// A file-level problem.
    pub fn file(path: impl Into<PathBuf>, message: impl Into<String>) -> Error {
        Error::File {
            path: path.into(),
            message: message.into(),
        }
    }

    /// The error with its key placed under `prefix` (`transfer_function.opacity` of
    /// `channels[1]` becomes `channels[1].transfer_function.opacity`); others unchanged.
    pub fn under(self, prefix: &str) -> Error {
        match self {
            Error::Invalid { key, message } => Error::Invalid {
                key: format!("{prefix}.{key}"),
                message,
            },
            other => other,
        }
    }

    /// An OS error on `path`.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Error {
        Error::Io {
            path: path.into(),
            source,
        }
    }
}
