//! `hopper_actuator.Params`: the node's settings ([`Settings`]), named, typed, ranged and
//! checked by the one parameter table ([`hopper_actuator::params::table`]).

use std::path::PathBuf;

use hopper_actuator::params::table::{
    load_params_file, spec, ParamKind, ParamSpec, ParamValue, Settings, PARAMETERS,
};
use pyo3::exceptions::{PyFileNotFoundError, PyKeyError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyString, PyTuple};
use pyo3::IntoPyObjectExt;

/// The actuator's, the leg's and the node's settings, checked as a whole.
///
/// Params() are the defaults (the paper's Table II, params/default.yaml); keyword or dict
/// entries set parameters by their dotted names, in SI units:
///
///     Params(**{"accumulator.precharge_pressure": 9.0e6})
///     Params({"fidelity.compressibility.enabled": True})
///     Params.from_yaml("params/default.yaml")
///     p.with_changes({"load.mass": 150.0})
///
/// A bad value (unknown name, wrong type, out of its range, or a combination the
/// cross-field rules refuse) raises ValueError naming the parameter, its unit and range,
/// and changes nothing. Params are immutable and pickle.
#[pyclass(name = "Params", module = "hopper_actuator", frozen, eq)]
#[derive(Clone, PartialEq)]
pub struct Params {
    pub settings: Settings,
}

/// A table entry's unit and range as a person reads them: "Pa, range 100000 to 2e7".
fn unit_and_range(p: &ParamSpec) -> String {
    match p.kind() {
        ParamKind::Double => format!(
            "unit {}, range [{}, {}]",
            if p.unit.is_empty() { "-" } else { p.unit },
            p.min,
            p.max
        ),
        ParamKind::Bool => "a bool".into(),
        ParamKind::String => "a string".into(),
    }
}

/// A Python value as a ROS 2 parameter value (bool before int: a bool is an int).
fn param_value(name: &str, v: &Bound<'_, PyAny>) -> PyResult<ParamValue> {
    if v.is_instance_of::<PyBool>() {
        Ok(ParamValue::Bool(v.extract()?))
    } else if v.is_instance_of::<PyInt>() {
        Ok(ParamValue::Integer(v.extract()?))
    } else if v.is_instance_of::<PyFloat>() {
        Ok(ParamValue::Double(v.extract()?))
    } else if v.is_instance_of::<PyString>() {
        Ok(ParamValue::String(v.extract()?))
    } else if let Ok(d) = v.extract::<f64>() {
        // numpy scalars and other numbers.
        Ok(ParamValue::Double(d))
    } else {
        Err(PyTypeError::new_err(format!(
            "{name}: a bool, number or string, got {}",
            v.get_type().name()?
        )))
    }
}

/// A parameter's value as a Python object.
pub fn value_to_py<'py>(py: Python<'py>, v: &ParamValue) -> PyResult<Bound<'py, PyAny>> {
    match v {
        ParamValue::Bool(b) => b.into_bound_py_any(py),
        ParamValue::Integer(i) => i.into_bound_py_any(py),
        ParamValue::Double(d) => d.into_bound_py_any(py),
        ParamValue::String(s) => s.into_bound_py_any(py),
    }
}

/// The changes of a dict and of keyword arguments, in that order.
fn changes_of(
    changes: Option<&Bound<'_, PyDict>>,
    kwargs: Option<&Bound<'_, PyDict>>,
) -> PyResult<Vec<(String, ParamValue)>> {
    let mut out = Vec::new();
    for d in [changes, kwargs].into_iter().flatten() {
        for (k, v) in d.iter() {
            let name: String = k
                .extract()
                .map_err(|_| PyTypeError::new_err("parameter names are strings"))?;
            let value = param_value(&name, &v)?;
            out.push((name, value));
        }
    }
    Ok(out)
}

/// `base` with `changes`, all or nothing; the error names the parameter with its unit
/// and range (the table's own message, and its unit and range where it lacks them).
pub fn apply(base: &Settings, changes: &[(String, ParamValue)]) -> PyResult<Settings> {
    // Each value on its own first: which parameter a refusal is about.
    let mut scratch = base.clone();
    for (name, value) in changes {
        let Some(p) = spec(name) else {
            return Err(PyValueError::new_err(format!(
                "unknown parameter '{name}' (Params.names() lists them)"
            )));
        };
        if let Err(e) = scratch.set_one(name, value) {
            let extra = if e.contains("range [") {
                String::new()
            } else {
                format!(" ({})", unit_and_range(p))
            };
            return Err(PyValueError::new_err(format!("{e}{extra}")));
        }
    }
    base.with_changes(changes).map_err(PyValueError::new_err)
}

#[pymethods]
impl Params {
    /// The defaults with `changes` (a dict of dotted names) and keyword arguments applied.
    #[new]
    #[pyo3(signature = (changes=None, **kwargs))]
    fn new(
        changes: Option<&Bound<'_, PyDict>>,
        kwargs: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let c = changes_of(changes, kwargs)?;
        Ok(Params {
            settings: apply(&Settings::default(), &c)?,
        })
    }

    /// The settings of a ROS 2 parameter file (params/*.yaml), for the node `node`
    /// (default /hopper_actuator; `/**` entries apply too), on top of the defaults.
    #[staticmethod]
    #[pyo3(signature = (path, node="/hopper_actuator"))]
    fn from_yaml(path: PathBuf, node: &str) -> PyResult<Self> {
        if !path.exists() {
            return Err(PyFileNotFoundError::new_err(format!(
                "no parameter file {}",
                path.display()
            )));
        }
        let settings = load_params_file(&path, node, &Settings::default())
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        Ok(Params { settings })
    }

