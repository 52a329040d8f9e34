//! Headerless raw voxels: dims, type, byte order and header offset from [`crate::RawOptions`],
//! spacing and origin from [`ReadOptions`]. x varies fastest, then y, then z.

use std::path::Path;

use voxcast::{Error, Result};

use crate::decode::{self, Codec, Payload, Scalar};
use crate::{Loaded, ReadOptions};

/// Reads a raw file as `opts.raw` describes it.
pub fn read(path: &Path, opts: &ReadOptions) -> Result<Loaded> {
    let r = opts.raw.as_ref().ok_or_else(|| {
        Error::file(
            path,
            "raw: dims, type and endian must be given for a raw file",
        )
    })?;
    let count = decode::voxel_count(&r.dims, path, "raw dims")?;
    let sc = Scalar::from_voxel(r.voxel_type);
    let p = Payload {
        path,
        offset: r.header_offset,
        codec: Codec::Raw,
        scalar: sc,
        endian: r.endian,
        count,
        field: "raw dims",
        mmap: opts.memory_map,
    };
    let mut warnings = Vec::new();
    let need = decode::payload_bytes(&p)?;
    let have = decode::check_fits(&p, need)?;
    if have > need as u64 {
        warnings.push(format!(
            "{} bytes after the voxels are ignored",
            have - need as u64
        ));
    }
    let data = decode::load_data(&p, &mut warnings)?;
    let grid = crate::geom::plain_grid(
        r.dims,
        opts.spacing.unwrap_or([1.0; 3]),
        opts.origin.unwrap_or([0.0; 3]),
        path,
        "spacing",
    )?;
    Ok(Loaded::plain(
        crate::make_volume(grid, data, path)?,
        false,
        sc.name(),
        warnings,
    ))
}
