//! Fuzzes voxcast-zarr's metadata handling: the input, split at its first NUL byte, is a
//! group's `.zattrs` (the OME-NGFF multiscales) and level 0's `.zarray` (or, starting with
//! `{"zarr_format": 3`, a `zarr.json`). Both are parsed on their own, then written into a
//! store folder that is opened and read (every chunk missing: the fill value) within a small
//! budget. Any panic, abort, hang or runaway allocation is a bug; a clean error is expected.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let split = data.iter().position(|&b| b == 0).unwrap_or(data.len());
    let (attrs, array) = (&data[..split], data.get(split + 1..).unwrap_or(&[]));
    let _ = voxcast_zarr::parse_metadata(attrs, array);
    let dir = std::env::var_os("VOXCAST_FUZZ_DIR")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(std::env::temp_dir)
        .join(format!("voxcast-fuzz-{}-zarr", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    if std::fs::create_dir_all(dir.join("0")).is_err() {
        return;
    }
    let v3 = array.starts_with(br#"{"zarr_format": 3"#);
    let ok = if v3 {
        let group = format!(
            r#"{{"zarr_format": 3, "node_type": "group", "attributes": {}}}"#,
            std::str::from_utf8(attrs).unwrap_or("{}")
        );
        std::fs::write(dir.join("zarr.json"), group).is_ok()
            && std::fs::write(dir.join("0/zarr.json"), array).is_ok()
    } else {
        std::fs::write(dir.join(".zgroup"), br#"{"zarr_format": 2}"#).is_ok()
            && std::fs::write(dir.join(".zattrs"), attrs).is_ok()
            && std::fs::write(dir.join("0/.zarray"), array).is_ok()
    };
    if ok {
        if let Ok(store) = voxcast_zarr::Store::open(&dir) {
            let _ = store.read_level(0, 1 << 20);
        }
    }
});
