//! The runs of `hopper_sim` from Python: `jump`, `hops`, `optimize_precharge`, `sweep`.
//! Each calls the code path of the matching `hopper_sim` command (`src/bin/hopper_sim.rs`,
//! `hopper_actuator::output::runs`) with the GIL released, and its result's fields are
//! the `--json` object of that command (`hopper_actuator::output::json`), built from the
//! same run record: the same f64s.

use std::sync::OnceLock;

use hopper_actuator::output::csv::column;
use hopper_actuator::output::{json, runs};
use hopper_actuator::params::actuator::ActuatorParams;
use hopper_actuator::params::table::ParamValue;
use hopper_actuator::scenario::actuator::MAX_HOPS;
use hopper_actuator::scenario::jump::simulate_with_baseline;
use hopper_actuator::scenario::optimize::{optimal_precharge, sweep, OptimizeOptions, SweepPoint};
use hopper_actuator::sim::leg::Target;
use hopper_actuator::sim::options::SimOptions;
use hopper_actuator::sim::outcome::{EndReason, Run};
use numpy::{PyArray1, PyArrayMethods};
use pyo3::exceptions::{PyAttributeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};

use crate::convert::{json_to_py, serde_to_py, trace_dict};
use crate::params::{apply, Params};
use crate::simulation::{sim_err, sim_options};

/// Which `--json` object a run's fields are.
#[derive(Debug, Clone)]
enum Kind {
    /// `hopper_sim jump --json`.
    Jump,
    /// `hopper_sim jump --velocity/--auto-precharge --json`.
    Commanded(runs::Command),
    /// `hopper_sim hop --json` with its target and the actuator it ran with.
    Hops(Target, Box<ActuatorParams>),
}

/// A run's result. Its fields are made when first read (a jump's cost from Python is
/// the run's); after unpickling they are the stored ones.
struct Lazy {
    run: Option<Box<(Run, Kind)>>,
    fields: OnceLock<Py<PyDict>>,
    trace: OnceLock<Py<PyDict>>,
    events: OnceLock<Py<PyList>>,
}

impl Lazy {
    fn of(run: Run, kind: Kind) -> Self {
        Lazy {
            run: Some(Box::new((run, kind))),
            fields: OnceLock::new(),
            trace: OnceLock::new(),
            events: OnceLock::new(),
        }
    }

    fn stored(fields: Py<PyDict>, trace: Py<PyDict>, events: Py<PyList>) -> Self {
        Lazy {
            run: None,
            fields: OnceLock::from(fields),
            trace: OnceLock::from(trace),
            events: OnceLock::from(events),
        }
    }

    fn run(&self) -> &(Run, Kind) {
        // Only a stored result has no run, and it has every field already.
        self.run
            .as_deref()
            .expect("a result without its run has its fields")
    }

    fn fields<'py>(&self, py: Python<'py>) -> PyResult<&Bound<'py, PyDict>> {
        if self.fields.get().is_none() {
            let (run, kind) = self.run();
            let v = match kind {
                Kind::Jump => json::jump_value(run),
                Kind::Commanded(c) => json::commanded_value(c, run),
                Kind::Hops(t, p) => json::hops_value(*t, p, run),
            };
            let d = json_to_py(py, &v)?.cast_into::<PyDict>()?;
            let _ = self.fields.set(d.unbind());
        }
        Ok(self.fields.get().expect("set above").bind(py))
    }

    fn trace<'py>(&self, py: Python<'py>) -> PyResult<&Bound<'py, PyDict>> {
        if self.trace.get().is_none() {
            let d = trace_dict(py, &self.run().0.trace)?;
            // Read-only: every read shares them.
            for (_, a) in d.iter() {
                a.getattr("flags")?.setattr("writeable", false)?;
            }
            let _ = self.trace.set(d.unbind());
        }
        Ok(self.trace.get().expect("set above").bind(py))
    }

    fn events<'py>(&self, py: Python<'py>) -> PyResult<&Bound<'py, PyList>> {
        if self.events.get().is_none() {
            let l = serde_to_py(py, &self.run().0.events)?.cast_into::<PyList>()?;
            let _ = self.events.set(l.unbind());
        }
        Ok(self.events.get().expect("set above").bind(py))
    }

    fn get<'py>(&self, py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyAny>> {
        match self.fields(py)?.get_item(name)? {
            Some(v) => Ok(v),
            None => Err(PyAttributeError::new_err(format!(
                "the result has no field '{name}'"
            ))),
        }
    }

    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let copy = py.import("copy")?;
        copy.call_method1("deepcopy", (self.fields(py)?,))
    }

    fn reduce<'py>(
        &self,
        py: Python<'py>,
        cls: Bound<'py, pyo3::types::PyType>,
    ) -> PyResult<Bound<'py, PyTuple>> {
        let f = cls.getattr("_restore")?;
        let args = (
            self.fields(py)?.clone(),
            self.trace(py)?.clone(),
            self.events(py)?.clone(),
        );
        (f, args).into_pyobject(py)
    }
}

