//! Material classification for partial voluming (the paper's §2.3): the materials of a volume
//! fitted from its histogram with pure-material and two-material-mixture basis functions
//! [Laidlaw, Fleischer & Barr 1998], then each voxel's fractions of them.
//!
//! [`model`] fits the histogram; [`fractions`] gives each voxel its fractions; [`phantom`]
//! builds volumes whose fractions are known, to measure both; [`plot`] draws the fitted model
//! over the histogram; [`transfer`] turns a per-material colour and opacity into the transfer
//! function of the fraction-weighted mix.

pub mod fractions;
pub mod model;
pub mod normal;
pub mod phantom;
pub mod plot;
pub mod transfer;

pub use fractions::{classify, labels, Method};
pub use model::{Basis, Init, Material, MaterialModel, ValueBins};
pub use transfer::{MaterialStyle, MaterialsSpec};

#[cfg(test)]
mod tests;
