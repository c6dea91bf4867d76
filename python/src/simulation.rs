//! `hopper_actuator.Simulation`: the engine's steppable simulation
//! ([`hopper_actuator::sim::driver::Simulation`]) of a leg scenario, built by the one entry
//! ([`Build`]), advanced by any interval with the valve under the model's controller or
//! an external opening, snapshot and restored (a clone: it continues bit for bit).
//!
//! A pickled simulation or snapshot holds its settings and the advances that led to it;
//! loading replays them on a new simulation, which is deterministic: the same state to
//! the bit.

use hopper_actuator::params::leg::Orientation;
use hopper_actuator::params::table::Settings;
use hopper_actuator::scenario::build::{Build, Engine, LegModel};
use hopper_actuator::scenario::live_run::check_opening;
use hopper_actuator::sim::driver::{EventAt, Status};
use hopper_actuator::sim::options::SimOptions;
use hopper_actuator::sim::outcome::{HopSample, LegEvent};
use hopper_actuator::sim::SimError;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};
use std::sync::{Mutex, MutexGuard};

use crate::convert::{sample_dict, serde_to_py, trace_dict};
use crate::params::Params;

/// What a simulation runs.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Scenario {
    /// The paper's jump: horizontal leg, one push.
    Jump,
    /// `n` hop cycles of the vertical leg.
    Hops(u32),
}

impl Scenario {
    fn parse(name: &str, hops: u32) -> PyResult<Self> {
        match name {
            "jump" => Ok(Scenario::Jump),
            "hops" if (1..=hopper_actuator::scenario::actuator::MAX_HOPS).contains(&hops) => {
                Ok(Scenario::Hops(hops))
            }
            "hops" => Err(PyValueError::new_err(format!(
                "hops = {hops}: 1 to {} hop cycles",
                hopper_actuator::scenario::actuator::MAX_HOPS
            ))),
            s => Err(PyValueError::new_err(format!(
                "scenario '{s}': 'jump' (the paper's jump, horizontal) or 'hops' (the vertical leg)"
            ))),
        }
    }
    fn name(self) -> &'static str {
        match self {
            Scenario::Jump => "jump",
            Scenario::Hops(_) => "hops",
        }
    }
    fn hops(self) -> u32 {
        match self {
            Scenario::Jump => 1,
            Scenario::Hops(n) => n,
        }
    }
}

/// How a simulation was made: enough to make it again.
#[derive(Debug, Clone)]
struct Recipe {
    settings: Settings,
    scenario: Scenario,
    opts: SimOptions,
}

/// `$body` with `$sim` bound to the engine's simulation, whichever model it runs.
macro_rules! on_engine {
    ($engine:expr, $sim:ident => $body:expr) => {
        match $engine {
            Engine::Paper($sim) => $body,
            Engine::Compressible($sim) => $body,
        }
    };
}

/// `Simulation(...)`'s arguments in order: params, scenario, hops, rate_hz, opening,
/// rtol, stiff_rtol.
type MadeWith<'py> = (Bound<'py, Params>, String, u32, Option<f64>, f64, f64, f64);

/// What one advance produced.
struct Interval {
    status: Status,
    samples: Vec<HopSample>,
    /// The located events by name, with their times.
    located: Vec<(f64, String)>,
    reports: Vec<LegEvent>,
}

/// `StrokeEnd` -> `stroke_end`.
fn snake(name: &str) -> String {
    let mut out = String::new();
    for (i, c) in name.chars().enumerate() {
        if c.is_ascii_uppercase() {
            if i > 0 {
                out.push('_');
            }
            out.push(c.to_ascii_lowercase());
        } else {
            out.push(c);
        }
    }
    out
}

fn located<E: std::fmt::Debug>(events: &[EventAt<E>]) -> Vec<(f64, String)> {
    events
        .iter()
        .map(|e| (e.time, snake(&format!("{:?}", e.event))))
        .collect()
}

/// The engine's state: the simulation, and what the binding keeps beside it.
#[derive(Debug, Clone)]
struct State {
    engine: Engine,
    /// Every advance so far: (t, opening).
    log: Vec<(f64, Option<f64>)>,
    /// Every report so far.
    reports: Vec<LegEvent>,
}

impl State {
    fn new(r: &Recipe, rate_hz: Option<f64>) -> Result<Self, SimError> {
        let mut opts = r.opts;
        opts.sample_rate = rate_hz;
        let engine = match r.scenario {
            Scenario::Jump => engine(&Build::actuator_only(&r.settings.actuator, &opts)?, 1)?,
            Scenario::Hops(n) => {
                let mut leg = r.settings.leg;
                leg.orientation = Orientation::Vertical;
                engine(&Build::new(&r.settings.actuator, &leg, &opts)?, n)?
            }
        };
        Ok(State {
            engine,
            log: Vec::new(),
            reports: Vec::new(),
        })
    }