/// The result classes: the same reading of a run, each its own type.
macro_rules! result_class {
    ($name:ident, $py:literal, $doc:literal) => {
        #[doc = $doc]
        #[pyclass(name = $py, module = "hopper_actuator", frozen)]
        pub struct $name {
            inner: Lazy,
        }

        #[pymethods]
        impl $name {
            /// A field of the result (SI units), as `hopper_sim --json` names it.
            fn __getattr__<'py>(&self, py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyAny>> {
                self.inner.get(py, name)
            }

            /// Every field, as the `hopper_sim --json` object (a new dict).
            fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
                self.inner.to_dict(py)
            }

            /// The sampled trace: a dict of read-only 1-D numpy arrays named with their
            /// SI units (`time_s`, `p_a_Pa`, `q_valve_m3_per_s`, `position_m`, ...; bool
            /// flags; `phase` as an index into hopper_actuator.PHASES). Empty without a
            /// sample rate.
            #[getter]
            fn trace<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
                Ok(self.inner.trace(py)?.clone())
            }

            /// The located switches and each push's end, in time order: dicts of
            /// `time` (s), `kind`, `position` (m), `velocity` (m/s).
            #[getter]
            fn events<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
                Ok(self.inner.events(py)?.clone())
            }

            /// The fields' names.
            fn keys<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
                Ok(self.inner.fields(py)?.keys())
            }

            fn __dir__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
                let l = self.inner.fields(py)?.keys();
                for extra in ["to_dict", "trace", "events", "keys"] {
                    l.append(extra)?;
                }
                Ok(l)
            }

            fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
                let f = self.inner.fields(py)?;
                let mut shown = Vec::new();
                for key in [
                    "end_reason",
                    "takeoff_velocity",
                    "kinetic_energy",
                    "supply_energy",
                ] {
                    if let Some(v) = f.get_item(key)? {
                        shown.push(format!("{key}={}", v.repr()?));
                    }
                }
                Ok(format!("{}({})", $py, shown.join(", ")))
            }

            #[staticmethod]
            fn _restore(
                fields: Bound<'_, PyDict>,
                trace: Bound<'_, PyDict>,
                events: Bound<'_, PyList>,
            ) -> Self {
                $name {
                    inner: Lazy::stored(fields.unbind(), trace.unbind(), events.unbind()),
                }
            }

            fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyTuple>> {
                slf.get().inner.reduce(slf.py(), slf.get_type())
            }
        }
    };
}

result_class!(
    JumpResult,
    "JumpResult",
    "One jump's result: the fields of `hopper_sim jump --json` (takeoff_velocity m/s, kinetic_energy J, supply_energy J, energy_residual J, work_amplification, separation_time s, separation_position m, end_reason, peak_power W, peak_*_pressure Pa, precharge_pressure Pa, accumulator_volume m^3, energy (the audit, J), events, steps, ...) as attributes, the trace as numpy arrays."
);
result_class!(
    HopsResult,
    "HopsResult",
    "A hop sequence's result: the fields of `hopper_sim hop --json` (target, precharge_pressure Pa, fidelity, hops (one dict per hop: takeoff_velocity m/s, apex_height m, supply_energy J, peak_landing_force N, ...), energy (the audit, J), potential_energy J, impact_loss J, end_time s) as attributes, the trace (with phase, height_m, body_velocity_m_per_s) as numpy arrays."
);

