//! `_voxcast.cli_main`: the `voxcast` command line inside the Python package, so installing
//! the wheel also gives the `voxcast` command (`voxcast/_cli.py` is its console script).

use std::ffi::OsString;

use pyo3::prelude::*;

/// Runs the `voxcast` command line on `argv` (the program name first, as `sys.argv`) with the
/// GIL released; returns its exit status. Output goes to the process's own stdout and stderr.
#[pyfunction]
fn cli_main(py: Python<'_>, argv: Vec<OsString>) -> i32 {
    i32::from(py.detach(move || voxcast_cli::run_from_args(argv)))
}

/// Adds this file's functions to the module.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(cli_main, m)?)
}