    fn advance(&mut self, t: f64, u: Option<f64>) -> Result<Interval, SimError> {
        let i = on_engine!(&mut self.engine, sim => {
            let (status, rec) = sim.advance_to(t, u)?;
            Interval {
                status,
                samples: rec.samples,
                located: located(&rec.events),
                reports: rec.reports,
            }
        });
        self.log.push((t, u));
        self.reports.extend(i.reports.iter().cloned());
        Ok(i)
    }

    fn ended(&self) -> bool {
        on_engine!(&self.engine, sim => sim.ended())
    }
    fn time(&self) -> f64 {
        on_engine!(&self.engine, sim => sim.time())
    }
    fn sample(&self) -> HopSample {
        on_engine!(&self.engine, sim => sim.sample_now())
    }
    fn steps(&self) -> usize {
        on_engine!(&self.engine, sim => sim.steps())
    }
}

/// The controller's run of `hops` from rest, as the jump and the hops build it: traced at
/// the options' rate, the valve at the options' opening.
fn engine(b: &Build, hops: u32) -> Result<Engine, SimError> {
    let (start, u) = (b.controlled(hops, None), b.opts().valve_opening);
    Ok(match b.model() {
        LegModel::Paper => Engine::Paper(Box::new(b.paper(start, u)?)),
        LegModel::Compressible => Engine::Compressible(Box::new(b.compressible(start, u)?)),
    })
}

/// A refused setting or option is a ValueError; a run that fails is a RuntimeError.
pub fn sim_err(e: SimError) -> PyErr {
    match e {
        SimError::InvalidParameters(_) | SimError::InvalidOptions(_) | SimError::NoMotion(_) => {
            PyValueError::new_err(e.to_string())
        }
        _ => PyRuntimeError::new_err(e.to_string()),
    }
}

/// A report as a dict: `kind` ("accumulator_empty", "accumulator_charging",
/// "valve_cutoff", "takeoff", "apex", "hop_done") and its fields (a switch's time,
/// position and velocity; a hop's result under `hop`).
fn report_dict<'py>(py: Python<'py>, r: &LegEvent) -> PyResult<Bound<'py, PyAny>> {
    let (kind, hop) = match r {
        LegEvent::Switch(e) => return serde_to_py(py, e),
        LegEvent::Takeoff(h) => ("takeoff", h),
        LegEvent::Apex(h) => ("apex", h),
        LegEvent::HopDone(h) => ("hop_done", h),
    };
    let d = PyDict::new(py);
    d.set_item("kind", kind)?;
    let time = if matches!(r, LegEvent::Apex(_)) {
        hop.apex_time
    } else {
        hop.takeoff_time
    };
    d.set_item("time", time)?;
    d.set_item("hop", serde_to_py(py, hop)?)?;
    Ok(d.into_any())
}

fn reports_list<'py>(py: Python<'py>, reports: &[LegEvent]) -> PyResult<Bound<'py, PyList>> {
    let l = PyList::empty(py);
    for r in reports {
        l.append(report_dict(py, r)?)?;
    }
    Ok(l)
}

/// The options of a simulation, checked by [`Build`] when it is made.
pub fn sim_options(opening: f64, rtol: f64, stiff_rtol: f64) -> SimOptions {
    SimOptions {
        rtol,
        stiff_rtol,
        valve_opening: opening,
        ..SimOptions::default()
    }
}

/// A leg simulation that can be advanced by any interval.
///
/// Simulation(params=None, scenario="jump", *, hops=1, rate_hz=1000.0, opening=1.0,
/// rtol=1e-10, stiff_rtol=1e-7): "jump" is the paper's jump (horizontal leg, one push,
/// the run ends when the load leaves); "hops" runs `hops` cycles of the vertical leg. The
/// model is the one the settings select (the paper's, or the compressible one with any
/// fidelity effect). Samples are taken on a grid of `rate_hz` (Hz; None: none).
#[pyclass(name = "Simulation", module = "hopper_actuator")]
pub struct Simulation {
    recipe: Recipe,
    rate_hz: Option<f64>,
    /// In a mutex: a Python object may be shared between threads (the engine's caches
    /// are not).
    state: Mutex<State>,
}

/// A saved state of a [`Simulation`] (`Simulation.snapshot()`), to `restore` it to.
#[pyclass(name = "Snapshot", module = "hopper_actuator", frozen)]
pub struct Snapshot {
    recipe: Recipe,
    rate_hz: Option<f64>,
    state: Mutex<State>,
}

