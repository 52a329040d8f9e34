//! DICOM series (placeholder; see below).

use std::path::Path;

use voxcast::{Error, Result};

use crate::{Loaded, ReadOptions};

/// Reads a DICOM series.
pub fn read(path: &Path, _opts: &ReadOptions) -> Result<Loaded> {
    Err(Error::file(path, "DICOM: not yet"))
}