fn params_or_default(p: Option<&Bound<'_, Params>>) -> hopper_actuator::params::table::Settings {
    crate::params::settings_of(p.map(|b| b.get()))
}

/// One jump from rest, as `hopper_sim jump --json` (and, with `mode="target_velocity"`
/// or `auto_precharge`, as `hopper_sim jump --velocity/--auto-precharge --json`: the
/// node's JumpResult for that JumpCommand).
///
/// mode: "max_effort" (the valve open until the load leaves) or "target_velocity"
/// (`target` m/s: the valve closes at it). rate_hz: the trace's sample rate (Hz; None: no
/// trace, except the commanded jump's 100 Hz). opening: the valve opening held through
/// the push (0 < u <= 1). rtol, stiff_rtol: the paper and compressible models' relative
/// tolerances.
#[pyfunction]
#[pyo3(signature = (params=None, *, mode="max_effort", target=None, auto_precharge=false, rate_hz=None, opening=1.0, rtol=1e-10, stiff_rtol=1e-7))]
#[allow(clippy::too_many_arguments)]
pub fn jump(
    py: Python<'_>,
    params: Option<Bound<'_, Params>>,
    mode: &str,
    target: Option<f64>,
    auto_precharge: bool,
    rate_hz: Option<f64>,
    opening: f64,
    rtol: f64,
    stiff_rtol: f64,
) -> PyResult<JumpResult> {
    let mut opts = sim_options(opening, rtol, stiff_rtol);
    let velocity = match (mode, target) {
        ("max_effort", None) => None,
        ("max_effort", Some(_)) => {
            return Err(PyValueError::new_err(
                "target: mode 'max_effort' takes no target (mode='target_velocity' does)",
            ))
        }
        ("target_velocity", Some(v)) => Some(v),
        ("target_velocity", None) => {
            return Err(PyValueError::new_err(
                "target: mode 'target_velocity' needs target (m/s)",
            ))
        }
        (m, _) => {
            return Err(PyValueError::new_err(format!(
                "mode '{m}': 'max_effort' or 'target_velocity' (a target height needs the vertical leg: hops())"
            )))
        }
    };
    if velocity.is_some() || auto_precharge {
        let s = params_or_default(params.as_ref());
        let command = runs::Command {
            velocity,
            auto_precharge,
            rate: rate_hz,
        };
        let run = py
            .detach(|| runs::commanded_jump(&s, &opts, command))
            .map_err(PyValueError::new_err)?;
        return Ok(JumpResult {
            inner: Lazy::of(run, Kind::Commanded(command)),
        });
    }
    opts.sample_rate = rate_hz;
    let actuator = match &params {
        Some(p) => p.get().settings.actuator,
        None => ActuatorParams::default(),
    };
    let run = py
        .detach(|| simulate_with_baseline(&actuator, &opts))
        .map_err(sim_err)?;
    Ok(JumpResult {
        inner: Lazy::of(run, Kind::Jump),
    })
}

/// `n` hop cycles of the vertical leg from rest, as `hopper_sim hop --json`: full
/// effort, or the controller aiming every hop at `target_height` (m, apex above takeoff)
/// or `target_velocity` (m/s), optionally after `auto_precharge`. rate_hz: the trace's
/// sample rate (Hz; None: no trace).
#[pyfunction]
#[pyo3(signature = (params=None, n=5, *, target_height=None, target_velocity=None, auto_precharge=false, rate_hz=None, opening=1.0, rtol=1e-10, stiff_rtol=1e-7))]
#[allow(clippy::too_many_arguments)]
pub fn hops(
    py: Python<'_>,
    params: Option<Bound<'_, Params>>,
    n: u32,
    target_height: Option<f64>,
    target_velocity: Option<f64>,
    auto_precharge: bool,
    rate_hz: Option<f64>,
    opening: f64,
    rtol: f64,
    stiff_rtol: f64,
) -> PyResult<HopsResult> {
    if !(1..=MAX_HOPS).contains(&n) {
        return Err(PyValueError::new_err(format!(
            "n = {n}: 1 to {MAX_HOPS} hop cycles"
        )));
    }
    let target = match (target_height, target_velocity) {
        (Some(_), Some(_)) => {
            return Err(PyValueError::new_err(
                "target_height and target_velocity: give one of them",
            ))
        }
        (Some(h), None) => Target::Height(h),
        (None, Some(v)) => Target::Velocity(v),
        (None, None) => Target::MaxEffort,
    };
    let base = params_or_default(params.as_ref());
    let s = apply(
        &base,
        &[(
            "leg.orientation".to_string(),
            ParamValue::String("vertical".into()),
        )],
    )?;
    if auto_precharge && !s.actuator.accumulator.enabled {
        return Err(PyValueError::new_err(
            "auto_precharge needs accumulator.enabled = true",
        ));
    }
    let mut opts = sim_options(opening, rtol, stiff_rtol);
    opts.sample_rate = rate_hz;
    let (actuator, run) = py
        .detach(|| runs::hops(&s, target, n, auto_precharge, &opts))
        .map_err(PyValueError::new_err)?;
    Ok(HopsResult {
        inner: Lazy::of(run, Kind::Hops(target, Box::new(actuator))),
    })
}

