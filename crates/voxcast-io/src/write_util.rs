//! Atomic output files and the guard against overwriting inputs.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use voxcast::{Error, Result};

/// Refuses `path` when it is (after resolving links and `..`) one of `inputs`.
pub(crate) fn refuse_inputs(path: &Path, inputs: &[PathBuf]) -> Result<()> {
    let Ok(target) = std::fs::canonicalize(path) else {
        return Ok(());
    }; // does not exist yet
    for i in inputs {
        if std::fs::canonicalize(i).is_ok_and(|c| c == target) {
            return Err(Error::file(
                path,
                "refusing to overwrite an input file; choose another output path",
            ));
        }
    }
    Ok(())
}

static COUNTER: AtomicUsize = AtomicUsize::new(0);

/// Writes through `f` into a temporary file beside `path`, then renames it into place, so a
/// reader never sees a half-written file and a failed write leaves the old file untouched.
pub(crate) fn atomic(path: &Path, f: impl FnOnce(&mut dyn Write) -> Result<()>) -> Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let name = path
        .file_name()
        .ok_or_else(|| Error::file(path, "not a file name"))?;
    let tmp = dir.join(format!(
        ".{}.tmp-{}-{}",
        name.to_string_lossy(),
        std::process::id(),
        COUNTER.fetch_add(1, Ordering::Relaxed)
    ));
    let result = (|| {
        let file = std::fs::File::create(&tmp).map_err(|e| Error::io(&tmp, e))?;
        let mut w = std::io::BufWriter::with_capacity(1 << 20, file);
        f(&mut w)?;
        let file = w
            .into_inner()
            .map_err(|e| Error::io(&tmp, e.into_error()))?;
        file.sync_all().map_err(|e| Error::io(&tmp, e))?;
        std::fs::rename(&tmp, path).map_err(|e| Error::io(path, e))
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Maps an I/O error while writing to an error naming the output.
pub(crate) fn werr(e: std::io::Error) -> Error {
    Error::Unsupported(format!("writing: {e}"))
}

/// The voxels of a volume as little-endian bytes (copied only on big-endian machines).
pub(crate) fn le_bytes(v: &voxcast::Volume) -> std::borrow::Cow<'_, [u8]> {
    use voxcast::VoxelData as D;
    let d = v.data();
    let bytes: &[u8] = match d {
        D::U8(x) => x.as_slice(),
        D::I8(x) => bytemuck::cast_slice(x.as_slice()),
        D::U16(x) => bytemuck::cast_slice(x.as_slice()),
        D::I16(x) => bytemuck::cast_slice(x.as_slice()),
        D::U32(x) => bytemuck::cast_slice(x.as_slice()),
        D::I32(x) => bytemuck::cast_slice(x.as_slice()),
        D::F32(x) => bytemuck::cast_slice(x.as_slice()),
        D::F64(x) => bytemuck::cast_slice(x.as_slice()),
    };
    if cfg!(target_endian = "little") {
        return std::borrow::Cow::Borrowed(bytes);
    }
    let size = d.voxel_type().size();
    let mut out = bytes.to_vec();
    out.chunks_exact_mut(size).for_each(|c| c.reverse());
    std::borrow::Cow::Owned(out)
}
