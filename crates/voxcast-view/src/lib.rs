//! The voxcast viewer: a local web server that renders a volume progressively on the server
//! (coarse frames while input moves, the lossless full-quality frame once it stops) for one
//! embedded page with a camera, rendering controls, a transfer-function editor, slices and a
//! probe. `voxcast view` starts it.

pub mod assets;
pub mod engine;
pub mod guard;
pub mod histogram;
mod imported;
pub mod joint_histogram;
pub mod labels;
pub mod progressive;
pub mod protocol;
pub mod server;
mod session;
pub mod slices;

pub use engine::BackendChoice;
pub use protocol::Limits;
pub use server::{Viewer, ViewerConfig};
