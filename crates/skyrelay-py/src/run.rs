//! `skyrelay.run`: one simulation to numpy arrays, the same numbers as
//! the CLI's `trajectory.csv` bit for bit, and `Run.write(dir)` for a run
//! directory that `skyrelay plot` and `view` draw.

use crate::router::{PythonRouter, builtin};
use crate::scenario::PyScenario;
use crate::{runtime_error, value_error};
use numpy::{PyArray1, PyArray2, PyArray3, PyArrayMethods};
use pyo3::prelude::*;
use skyrelay::integrate::Method;
use skyrelay::metrics::{Summary, SummaryRecorder};
use skyrelay::output::{self, RunOptions};
use skyrelay::record::MemoryRecorder;
use skyrelay::router::RouterController;
use skyrelay::{Scenario, Simulation};
use std::any::Any;
use std::path::PathBuf;
use std::time::Instant;

/// How the router of a run is flown.
enum Flown {
    /// The scenario's own controller.
    Own,
    /// A built-in router by name.
    Named(String),
    /// A Python router.
    Python(Py<PyAny>),
}

/// The scenario with an integrator override (`"exact"`, `"rk4"`,
/// `"dopri5"`).
fn with_integrator(scenario: &Scenario, integrator: Option<&str>) -> PyResult<Scenario> {
    let mut s = scenario.clone();
    if let Some(name) = integrator {
        s.integrator.method = match name {
            "exact" => Method::Exact,
            "rk4" => Method::Rk4,
            "dopri5" => Method::Dopri5,
            other => {
                return Err(value_error(format!("integrator {other:?}, expected \"exact\", \"rk4\" or \"dopri5\"")));
            }
        };
    }
    Ok(s)
}

/// A simulation of `scenario` flown as `flown`; the Python router, if any,
/// is returned separately to read its error back.
fn simulation(py: Python<'_>, scenario: &Scenario, flown: &Flown) -> PyResult<Simulation> {
    Ok(match flown {
        Flown::Own => Simulation::new(scenario),
        Flown::Named(name) => {
            let spec = builtin(name, scenario)?;
            Simulation::builder(scenario).router(spec.build(scenario.seed)).build()
        }
        Flown::Python(obj) => Simulation::builder(scenario).router(Box::new(PythonRouter::new(obj.bind(py))?)).build(),
    })
}

/// The Python router's exception, if the run stopped because of it.
fn python_error(controllers: &mut [Box<dyn RouterController>]) -> Option<PyErr> {
    controllers.iter_mut().find_map(|c| {
        let any: &mut dyn Any = c.as_mut();
        any.downcast_mut::<PythonRouter>().and_then(|p| p.error.take())
    })
}

/// A run kept in memory.
#[pyclass(name = "Run", module = "skyrelay", frozen)]
pub struct PyRun {
    scenario: Scenario,
    flown: Flown,
    rec: MemoryRecorder,
    summary: Summary,
}

/// Runs `scenario` to the end. `router`: `None` (the scenario's own), a
/// built-in name (`"potential"`, `"centroid"`, `"lspi"`, `"lspi:PATH"`,
/// ...), or a callable / object with `control(obs)` (docs/python.md);
/// `integrator`: `"exact"`, `"rk4"` or `"dopri5"` instead of the file's.
/// The GIL is released while Rust simulates (a Python router takes it
/// back for each of its calls).
#[pyfunction]
#[pyo3(signature = (scenario, router = None, integrator = None))]
pub fn run(
    py: Python<'_>,
    scenario: &PyScenario,
    router: Option<&Bound<'_, PyAny>>,
    integrator: Option<&str>,
) -> PyResult<PyRun> {
    let scenario = with_integrator(&scenario.inner, integrator)?;
    let flown = match router {
        None => Flown::Own,
        Some(r) if r.is_instance_of::<pyo3::types::PyString>() => Flown::Named(r.extract()?),
        Some(r) => Flown::Python(r.clone().unbind()),
    };
    let sim = simulation(py, &scenario, &flown)?;
    let rows = scenario.steps().saturating_add(1).min(1 << 20);
    let started = Instant::now();
    let flying = scenario.clone();
    let (result, rec, summary, mut controllers) = py.detach(move || {
        let (mut sim, scenario) = (sim, flying);
        let mut rec = (
            MemoryRecorder::with_capacity(rows, scenario.sensor_starts.len()),
            SummaryRecorder::for_scenario(&scenario),
        );
        let result = sim.run(&mut rec);
        let summary = rec.1.finish(started.elapsed().as_secs_f64());
        (result, rec.0, summary, sim.into_controllers())
    });
    if let Some(e) = python_error(&mut controllers) {
        return Err(e);
    }
    result.map_err(runtime_error)?;
    let summary = skyrelay::sim::finite_summary(summary).map_err(runtime_error)?;
    Ok(PyRun { scenario, flown, rec, summary })
}

