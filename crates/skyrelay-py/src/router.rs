//! Routers named from Python: the built-in names of `skyrelay compare`, or
//! a Python callable (or an object with a `control(obs)` method) that
//! flies the router step by step through the router-controller trait.

use crate::value_error;
use glam::DVec3;
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use skyrelay::Scenario;
use skyrelay::router::registry::RouterSpec;
use skyrelay::router::{RouterContext, RouterController};

/// The controller spec for a built-in router name
/// ([`RouterSpec::from_name`]), with the scenario's gains when it flies
/// that router ([`RouterSpec::with_gains_of`]).
pub fn builtin(name: &str, scenario: &Scenario) -> PyResult<RouterSpec> {
    let spec = RouterSpec::from_name(name)
        .map_err(|e| value_error(if e.starts_with("unknown router") { format!("{e}, or a callable") } else { e }))?;
    Ok(spec.with_gains_of(&scenario.router().controller))
}

/// A router flown by Python: `callable(obs)` or `obj.control(obs)` every
/// step, returning the xy (or xyz) acceleration (m/s^2). An exception, a
/// wrong shape or a non-finite value stops the run (the control becomes
/// NaN, which the simulator refuses) and is kept to be raised.
#[derive(Debug)]
pub struct PythonRouter {
    call: Py<PyAny>,
    /// The first failure, raised when the run returns.
    pub error: Option<PyErr>,
}

impl PythonRouter {
    /// `router` is a callable or has a `control` method.
    pub fn new(router: &Bound<'_, PyAny>) -> PyResult<Self> {
        let call = if router.hasattr("control")? { router.getattr("control")? } else { router.clone() };
        if !call.is_callable() {
            return Err(value_error("router must be a name, a callable, or an object with a control(obs) method"));
        }
        Ok(PythonRouter { call: call.unbind(), error: None })
    }

    fn call(&self, py: Python<'_>, cx: &RouterContext<'_>) -> PyResult<DVec3> {
        let obs = observation(py, cx)?;
        let out = self.call.bind(py).call1((obs,))?;
        let values: Vec<f64> = out
            .extract()
            .map_err(|_| value_error(format!("the router returned {out}, expected 2 or 3 numbers (m/s^2)")))?;
        let u = match values.as_slice() {
            [x, y] => DVec3::new(*x, *y, 0.0),
            [x, y, z] => DVec3::new(*x, *y, *z),
            _ => return Err(value_error(format!("the router returned {} numbers, expected 2 or 3", values.len()))),
        };
        if !u.is_finite() {
            return Err(value_error(format!("the router returned a non-finite acceleration {u} at t = {} s", cx.t)));
        }
        Ok(u)
    }
}

/// The observation handed to a Python router (docs/python.md).
pub fn observation<'py>(py: Python<'py>, cx: &RouterContext<'_>) -> PyResult<Bound<'py, PyDict>> {
    let r = cx.router();
    let d = PyDict::new(py);
    d.set_item("t", cx.t)?;
    d.set_item("dt", cx.dt)?;
    d.set_item("step", cx.step)?;
    d.set_item("position", PyArray1::from_slice(py, &r.position.to_array()))?;
    d.set_item("velocity", PyArray1::from_slice(py, &r.velocity.to_array()))?;
    let rows: Vec<Vec<f64>> = cx
        .sensors
        .iter()
        .map(|s| {
            let v = s.velocity();
            vec![s.position.x, s.position.y, s.heading, s.speed, v.x, v.y]
        })
        .collect();
    d.set_item("sensors", PyArray2::from_vec2(py, &rows).map_err(value_error)?)?;
    d.set_item("covered", PyArray1::from_slice(py, cx.covered))?;
    d.set_item("distances", PyArray1::from_slice(py, cx.distances))?;
    d.set_item("coverage_radius", cx.coverage_radius)?;
    Ok(d)
}

impl RouterController for PythonRouter {
    fn name(&self) -> &str {
        "python"
    }

    fn control(&mut self, cx: &RouterContext<'_>) -> DVec3 {
        if self.error.is_some() {
            return DVec3::NAN;
        }
        match Python::attach(|py| self.call(py, cx)) {
            Ok(u) => u,
            Err(e) => {
                self.error = Some(e);
                DVec3::NAN
            }
        }
    }
}
