//! `skyrelay._native`: the Rust core of the `skyrelay` Python package
//! (docs/python.md). The Python modules around it (`python/skyrelay/`)
//! add the Gymnasium and PettingZoo classes and the sweep.
//!
//! - [`scenario`]: `Scenario` (load, parse, write back, dotted overrides,
//!   pickling as TOML text) and `generate`.
//! - [`run`]: `run(scenario, router)` to numpy arrays, with built-in
//!   routers or a Python callable, and `Run.write(dir)`.
//! - [`env`]: the stepping cores of the Gymnasium environments, one
//!   environment or a batch stepped in parallel with the GIL released.
//! - [`sweep`]: many runs' summaries in parallel.
//!
//! Every failure reaches Python as an exception with a message (ValueError
//! for bad input, RuntimeError for a run that failed); nothing panics
//! across the boundary.

mod env;
mod router;
mod run;
mod scenario;
mod sweep;

use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;

/// A bad-input error for Python.
pub(crate) fn value_error(message: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(message.to_string())
}

/// A runtime failure for Python.
pub(crate) fn runtime_error(message: impl std::fmt::Display) -> PyErr {
    PyRuntimeError::new_err(message.to_string())
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<scenario::PyScenario>()?;
    m.add_class::<run::PyRun>()?;
    m.add_class::<env::EnvCore>()?;
    m.add_class::<env::VecEnvCore>()?;
    m.add_function(wrap_pyfunction!(scenario::generate, m)?)?;
    m.add_function(wrap_pyfunction!(run::run, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::run_cells, m)?)?;
    m.add("OBS_PER_SENSOR", env::OBS_PER_SENSOR)?;
    m.add("OBS_ROUTER", env::OBS_ROUTER)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