/// The precharge (Pa) that maximises the load's kinetic energy for an accumulator of
/// `volume` (m^3; default the settings' volume), searched in [min_precharge,
/// max_precharge] Pa, as `hopper_sim optimize --json`: a dict of volume (m^3),
/// optimal_precharge (Pa), kinetic_energy (J), takeoff_velocity (m/s),
/// baseline_kinetic_energy (J), work_amplification and evaluations.
#[pyfunction]
#[pyo3(signature = (params=None, volume=None, *, min_precharge=1e5, max_precharge=None, opening=1.0, rtol=1e-10, stiff_rtol=1e-7))]
#[allow(clippy::too_many_arguments)]
pub fn optimize_precharge<'py>(
    py: Python<'py>,
    params: Option<Bound<'py, Params>>,
    volume: Option<f64>,
    min_precharge: f64,
    max_precharge: Option<f64>,
    opening: f64,
    rtol: f64,
    stiff_rtol: f64,
) -> PyResult<Bound<'py, PyAny>> {
    let actuator = params_or_default(params.as_ref()).actuator;
    let vol = volume.unwrap_or(actuator.accumulator.volume);
    let opts = sim_options(opening, rtol, stiff_rtol);
    let search = OptimizeOptions {
        min_precharge,
        max_precharge: max_precharge.unwrap_or(f64::INFINITY),
        ..OptimizeOptions::default()
    };
    let o = py
        .detach(|| optimal_precharge(&actuator, vol, &opts, &search))
        .map_err(sim_err)?;
    // `hopper_sim optimize --json` is serde of the same struct.
    serde_to_py(py, &o)
}

/// The sweep's grid columns, in the order of `hopper_sim sweep`'s CSV.
type Col = fn(&SweepPoint) -> f64;
const SWEEP_FLOATS: [(&str, Col); 6] = [
    ("volume", |p| p.volume),
    ("precharge", |p| p.precharge),
    ("kinetic_energy", |p| p.kinetic_energy),
    ("takeoff_velocity", |p| p.takeoff_velocity),
    ("work_amplification", |p| p.work_amplification),
    ("separation_time", |p| p.separation_time),
];