#[pymethods]
impl PyRun {
    /// `t_k` (s), shape (N + 1,).
    #[getter]
    fn t<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_iter(py, self.rec.rows.iter().map(|r| r.t))
    }

    /// Each row's sensors: x, y (m), theta (rad), v (m/s), a (m/s^2),
    /// omega (rad/s); shape (N + 1, L, 6).
    #[getter]
    fn sensors<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray3<f64>>> {
        let (n, l) = (self.rec.rows.len(), self.rec.sensors_per_row);
        let flat: Vec<f64> = self.rec.sensors.iter().flat_map(|s| [s.x, s.y, s.theta, s.v, s.a, s.omega]).collect();
        PyArray1::from_vec(py, flat).reshape([n, l, 6])
    }

    /// Each row's routers: position (m), velocity (m/s), control (m/s^2);
    /// shape (N + 1, K, 9).
    #[getter]
    fn routers<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray3<f64>>> {
        let (n, k) = (self.rec.rows.len(), self.rec.routers_per_row);
        let flat: Vec<f64> = self
            .rec
            .routers
            .iter()
            .flat_map(|r| r.position.to_array().into_iter().chain(r.velocity.to_array()).chain(r.input.to_array()))
            .collect();
        PyArray1::from_vec(py, flat).reshape([n, k, 9])
    }

    /// Whether each sensor is covered (Def. 3.2), shape (N + 1, L).
    #[getter]
    fn covered<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<bool>>> {
        let (n, l) = (self.rec.rows.len(), self.rec.sensors_per_row);
        PyArray1::from_iter(py, self.rec.sensors.iter().map(|s| s.covered)).reshape([n, l])
    }

    /// Whether the network is connected (Def. 3.3), shape (N + 1,).
    #[getter]
    fn connected<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<bool>> {
        PyArray1::from_iter(py, self.rec.rows.iter().map(|r| r.connected))
    }

    /// `Upsilon_k` (eq. 18), shape (N + 1,).
    #[getter]
    fn reward<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_iter(py, self.rec.rows.iter().map(|r| r.reward))
    }

    /// The run's `summary.json`, as a dict.
    #[getter]
    fn summary<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let text = serde_json::to_string(&self.summary).map_err(runtime_error)?;
        py.import("json")?.call_method1("loads", (text,))
    }

    /// Writes a run directory (trajectory.csv, events.jsonl, scene.json,
    /// summary.json) by flying the run again, which is deterministic; a
    /// Python router is called again, and a run that differs from this one
    /// (a router that is not deterministic) raises instead of writing a
    /// directory that disagrees with these arrays.
    #[pyo3(signature = (dir, overwrite = false))]
    fn write(&self, py: Python<'_>, dir: PathBuf, overwrite: bool) -> PyResult<()> {
        let sim = simulation(py, &self.scenario, &self.flown)?;
        let options = RunOptions { overwrite, record_every: 1, cancel: None, stale: Vec::new() };
        let written = py.detach(|| output::write_simulation(sim, &dir, &options)).map_err(|e| match e {
            output::OutputError::NotEmpty(_) | output::OutputError::NotADirectory(_) => value_error(e),
            other => runtime_error(other),
        })?;
        let same = |a: &Summary, b: &Summary| {
            a.steps == b.steps
                && a.connected_fraction.to_bits() == b.connected_fraction.to_bits()
                && a.reward_mean.to_bits() == b.reward_mean.to_bits()
                && a.router_effort.to_bits() == b.router_effort.to_bits()
        };
        if !same(&written, &self.summary) {
            return Err(runtime_error(format!(
                "{}: the router flew differently the second time (connected {} vs {}): is it deterministic?",
                dir.display(),
                written.connected_fraction,
                self.summary.connected_fraction
            )));
        }
        Ok(())
    }

    fn __len__(&self) -> usize {
        self.rec.rows.len()
    }

    fn __repr__(&self) -> String {
        format!(
            "Run(scenario={:?}, rows={}, connected_fraction={}, reward_mean={})",
            self.scenario.name,
            self.rec.rows.len(),
            self.summary.connected_fraction,
            self.summary.reward_mean
        )
    }
}
