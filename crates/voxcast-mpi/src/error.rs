//! What can go wrong in a distributed frame.

/// A distributed frame's error.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The engine refused something (a scene key, a volume, a portion).
    #[error(transparent)]
    Engine(#[from] voxcast::Error),
    /// Another rank failed; its message.
    #[error("rank {rank} of {size}: {message}")]
    Rank {
        /// The rank that failed.
        rank: usize,
        /// How many ranks there are.
        size: usize,
        /// Its error.
        message: String,
    },
    /// The transport failed or timed out.
    #[error("{0}")]
    Transport(String),
    /// The job cannot be split as asked.
    #[error("{0}")]
    Decomposition(String),
}

/// Results of this crate.
pub type Result<T> = std::result::Result<T, Error>;
