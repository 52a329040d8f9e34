//! Sort-last distributed rendering: a volume split into one box per rank (a k-d tree balanced
//! by how much of each brick the transfer function shows), each rank rendering its box as a
//! [`voxcast::portion::Portion`] of the whole (the whole's rays, lattice and classification),
//! and the partial images composited in visibility order by radix-k (binary swap and direct
//! send are its two extremes), over MPI (feature `mpi`) or, for tests, threads in one process.
//!
//! The pipeline: [`decompose`] (which rank owns which box) → [`frame`] (each rank loads and
//! renders its box) → [`radix_k`] (compositing) over a [`comm::Comm`].

pub mod comm;
pub mod decompose;
pub mod error;
pub mod frame;
#[cfg(feature = "mpi")]
pub mod mpi_comm;
pub mod radix_k;
pub mod watchdog;

pub use comm::{Comm, LocalComm};
pub use decompose::{BrickWeights, Decomposition, Schedule};
pub use error::{Error, Result};
pub use frame::{render, Source, Stats};