    /// The defaults with every fidelity effect on, as the docs' fidelity table's last row
    /// (compressible oil with 0.5 % entrained air, spool dynamics, the accumulator's inlet
    /// throttle, leakage): the compressible model at its fullest.
    #[staticmethod]
    fn every_effect() -> Self {
        let mut settings = Settings::default();
        settings.actuator.fidelity = hopper_actuator::scenario::cases::all_effects();
        Params { settings }
    }

    /// These settings with `changes` and keyword arguments applied: a new Params, or
    /// ValueError and nothing changed.
    #[pyo3(signature = (changes=None, **kwargs))]
    fn with_changes(
        &self,
        changes: Option<&Bound<'_, PyDict>>,
        kwargs: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let c = changes_of(changes, kwargs)?;
        Ok(Params {
            settings: apply(&self.settings, &c)?,
        })
    }

    /// The value of parameter `name` (SI).
    fn __getitem__<'py>(&self, py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyAny>> {
        let v = self
            .settings
            .get(name)
            .ok_or_else(|| PyKeyError::new_err(format!("unknown parameter '{name}'")))?;
        value_to_py(py, &v)
    }

    fn __contains__(&self, name: &str) -> bool {
        spec(name).is_some()
    }

    /// Every parameter by name (SI), in the table's order.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for p in PARAMETERS {
            d.set_item(p.name, value_to_py(py, &p.get(&self.settings))?)?;
        }
        Ok(d)
    }

    /// The parameters that differ from the defaults.
    fn changes<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        let base = Settings::default();
        for p in PARAMETERS {
            let v = p.get(&self.settings);
            if !same(&v, &p.get(&base)) {
                d.set_item(p.name, value_to_py(py, &v)?)?;
            }
        }
        Ok(d)
    }

    /// Every parameter's dotted name, in the table's order.
    #[staticmethod]
    fn names() -> Vec<&'static str> {
        PARAMETERS.iter().map(|p| p.name).collect()
    }

    /// A parameter's table entry: name, kind ("double", "bool", "string"), unit, min,
    /// max (doubles), default and description.
    #[staticmethod]
    fn spec<'py>(py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyDict>> {
        let p =
            spec(name).ok_or_else(|| PyKeyError::new_err(format!("unknown parameter '{name}'")))?;
        let d = PyDict::new(py);
        d.set_item("name", p.name)?;
        let kind = match p.kind() {
            ParamKind::Double => "double",
            ParamKind::Bool => "bool",
            ParamKind::String => "string",
        };
        d.set_item("kind", kind)?;
        d.set_item("unit", p.unit)?;
        if p.kind() == ParamKind::Double {
            d.set_item("min", p.min)?;
            d.set_item("max", p.max)?;
        }
        d.set_item("default", value_to_py(py, &p.get(&Settings::default()))?)?;
        d.set_item("description", p.description)?;
        Ok(d)
    }

    /// A parameter's description with its unit and range, as `ros2 param describe`
    /// shows it.
    #[staticmethod]
    fn describe(name: &str) -> PyResult<String> {
        spec(name)
            .map(|p| format!("{}: {}", p.name, p.full_description()))
            .ok_or_else(|| PyKeyError::new_err(format!("unknown parameter '{name}'")))
    }

    /// The whole table as text: one parameter a line, with unit, range, default and
    /// description (what help(Params) shows after this docstring).
    #[staticmethod]
    fn table() -> String {
        let base = Settings::default();
        let mut out = String::new();
        for p in PARAMETERS {
            let default = p.get(&base);
            let head = match p.kind() {
                ParamKind::Double => format!(
                    "{} [{}] = {default}, range {} to {}",
                    p.name,
                    if p.unit.is_empty() { "-" } else { p.unit },
                    p.min,
                    p.max
                ),
                _ => format!("{} = {default}", p.name),
            };
            out.push_str(&format!("{head}\n    {}\n", p.description));
        }
        out
    }

    fn __repr__(&self) -> String {
        let base = Settings::default();
        let changed: Vec<String> = PARAMETERS
            .iter()
            .filter(|p| !same(&p.get(&self.settings), &p.get(&base)))
            .map(|p| format!("{:?}: {}", p.name, py_literal(&p.get(&self.settings))))
            .collect();
        format!("Params({{{}}})", changed.join(", "))
    }

    /// Pickle: the changes from the defaults, re-checked on load.
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyTuple>> {
        let py = slf.py();
        let cls = slf.get_type();
        let changes = slf.get().changes(py)?;
        (cls, (changes,)).into_pyobject(py)
    }
}

/// The same value to the bit (-0.0 is not 0.0: a pickle keeps it).
fn same(a: &ParamValue, b: &ParamValue) -> bool {
    match (a, b) {
        (ParamValue::Double(x), ParamValue::Double(y)) => x.to_bits() == y.to_bits(),
        _ => a == b,
    }
}

/// A parameter value as Python source.
fn py_literal(v: &ParamValue) -> String {
    match v {
        ParamValue::Bool(true) => "True".into(),
        ParamValue::Bool(false) => "False".into(),
        ParamValue::Integer(i) => i.to_string(),
        ParamValue::Double(d) => format!("{d:?}"),
        ParamValue::String(s) => format!("{s:?}"),
    }
}

/// The settings of an optional `Params` argument (the defaults for None).
pub fn settings_of(p: Option<&Params>) -> Settings {
    p.map_or_else(Settings::default, |p| p.settings.clone())
}