/// The state behind a lock (a poisoned one still holds a whole state: every change to it
/// is one assignment).
fn locked(m: &Mutex<State>) -> MutexGuard<'_, State> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

fn owned(m: &mut Mutex<State>) -> &mut State {
    m.get_mut().unwrap_or_else(|e| e.into_inner())
}

impl Simulation {
    fn make(recipe: Recipe, rate_hz: Option<f64>) -> PyResult<Self> {
        let state = State::new(&recipe, rate_hz).map_err(sim_err)?;
        Ok(Simulation {
            recipe,
            rate_hz,
            state: Mutex::new(state),
        })
    }

    /// The simulation `log`'s advances lead to, made again.
    fn replayed(
        recipe: Recipe,
        rate_hz: Option<f64>,
        log: &[(f64, Option<f64>)],
    ) -> PyResult<Self> {
        let mut s = Self::make(recipe, rate_hz)?;
        for &(t, u) in log {
            owned(&mut s.state).advance(t, u).map_err(sim_err)?;
        }
        Ok(s)
    }

    /// The arguments of [`Simulation::_replay`] that make it again.
    fn state_args<'py>(
        py: Python<'py>,
        recipe: &Recipe,
        rate_hz: Option<f64>,
        log: &[(f64, Option<f64>)],
    ) -> PyResult<Bound<'py, PyTuple>> {
        let params = Params {
            settings: recipe.settings.clone(),
        };
        let o = &recipe.opts;
        let made = (
            params,
            recipe.scenario.name(),
            recipe.scenario.hops(),
            rate_hz,
            o.valve_opening,
            o.rtol,
            o.stiff_rtol,
        );
        (made, log.to_vec()).into_pyobject(py)
    }
}

