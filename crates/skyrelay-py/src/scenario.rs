//! `skyrelay.Scenario`: a validated scenario (docs/model.md §7), read from
//! a file or text, written back as TOML, changed by dotted overrides that
//! are validated like the file, and pickled as its TOML text.

use crate::value_error;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use skyrelay::generate::{Counts, Knobs, scenarios as generate_scenarios};
use skyrelay::{Override, Scenario};
use std::path::PathBuf;

/// A validated scenario.
#[pyclass(name = "Scenario", module = "skyrelay", frozen)]
#[derive(Clone)]
pub struct PyScenario {
    pub(crate) inner: Scenario,
    /// Where it came from: the file, or a name for text (errors and
    /// relative policy paths are resolved against it).
    pub(crate) source: PathBuf,
}

impl PyScenario {
    pub(crate) fn parse(text: &str, source: PathBuf) -> PyResult<Self> {
        let inner = Scenario::from_toml(text, &source).map_err(value_error)?;
        Ok(PyScenario { inner, source })
    }
}

/// A Python value as a TOML value (bool, int, float, str, or a list of
/// them); `None` for anything else.
fn toml_value(v: &Bound<'_, PyAny>) -> Option<toml::Value> {
    if v.is_instance_of::<PyBool>() {
        return v.extract::<bool>().ok().map(toml::Value::Boolean);
    }
    if v.is_instance_of::<PyInt>() {
        return v.extract::<i64>().ok().map(toml::Value::Integer);
    }
    if v.is_instance_of::<PyFloat>() {
        return v.extract::<f64>().ok().map(toml::Value::Float);
    }
    if v.is_instance_of::<PyString>() {
        return v.extract::<String>().ok().map(toml::Value::String);
    }
    if v.is_instance_of::<PyList>() || v.is_instance_of::<PyTuple>() {
        let items: Option<Vec<toml::Value>> = v.try_iter().ok()?.map(|x| x.ok().and_then(|x| toml_value(&x))).collect();
        return items.map(toml::Value::Array);
    }
    // numpy scalars and other numbers.
    v.extract::<f64>().ok().map(toml::Value::Float)
}

#[pymethods]
impl PyScenario {
    /// Reads and validates a scenario file; a bad one raises ValueError
    /// with `FILE:LINE:COL: what was expected`.
    #[staticmethod]
    fn load(path: PathBuf) -> PyResult<Self> {
        let inner = Scenario::load(&path).map_err(value_error)?;
        Ok(PyScenario { inner, source: path })
    }

    /// Parses and validates scenario text; `name` stands for the file in
    /// errors and relative policy paths.
    #[staticmethod]
    #[pyo3(signature = (text, name = "<string>"))]
    fn from_toml(text: &str, name: &str) -> PyResult<Self> {
        PyScenario::parse(text, PathBuf::from(name))
    }

    /// The scenario as a scenario file that reads back to the same
    /// scenario, bit for bit.
    fn to_toml(&self) -> String {
        self.inner.to_toml()
    }

    /// A copy with dotted keys set, e.g. `{"router.coverage_radius": 1.2,
    /// "scenario.seed": 3, "sensor.0.speed": 0.1}`: the overrides of
    /// `skyrelay run --set` (docs/studies.md), validated like the file; one
    /// that does not validate raises ValueError naming it.
    fn with_overrides(&self, overrides: &Bound<'_, PyDict>) -> PyResult<Self> {
        let mut list = Vec::new();
        for (k, v) in overrides.iter() {
            let key: String = k.extract().map_err(|_| value_error("override keys must be strings"))?;
            let value = toml_value(&v)
                .ok_or_else(|| value_error(format!("override {key}: {v} is not a number, bool, string or list")))?;
            list.push(
                Override::new(&key, &value.to_string())
                    .map_err(|e| value_error(format!("override {key}: {}", e.message)))?,
            );
        }
        let inner = self.inner.with_overrides(&list).map_err(|e| match e {
            skyrelay::ScenarioError::Override { setting, message, .. } => {
                value_error(format!("override {setting}: {message}"))
            }
            other => value_error(other),
        })?;
        Ok(PyScenario { inner, source: self.source.clone() })
    }

