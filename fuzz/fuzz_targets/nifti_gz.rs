//! Fuzzes the Nifti1 reader: the input is written to a file and read back; any panic,
//! abort or runaway allocation is a bug (a clean error is the expected outcome).
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let dir = std::env::var_os("VOXCAST_FUZZ_DIR").map(std::path::PathBuf::from).unwrap_or_else(std::env::temp_dir);
    let path = dir.join(format!("voxcast-fuzz-{}-nifti_gz.nii.gz", std::process::id()));
    if std::fs::write(&path, data).is_ok() {
        let _ = voxcast_io::read_as(&path, voxcast_io::Format::Nifti1, &voxcast_io::ReadOptions::default());
    }
});