#[pymethods]
impl Simulation {
    #[new]
    #[pyo3(signature = (params=None, scenario="jump", *, hops=1, rate_hz=Some(1000.0), opening=1.0, rtol=1e-10, stiff_rtol=1e-7))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        params: Option<Bound<'_, Params>>,
        scenario: &str,
        hops: u32,
        rate_hz: Option<f64>,
        opening: f64,
        rtol: f64,
        stiff_rtol: f64,
    ) -> PyResult<Self> {
        let scenario = Scenario::parse(scenario, hops)?;
        let settings = params.map_or_else(Settings::default, |p| p.get().settings.clone());
        let recipe = Recipe {
            settings,
            scenario,
            opts: sim_options(opening, rtol, stiff_rtol),
        };
        Self::make(recipe, rate_hz)
    }

    /// Advances to time `t` (s) with the valve at `opening` (in [-1, 1], held over the
    /// interval) or, with None, under the model's own controller (open at the options'
    /// opening until the push ends). Returns the interval's `samples` (a dict of 1-D numpy
    /// arrays, as a result's trace), its `events` (the reports: switches, takeoffs,
    /// apexes, finished hops with their results), the `located` events (name, time) and
    /// the `status` ("reached", or "ended": the run is over).
    #[pyo3(signature = (t, opening=None))]
    fn advance_to<'py>(
        &mut self,
        py: Python<'py>,
        t: f64,
        opening: Option<f64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        if !t.is_finite() {
            return Err(PyValueError::new_err(format!(
                "t must be a finite time (s), got {t}"
            )));
        }
        if let Some(u) = opening {
            check_opening(u).map_err(PyValueError::new_err)?;
        }
        let state = owned(&mut self.state);
        let i = py.detach(|| state.advance(t, opening)).map_err(sim_err)?;
        let d = PyDict::new(py);
        d.set_item("samples", trace_dict(py, &i.samples)?)?;
        d.set_item("events", reports_list(py, &i.reports)?)?;
        let located = PyList::empty(py);
        for (time, name) in &i.located {
            let e = PyDict::new(py);
            e.set_item("time", time)?;
            e.set_item("event", name)?;
            located.append(e)?;
        }
        d.set_item("located", located)?;
        d.set_item(
            "status",
            match i.status {
                Status::Ended => "ended",
                _ => "reached",
            },
        )?;
        Ok(d)
    }

    /// Simulated time (s).
    #[getter]
    fn time(&self) -> f64 {
        locked(&self.state).time()
    }

    /// The state now: one sample (the trace's columns as floats, flags, phase).
    #[getter]
    fn state<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        sample_dict(py, &locked(&self.state).sample())
    }

    /// Accepted integration steps so far.
    #[getter]
    fn steps(&self) -> usize {
        locked(&self.state).steps()
    }

    /// The run is over (the load left, the hops are done, or the leg bottomed out).
    #[getter]
    fn done(&self) -> bool {
        locked(&self.state).ended()
    }

    /// Why the run ended: the last push's end ("separation", "stroke_end",
    /// "valve_cutoff") for the jump; for hops "hops_done", or "bottomed_out" when the
    /// last landing reached the leg's end stop. None while it runs.
    #[getter]
    fn end_reason(&self) -> Option<&'static str> {
        let state = locked(&self.state);
        if !state.ended() {
            return None;
        }
        let hops: Vec<_> = state
            .reports
            .iter()
            .filter_map(|r| match r {
                LegEvent::HopDone(h) => Some(h),
                _ => None,
            })
            .collect();
        let last = hops.last()?;
        Some(match self.recipe.scenario {
            Scenario::Jump => last.takeoff_reason.as_str(),
            Scenario::Hops(_) if last.landing_bottom_extension == Some(0.0) => "bottomed_out",
            Scenario::Hops(n) if hops.len() as u32 >= n => "hops_done",
            Scenario::Hops(_) => "ended",
        })
    }

    /// Every report so far (as `advance_to` gives them).
    #[getter]
    fn events<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        reports_list(py, &locked(&self.state).reports)
    }

    /// "paper" or "compressible": the model the settings selected.
    #[getter]
    fn model(&self) -> &'static str {
        match locked(&self.state).engine {
            Engine::Paper(_) => "paper",
            Engine::Compressible(_) => "compressible",
        }
    }

    #[getter]
    fn params(&self) -> Params {
        Params {
            settings: self.recipe.settings.clone(),
        }
    }

    #[getter]
    fn scenario(&self) -> &'static str {
        self.recipe.scenario.name()
    }

    /// A copy of the state now; `restore` it to continue from here, bit for bit.
    fn snapshot(&self) -> Snapshot {
        Snapshot {
            recipe: self.recipe.clone(),
            rate_hz: self.rate_hz,
            state: Mutex::new(locked(&self.state).clone()),
        }
    }

    /// Back to a snapshot of this simulation (or of one made with the same settings).
    fn restore(&mut self, snapshot: &Bound<'_, Snapshot>) {
        let s = snapshot.get();
        self.recipe = s.recipe.clone();
        self.rate_hz = s.rate_hz;
        *owned(&mut self.state) = locked(&s.state).clone();
    }

    /// A copy that continues on its own (the same as restoring a snapshot).
    fn copy(&self) -> Simulation {
        Simulation {
            recipe: self.recipe.clone(),
            rate_hz: self.rate_hz,
            state: Mutex::new(locked(&self.state).clone()),
        }
    }

    /// The simulation that the advances `log` make from the arguments `made` (of
    /// `Simulation(...)`, in order): how a pickle loads.
    #[staticmethod]
    fn _replay(made: MadeWith<'_>, log: Vec<(f64, Option<f64>)>) -> PyResult<Self> {
        let (params, scenario, hops, rate_hz, opening, rtol, stiff_rtol) = made;
        let recipe = Recipe {
            settings: params.get().settings.clone(),
            scenario: Scenario::parse(&scenario, hops)?,
            opts: sim_options(opening, rtol, stiff_rtol),
        };
        Self::replayed(recipe, rate_hz, &log)
    }

    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyTuple>> {
        let py = slf.py();
        let me = slf.borrow();
        let f = slf.get_type().getattr("_replay")?;
        let args = Self::state_args(py, &me.recipe, me.rate_hz, &locked(&me.state).log)?;
        (f, args).into_pyobject(py)
    }

    fn __repr__(&self) -> String {
        format!(
            "Simulation(scenario={:?}, model={:?}, t={} s, done={})",
            self.recipe.scenario.name(),
            self.model(),
            locked(&self.state).time(),
            locked(&self.state).ended()
        )
    }
}

#[pymethods]
impl Snapshot {
    /// Simulated time of the snapshot (s).
    #[getter]
    fn time(&self) -> f64 {
        locked(&self.state).time()
    }

    /// Pickle: `Simulation.snapshot` of the simulation this is a snapshot of (which
    /// pickles as its settings and advances).
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyTuple>> {
        let py = slf.py();
        let me = slf.get();
        let sim = Simulation {
            recipe: me.recipe.clone(),
            rate_hz: me.rate_hz,
            state: Mutex::new(locked(&me.state).clone()),
        };
        let f = py.get_type::<Simulation>().getattr("snapshot")?;
        (f, (sim,)).into_pyobject(py)
    }
}
