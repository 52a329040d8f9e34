//! 12-bit lossy JPEG (JPEG Extended, process 4: DICOM 1.2.840.10008.1.2.4.51) through
//! libjpeg-turbo 3, built from the source bundled in `turbojpeg-sys` (CMake and a C
//! compiler). jpeg-decoder and zune-jpeg, the pure-Rust decoders, decode 8-bit DCT JPEG only
//! (jpeg-decoder answers "unsupported sample precision 12", which dicom-rs reports as "JPEG
//! decoder failure"). Feature `jpeg12` of `voxcast-io` (default); without it such frames are
//! refused with a message saying so.

/// Decodes one 12-bit greyscale JPEG frame `b` of `cols`×`rows` into `dst` (little-endian
/// 16-bit samples). The caller has checked the frame header against Rows/Columns.
#[cfg(feature = "jpeg12")]
pub(crate) fn decode(b: &[u8], cols: usize, rows: usize, dst: &mut [u8]) -> Result<(), String> {
    use std::ffi::{c_int, CStr};
    use turbojpeg_sys as tj;

    if dst.len() != cols * rows * 2 {
        return Err(format!(
            "{} bytes for a 12-bit frame of {cols}×{rows}",
            dst.len()
        ));
    }
    struct Handle(tj::tjhandle);
    impl Drop for Handle {
        fn drop(&mut self) {
            // SAFETY: a handle from tj3Init, destroyed once
            unsafe { tj::tj3Destroy(self.0) }
        }
    }
    // SAFETY: plain FFI calls on a handle owned here, with the lengths of live buffers
    unsafe {
        let h = tj::tj3Init(tj::TJINIT_TJINIT_DECOMPRESS as c_int);
        if h.is_null() {
            return Err("libjpeg-turbo: cannot start a decompressor".into());
        }
        let h = Handle(h);
        let fail = |h: &Handle| {
            let s = tj::tj3GetErrorStr(h.0);
            let m = if s.is_null() {
                "unknown error".to_string()
            } else {
                CStr::from_ptr(s).to_string_lossy().into_owned()
            };
            format!("JPEG (libjpeg-turbo): {m}")
        };
        // bound the work a hostile progressive stream can ask for, and the memory
        tj::tj3Set(h.0, tj::TJPARAM_TJPARAM_SCANLIMIT as c_int, 500);
        let mb = (cols * rows * 8 >> 20) as c_int + 64;
        tj::tj3Set(h.0, tj::TJPARAM_TJPARAM_MAXMEMORY as c_int, mb);
        if tj::tj3DecompressHeader(h.0, b.as_ptr(), b.len() as _) != 0 {
            return Err(fail(&h));
        }
        let (w, ht, prec) = (
            tj::tj3Get(h.0, tj::TJPARAM_TJPARAM_JPEGWIDTH as c_int),
            tj::tj3Get(h.0, tj::TJPARAM_TJPARAM_JPEGHEIGHT as c_int),
            tj::tj3Get(h.0, tj::TJPARAM_TJPARAM_PRECISION as c_int),
        );
        if (w as usize, ht as usize, prec) != (cols, rows, 12) {
            return Err(format!(
                "JPEG: the frame says {w}×{ht} at {prec} bits; {cols}×{rows} at 12 expected"
            ));
        }
        let mut out = vec![0i16; cols * rows];
        if tj::tj3Decompress12(
            h.0,
            b.as_ptr(),
            b.len() as _,
            out.as_mut_ptr(),
            cols as c_int,
            tj::TJPF_TJPF_GRAY as c_int,
        ) != 0
        {
            return Err(fail(&h));
        }
        for (d, v) in dst.chunks_exact_mut(2).zip(&out) {
            d.copy_from_slice(&(*v as u16).to_le_bytes());
        }
    }
    Ok(())
}

/// Without the `jpeg12` feature: a clear refusal.
#[cfg(not(feature = "jpeg12"))]
pub(crate) fn decode(_: &[u8], _: usize, _: usize, _: &mut [u8]) -> Result<(), String> {
    Err("12-bit lossy JPEG, and this build of voxcast-io has no decoder for it (its `jpeg12` feature, libjpeg-turbo, needs CMake and a C compiler); convert the series, e.g. with gdcmconv --raw".into())
}