/// The kinetic energy over the volume x precharge grid (the paper's Fig. 3), as
/// `hopper_sim sweep`: in parallel on `threads` threads (None: every core, as the CLI),
/// with the GIL released. Returns a dict of numpy arrays of shape (len(volumes),
/// len(precharges)) named as the CSV's columns: volume_m3, precharge_Pa,
/// kinetic_energy_J, takeoff_velocity_m_per_s, work_amplification, separation_time_s
/// (float64) and end_reason (str).
#[pyfunction]
#[pyo3(name = "sweep", signature = (params=None, volumes=None, precharges=None, *, threads=None, opening=1.0, rtol=1e-10, stiff_rtol=1e-7))]
#[allow(clippy::too_many_arguments)]
pub fn sweep_grid<'py>(
    py: Python<'py>,
    params: Option<Bound<'py, Params>>,
    volumes: Option<Vec<f64>>,
    precharges: Option<Vec<f64>>,
    threads: Option<usize>,
    opening: f64,
    rtol: f64,
    stiff_rtol: f64,
) -> PyResult<Bound<'py, PyDict>> {
    // hopper_sim sweep's defaults: 10, 20, 40, 80 mL; 10 to 200 bar by 1 bar.
    let vols = volumes.unwrap_or_else(|| vec![10e-6, 20e-6, 40e-6, 80e-6]);
    let pres = precharges.unwrap_or_else(|| {
        hopper_actuator::units::parse_range(
            "10bar:200bar:1bar",
            hopper_actuator::units::Dimension::Pressure,
        )
        .expect("the default range parses")
    });
    if let Some(v) = vols.iter().find(|v| !v.is_finite() || **v <= 0.0) {
        return Err(PyValueError::new_err(format!(
            "volumes must be finite and > 0 m^3, got {v}"
        )));
    }
    if let Some(p) = pres.iter().find(|p| !p.is_finite() || **p <= 0.0) {
        return Err(PyValueError::new_err(format!(
            "precharges must be finite and > 0 Pa, got {p}"
        )));
    }
    if threads == Some(0) {
        return Err(PyValueError::new_err(
            "threads must be >= 1 (None: every core)",
        ));
    }
    let actuator = params_or_default(params.as_ref()).actuator;
    let opts = sim_options(opening, rtol, stiff_rtol);
    let grid = py.detach(|| run_sweep(&actuator, &vols, &pres, &opts, threads))?;
    grid_dict(py, &grid, (vols.len(), pres.len()))
}

/// `hopper_sim sweep`'s default grid, parsed as it parses it: volumes 10mL,20mL,40mL,80mL
/// (m^3) and precharges 10bar:200bar:1bar (Pa).
pub fn sweep_defaults() -> (Vec<f64>, Vec<f64>) {
    use hopper_actuator::units::{parse_list, parse_range, Dimension};
    let v = parse_list("10mL,20mL,40mL,80mL", Dimension::Volume).expect("the default list parses");
    let p =
        parse_range("10bar:200bar:1bar", Dimension::Pressure).expect("the default range parses");
    (v, p)
}

fn run_sweep(
    actuator: &ActuatorParams,
    vols: &[f64],
    pres: &[f64],
    opts: &SimOptions,
    threads: Option<usize>,
) -> PyResult<Vec<SweepPoint>> {
    let go = || sweep(actuator, vols, pres, opts).map_err(sim_err);
    match threads {
        None => go(),
        Some(n) => rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))?
            .install(go),
    }
}

fn grid_dict<'py>(
    py: Python<'py>,
    grid: &[SweepPoint],
    shape: (usize, usize),
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let dims = [shape.0, shape.1];
    for (field, get) in SWEEP_FLOATS {
        let col: Vec<f64> = grid.iter().map(get).collect();
        d.set_item(column(field), PyArray1::from_vec(py, col).reshape(dims)?)?;
    }
    let reasons = [
        EndReason::Separation,
        EndReason::StrokeEnd,
        EndReason::ValveCutoff,
    ];
    let codes: Vec<u8> = grid
        .iter()
        .map(|p| reasons.iter().position(|r| *r == p.end_reason).unwrap_or(0) as u8)
        .collect();
    let names: Vec<&str> = reasons.iter().map(|r| r.as_str()).collect();
    let np = py.import("numpy")?;
    let table = np.call_method1("array", (names,))?;
    let idx = PyArray1::from_vec(py, codes).reshape(dims)?;
    d.set_item("end_reason", table.call_method1("take", (idx,))?)?;
    Ok(d)
}

/// Seconds per `simulate_with_baseline` call (what `jump()` runs) over `n` calls, timed
/// in Rust: the benchmark's reference for the binding's overhead.
#[pyfunction]
#[pyo3(signature = (params=None, n=1000))]
pub fn _time_rust_jump(
    py: Python<'_>,
    params: Option<Bound<'_, Params>>,
    n: usize,
) -> PyResult<f64> {
    let actuator = params_or_default(params.as_ref()).actuator;
    let opts = SimOptions::default();
    py.detach(|| {
        let t0 = std::time::Instant::now();
        for _ in 0..n {
            std::hint::black_box(
                simulate_with_baseline(std::hint::black_box(&actuator), &opts).map_err(sim_err)?,
            );
        }
        Ok(t0.elapsed().as_secs_f64() / n.max(1) as f64)
    })
}
