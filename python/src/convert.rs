//! Rust values as Python objects: the JSON objects of `hopper_sim --json` as dicts (the
//! same f64s, no text in between) and traces as dicts of 1-D numpy arrays.

use hopper_actuator::output::csv::column;
use hopper_actuator::sim::outcome::{HopSample, Phase};
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use pyo3::IntoPyObjectExt;
use serde_json::Value;

/// A JSON value as Python: null -> None, numbers as int or float as serde_json holds
/// them (integers stay int, as json.loads reads them), arrays -> list, objects -> dict.
pub fn json_to_py<'py>(py: Python<'py>, v: &Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match v {
        Value::Null => py.None().into_bound(py),
        Value::Bool(b) => b.into_bound_py_any(py)?,
        Value::Number(n) => {
            if let Some(u) = n.as_u64() {
                u.into_bound_py_any(py)?
            } else if let Some(i) = n.as_i64() {
                i.into_bound_py_any(py)?
            } else {
                n.as_f64().unwrap_or(f64::NAN).into_bound_py_any(py)?
            }
        }
        Value::String(s) => s.into_bound_py_any(py)?,
        Value::Array(a) => {
            let l = PyList::empty(py);
            for x in a {
                l.append(json_to_py(py, x)?)?;
            }
            l.into_any()
        }
        Value::Object(o) => {
            let d = PyDict::new(py);
            for (k, x) in o {
                d.set_item(k, json_to_py(py, x)?)?;
            }
            d.into_any()
        }
    })
}

/// Any serde value as Python, through [`json_to_py`].
pub fn serde_to_py<'py, T: serde::Serialize>(
    py: Python<'py>,
    v: &T,
) -> PyResult<Bound<'py, PyAny>> {
    let value = serde_json::to_value(v)
        .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))?;
    json_to_py(py, &value)
}

/// The phases by their code in a trace's `phase` column.
pub const PHASES: [&str; 3] = ["stance", "flight", "landing"];

pub fn phase_code(p: Phase) -> u8 {
    match p {
        Phase::Stance => 0,
        Phase::Flight => 1,
        Phase::Landing => 2,
    }
}

type Getter = fn(&HopSample) -> f64;
type Flag = fn(&HopSample) -> bool;

/// The trace's float columns: the serde field of the sample and its value.
const FLOAT_COLUMNS: [(&str, Getter); 19] = [
    ("time", |s| s.sample.time),
    ("p_supply", |s| s.sample.p_supply),
    ("p_tank", |s| s.sample.p_tank),
    ("p_a", |s| s.sample.p_a),
    ("p_b", |s| s.sample.p_b),
    ("p_gas", |s| s.sample.p_gas),
    ("q_valve", |s| s.sample.q_valve),
    ("q_accumulator", |s| s.sample.q_accumulator),
    ("q_a", |s| s.sample.q_a),
    ("q_b", |s| s.sample.q_b),
    ("gas_volume", |s| s.sample.gas_volume),
    ("position", |s| s.sample.position),
    ("velocity", |s| s.sample.velocity),
    ("acceleration", |s| s.sample.acceleration),
    ("force", |s| s.sample.force),
    ("power", |s| s.sample.power),
    ("valve_opening", |s| s.sample.valve_opening),
    ("height", |s| s.height),
    ("body_velocity", |s| s.body_velocity),
];

/// A trace as a dict of 1-D arrays named as the CSV columns (`time_s`, `p_a_Pa`, ...,
/// SI units in the names): float64 for the quantities, bool for `in_contact` and
/// `accumulator_holding`, uint8 for `phase` (an index into [`PHASES`]).
pub fn trace_dict<'py>(py: Python<'py>, trace: &[HopSample]) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (field, get) in FLOAT_COLUMNS {
        let col: Vec<f64> = trace.iter().map(get).collect();
        d.set_item(column(field), PyArray1::from_vec(py, col))?;
    }
    let flags: [(&str, Flag); 2] = [
        ("in_contact", |s| s.sample.in_contact),
        ("accumulator_holding", |s| s.sample.accumulator_holding),
    ];
    for (field, get) in flags {
        let col: Vec<bool> = trace.iter().map(get).collect();
        d.set_item(column(field), PyArray1::from_vec(py, col))?;
    }
    let phase: Vec<u8> = trace.iter().map(|s| phase_code(s.phase)).collect();
    d.set_item("phase", PyArray1::from_vec(py, phase))?;
    Ok(d)
}

/// One sample as a dict of Python scalars under the trace's column names.
pub fn sample_dict<'py>(py: Python<'py>, s: &HopSample) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (field, get) in FLOAT_COLUMNS {
        d.set_item(column(field), get(s))?;
    }
    d.set_item("in_contact", s.sample.in_contact)?;
    d.set_item("accumulator_holding", s.sample.accumulator_holding)?;
    d.set_item("phase", PHASES[phase_code(s.phase) as usize])?;
    Ok(d)
}
