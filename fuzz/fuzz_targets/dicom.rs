//! Fuzzes the Dicom reader: the input is written to a file and read back; any panic,
//! abort or runaway allocation is a bug (a clean error is the expected outcome).
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(init: {
    // voxcast catches panics inside the third-party DICOM decoders and reports them as errors;
    // libfuzzer-sys's hook would abort on them before they are caught, so restore the default
    // hook (a panic that escapes voxcast still aborts the run as a crash).
    let _ = std::panic::take_hook();
}, |data: &[u8]| {
    let dir = std::env::var_os("VOXCAST_FUZZ_DIR").map(std::path::PathBuf::from).unwrap_or_else(std::env::temp_dir);
    let path = dir.join(format!("voxcast-fuzz-{}-dicom.dcm", std::process::id()));
    if std::fs::write(&path, data).is_ok() {
        let _ = voxcast_io::read_as(&path, voxcast_io::Format::Dicom, &voxcast_io::ReadOptions::default());
    }
});
