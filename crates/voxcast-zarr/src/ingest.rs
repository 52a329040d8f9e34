//! Converting an in-memory (or memory-mapped) volume into an OME-Zarr store: level 0 one
//! z-row of chunks at a time, the chunks of a row encoded in parallel, then the pyramid.
//! A memory-mapped input (raw, NRRD raw, uncompressed NIfTI, `.npy`: voxcast-io maps them)
//! is handed back to the kernel row by row, so a volume larger than RAM streams through.

use std::path::{Path, PathBuf};

use rayon::prelude::*;
use voxcast::{with_voxels, Result, Volume};

use crate::read::StoreVoxel;
use crate::write::{StoreWriter, WriteOptions};

/// What [`write_volume`] wrote.
#[derive(Clone, Debug)]
pub struct Written {
    /// The store.
    pub path: PathBuf,
    /// The levels written.
    pub levels: usize,
    /// Level 0's chunks stored (chunks of only the fill value are left out).
    pub stored: usize,
    /// Level 0's chunks in all.
    pub chunks: usize,
}

/// Writes `volume` as the OME-Zarr store `out` (level 0 plus its pyramid), keeping its type,
/// spacing and origin (the direction is not kept: NGFF has no rotation).
pub fn write_volume(volume: &Volume, out: &Path, opts: WriteOptions) -> Result<Written> {
    let g = volume.grid();
    let dims = g.dims.map(|d| d as u64);
    let mut writer = StoreWriter::create(
        out,
        dims,
        volume.data().voxel_type(),
        g.spacing,
        g.origin,
        opts,
    )?;
    let all = writer.chunks(0);
    let rows = writer.levels()[0].chunk_grid();
    let per_row = (rows[0] * rows[1]) as usize;
    let chunk_z = writer.levels()[0].chunk[2] as usize;
    let plane = g.dims[0] * g.dims[1];
    let mut stored = 0;
    with_voxels!(volume.data(), |v| {
        for (row, chunks) in all.chunks(per_row).enumerate() {
            let ranges = write_row(&writer, chunks, v, g.dims)?;
            for (c, r) in ranges {
                stored += usize::from(!(r[0] == 0.0 && r[1] == 0.0));
                writer.record(c, r);
            }
            let z0 = row * chunk_z;
            let z1 = ((row + 1) * chunk_z).min(g.dims[2]);
            page_out(&v[z0 * plane..z1 * plane]);
        }
    });
    let levels = writer.levels().len();
    let path = writer.finish()?;
    Ok(Written {
        path,
        levels,
        stored,
        chunks: all.len(),
    })
}

/// Writes one z-row of level-0 chunks from the voxels `v` (x fastest) in parallel.
fn write_row<T: StoreVoxel>(
    writer: &StoreWriter,
    chunks: &[[u64; 3]],
    v: &[T],
    dims: [usize; 3],
) -> Result<Vec<([u64; 3], [f64; 2])>> {
    chunks
        .par_iter()
        .map(|&c| {
            let r = writer.write_chunk::<T>(c, |lo, hi, out| {
                let w = [0, 1, 2].map(|a| (hi[a] - lo[a]) as usize);
                for z in 0..w[2] {
                    for y in 0..w[1] {
                        let src = lo[0] as usize
                            + dims[0] * (lo[1] as usize + y + dims[1] * (lo[2] as usize + z));
                        out[(z * w[1] + y) * w[0]..][..w[0]].copy_from_slice(&v[src..src + w[0]]);
                    }
                }
                Ok(())
            })?;
            Ok((c, r))
        })
        .collect()
}

/// Tells the kernel the pages of `v` are not needed soon (MADV_PAGEOUT: a mapped file's pages
/// are dropped and read again if touched; anonymous memory without swap stays). Contents
/// never change, so this is safe on any memory.
fn page_out<T>(v: &[T]) {
    #[cfg(target_os = "linux")]
    {
        let page = 4096usize;
        let start = v.as_ptr() as usize;
        let end = start + std::mem::size_of_val(v);
        let a = start.div_ceil(page) * page;
        let b = end / page * page;
        if b > a {
            // SAFETY: [a, b) lies inside `v`'s memory; MADV_PAGEOUT only moves pages out (it
            // never changes what reading them gives), and its failure is harmless.
            unsafe {
                libc::madvise(a as *mut libc::c_void, b - a, libc::MADV_PAGEOUT);
            }
        }
    }
    #[cfg(not(target_os = "linux"))]
    let _ = v;
}