    /// Scenario name.
    #[getter]
    fn name(&self) -> &str {
        &self.inner.name
    }

    /// Control step (s).
    #[getter]
    fn dt(&self) -> f64 {
        self.inner.dt
    }

    /// Simulated duration (s).
    #[getter]
    fn duration(&self) -> f64 {
        self.inner.duration
    }

    /// Steps `N` (the run records `N + 1` rows).
    #[getter]
    fn steps(&self) -> usize {
        self.inner.steps()
    }

    /// Mobile sensors.
    #[getter]
    fn sensors(&self) -> usize {
        self.inner.sensor_starts.len()
    }

    /// The scenario's seed.
    #[getter]
    fn seed(&self) -> u64 {
        self.inner.seed
    }

    /// The router's coverage radius `delta_r` (m).
    #[getter]
    fn coverage_radius(&self) -> f64 {
        self.inner.router().coverage_radius
    }

    /// The router controller the file names.
    #[getter]
    fn controller(&self) -> &str {
        self.inner.router().controller.name()
    }

    fn __eq__(&self, other: &Self) -> bool {
        self.inner.to_toml() == other.inner.to_toml()
    }

    fn __repr__(&self) -> String {
        format!(
            "Scenario(name={:?}, sensors={}, duration={} s, dt={} s, controller={:?})",
            self.inner.name,
            self.inner.sensor_starts.len(),
            self.inner.duration,
            self.inner.dt,
            self.inner.router().controller.name()
        )
    }

    /// Pickled as its TOML text (and source name), so multiprocessing and
    /// Ray ship scenarios.
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, (String, String))> {
        let this = slf.get();
        let make = slf.get_type().getattr("from_toml")?;
        Ok((make, (this.inner.to_toml(), this.source.to_string_lossy().into_owned())))
    }
}

/// `count` random valid scenarios from `seed`, as `skyrelay generate`
/// writes them (the same seed gives the same scenarios); `layout` is
/// `"random"` or `"traps"` (docs/guidance.md); `workspace`, the range
/// `(A, B)` its side lengths (m) are drawn from (`--workspace A..B`;
/// default 3 to 5 m, random layout only): a team of more than 12 is drawn
/// at the density of a team of 12, so a large one needs room (1,000
/// sensors: 12 m or more).
#[pyfunction]
#[pyo3(signature = (count, seed = 0, sensors = (2, 5), obstacles = (0, 6), targets = (1, 3), prefix = None, layout = "random", workspace = None))]
#[allow(clippy::too_many_arguments)]
pub fn generate(
    count: usize,
    seed: u64,
    sensors: (usize, usize),
    obstacles: (usize, usize),
    targets: (usize, usize),
    prefix: Option<String>,
    layout: &str,
    workspace: Option<(f64, f64)>,
) -> PyResult<Vec<PyScenario>> {
    let knobs = Knobs { workspace: workspace.map(|(a, b)| a..=b), ..Knobs::default() };
    let counts = Counts {
        sensors: sensors.0..=sensors.1,
        obstacles: obstacles.0..=obstacles.1,
        targets: targets.0..=targets.1,
        layout: layout.parse().map_err(value_error)?,
        knobs,
        ..Counts::default()
    };
    let prefix = prefix.unwrap_or_else(|| format!("gen-s{seed}"));
    let list = generate_scenarios(count, seed, &counts, &prefix).map_err(value_error)?;
    Ok(list
        .into_iter()
        .map(|inner| {
            let source = PathBuf::from(format!("{}.toml", inner.name));
            PyScenario { inner, source }
        })
        .collect())
}
