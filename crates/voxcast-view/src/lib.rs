//! The voxcast viewer: a local web server that renders a volume progressively on the server
//! (coarse frames while input moves, the lossless full-quality frame once it stops) for one
//! embedded page with a camera, rendering controls, a transfer-function editor, slices and a
//! probe. `voxcast view` starts it.

pub mod assets;
pub mod channels;
mod conversation;
mod embedded;
pub mod engine;
pub mod guard;
pub mod histogram;
mod imported;
pub mod joint_histogram;
pub mod labels;
pub mod outbound;
pub mod progressive;
pub mod protocol;
pub mod server;
mod session;
pub mod slices;
mod worker;

pub use embedded::Session;
pub use engine::BackendChoice;
pub use outbound::Outbound;
pub use protocol::Limits;
pub use server::{Viewer, ViewerConfig};
