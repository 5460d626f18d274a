//! Many runs' summaries at once, in parallel with the GIL released: the
//! local backend of `skyrelay.sweep` (python/skyrelay/sweep.py), which
//! builds the cells (scenario x router x parameter point x seed).

use crate::router::builtin;
use crate::scenario::PyScenario;
use crate::{runtime_error, value_error};
use pyo3::prelude::*;
use rayon::prelude::*;
use skyrelay::Simulation;

/// Runs each `(scenario, router)` cell (a built-in router name) and
/// returns each summary as JSON text, in cell order; `threads` (default:
/// every core) bounds the parallelism.
#[pyfunction]
#[pyo3(signature = (cells, threads = None))]
pub fn run_cells(
    py: Python<'_>,
    cells: Vec<(PyRef<'_, PyScenario>, String)>,
    threads: Option<usize>,
) -> PyResult<Vec<String>> {
    // Router names are checked before any work.
    let specs = cells.iter().map(|(s, r)| builtin(r, &s.inner)).collect::<PyResult<Vec<_>>>()?;
    let cells: Vec<(skyrelay::Scenario, String)> = cells.iter().map(|(s, r)| (s.inner.clone(), r.clone())).collect();
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads.unwrap_or(0)).build().map_err(runtime_error)?;
    let results: Vec<Result<String, String>> = py.detach(|| {
        pool.install(|| {
            cells
                .par_iter()
                .zip(&specs)
                .map(|((scenario, router), spec)| {
                    let s = scenario;
                    let sim = Simulation::builder(s).router(spec.build(s.seed)).build();
                    let (summary, _) = sim.summarize().map_err(|e| format!("{} with {router}: {e}", s.name))?;
                    serde_json::to_string(&summary).map_err(|e| e.to_string())
                })
                .collect()
        })
    });
    results.into_iter().map(|r| r.map_err(value_error)).collect()
}
