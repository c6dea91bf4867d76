//! The engine of `hopper_actuator.gym.HopperEnv`: the vertical leg as a live run
//! ([`LiveRun`], the one the node's external control drives), stepped one control period
//! per action, with the episode's bookkeeping (hops, apexes, supply energy, the reward,
//! the ends) in Rust so that a step costs little more than the period's simulation.

use hopper_actuator::params::leg::Orientation;
use hopper_actuator::params::table::Settings;
use hopper_actuator::scenario::live_run::LiveRun;
use hopper_actuator::sim::options::SimOptions;
use hopper_actuator::sim::outcome::{HopSample, Phase};
use numpy::{PyArray1, PyReadonlyArray1};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::phase_code;
use crate::params::Params;

/// What a step returns: (observation, reward, terminated, info).
type Step<'py> = (Bound<'py, PyArray1<f64>>, f64, bool, Bound<'py, PyDict>);

/// Observation entries, in order (SI).
pub const OBSERVATION: [&str; 8] = [
    "position_m",
    "velocity_m_per_s",
    "p_a_Pa",
    "p_b_Pa",
    "p_gas_Pa",
    "height_m",
    "body_velocity_m_per_s",
    "phase",
];

fn observation(s: &HopSample) -> [f64; 8] {
    let x = &s.sample;
    [
        x.position,
        x.velocity,
        x.p_a,
        x.p_b,
        x.p_gas,
        s.height,
        s.body_velocity,
        f64::from(phase_code(s.phase)),
    ]
}

/// The reward's settings: per finished hop,
/// `-height_weight * |apex - target| / target - energy_weight * E / (m g target)`,
/// E the supply energy since the last hop ended (J), m the load (kg).
#[derive(Debug, Clone, Copy)]
struct Reward {
    target: f64,
    height_weight: f64,
    energy_weight: f64,
}

/// One episode of the vertical leg.
// Unsendable: an environment is stepped by the thread that made it (no lock per step).
#[pyclass(name = "EnvCore", module = "hopper_actuator._native", unsendable)]
pub struct EnvCore {
    run: LiveRun,
    reward: Reward,
    max_hops: u32,
    /// m*g*target (J): the energy term's scale.
    energy_scale: f64,
    hops: u32,
    /// In flight since a takeoff: the takeoff's body height and the highest since (m).
    flight: Option<(f64, f64, f64)>,
    /// Supply energy when the last hop ended (J).
    supply_at_hop: f64,
    last_phase: Phase,
}

/// An action as the valve opening: a float, or the first entry of a float32/float64
/// array.
fn opening_of(a: &Bound<'_, PyAny>) -> PyResult<f64> {
    if let Ok(x) = a.extract::<PyReadonlyArray1<'_, f32>>() {
        return x
            .as_slice()?
            .first()
            .map(|v| f64::from(*v))
            .ok_or_else(empty);
    }
    if let Ok(x) = a.extract::<PyReadonlyArray1<'_, f64>>() {
        return x.as_slice()?.first().copied().ok_or_else(empty);
    }
    a.extract::<f64>()
}

fn empty() -> PyErr {
    PyValueError::new_err("the action is an empty array")
}

#[pymethods]
impl EnvCore {
    /// The episode of `params` on the vertical leg (leg.orientation is set so) with
    /// control period `control_period` (s).
    #[new]
    #[pyo3(signature = (params, control_period=1e-3, *, target_height=0.03, max_hops=5, height_weight=1.0, energy_weight=0.01))]
    fn new(
        params: Bound<'_, Params>,
        control_period: f64,
        target_height: f64,
        max_hops: u32,
        height_weight: f64,
        energy_weight: f64,
    ) -> PyResult<Self> {
        if !(control_period.is_finite() && control_period > 0.0) {
            return Err(PyValueError::new_err(format!(
                "control_period must be a finite time > 0 s, got {control_period}"
            )));
        }
        if !(target_height.is_finite() && target_height > 0.0) {
            return Err(PyValueError::new_err(format!(
                "target_height must be a finite height > 0 m, got {target_height}"
            )));
        }
        if max_hops == 0 {
            return Err(PyValueError::new_err("max_hops must be >= 1"));
        }
        let mut s: Settings = params.get().settings.clone();
        s.leg.orientation = Orientation::Vertical;
        let run = LiveRun::new(&s, 1.0 / control_period, &SimOptions::default())
            .map_err(PyValueError::new_err)?;
        let energy_scale = s.actuator.load.mass * s.leg.gravity * target_height;
        Ok(EnvCore {
            last_phase: run.sample().phase,
            run,
            reward: Reward {
                target: target_height,
                height_weight,
                energy_weight,
            },
            max_hops,
            energy_scale,
            hops: 0,
            flight: None,
            supply_at_hop: 0.0,
        })
    }

    /// The observation now: position (m), velocity (m/s), p_a, p_b, p_gas (Pa), body
    /// height (m) and velocity (m/s), phase (0 stance, 1 flight, 2 landing).
    fn observe<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &observation(&self.run.sample()))
    }

    /// One control period with the valve at `action` (in [-1, 1]): (observation,
    /// reward, terminated, info). A finished hop adds `hop`, `apex_height_m`,
    /// `supply_energy_J` to info; an episode ends after `max_hops` hops, on a fall (the
    /// leg lands onto its bottom stop or the piston goes below it: info `fall`) or a refusal (an opening out of
    /// range or a failed period: info `refused` with the reason).
    fn step<'py>(&mut self, py: Python<'py>, action: &Bound<'py, PyAny>) -> PyResult<Step<'py>> {
        let info = PyDict::new(py);
        let u = opening_of(action)?;
        // A period is about a microsecond: the GIL is kept (releasing it costs a fair part of that).
        let out = match self.run.step(u) {
            Ok(out) => out,
            Err(reason) => {
                info.set_item("refused", reason)?;
                return Ok((self.observe(py), 0.0, true, info));
            }
        };
        let s = out.sample;
        if let Some((t, _)) = out.takeoffs.last() {
            let h = &t.hops[0];
            self.flight = Some((
                h.takeoff_height,
                s.height.max(h.takeoff_height),
                h.takeoff_velocity,
            ));
        }
        let mut reward = 0.0;
        let mut terminated = false;
        match (self.flight, s.phase) {
            (Some((z0, top, v0)), Phase::Flight) => self.flight = Some((z0, top.max(s.height), v0)),
            (Some((z0, top, v0)), _) => {
                // The flight is over: the hop's apex (the highest sampled height) and the
                // supply it cost.
                self.flight = None;
                self.hops += 1;
                let apex = top.max(s.height) - z0;
                let (supply, _) = self.run.energy();
                let e = supply - self.supply_at_hop;
                self.supply_at_hop = supply;
                let r = &self.reward;
                reward = -r.height_weight * (apex - r.target).abs() / r.target
                    - r.energy_weight * e / self.energy_scale;
                info.set_item("hop", self.hops)?;
                info.set_item("apex_height_m", apex)?;
                info.set_item("supply_energy_J", e)?;
                info.set_item("takeoff_velocity_m_per_s", v0)?;
                terminated = self.hops >= self.max_hops;
            }
            _ => {}
        }
        // A fall: the body comes down onto the leg's bottom stop, or the piston is
        // pulled below it.
        let landed_on_stop = self.last_phase != Phase::Stance && s.phase != Phase::Flight;
        if s.sample.position < 0.0 || (landed_on_stop && s.sample.position <= 0.0) {
            info.set_item("fall", true)?;
            terminated = true;
        }
        self.last_phase = s.phase;
        let obs = PyArray1::from_slice(py, &observation(&s));
        Ok((obs, reward, terminated, info))
    }

    /// Simulated time (s).
    #[getter]
    fn time(&self) -> f64 {
        self.run.time()
    }

    /// Hops finished.
    #[getter]
    fn hops(&self) -> u32 {
        self.hops
    }

    /// Supply energy so far (J).
    #[getter]
    fn supply_energy(&self) -> f64 {
        self.run.energy().0
    }

    /// "paper" or "compressible".
    #[getter]
    fn model(&self) -> &'static str {
        if self.run.is_compressible() {
            "compressible"
        } else {
            "paper"
        }
    }

    #[classattr]
    fn observation_names() -> Vec<&'static str> {
        OBSERVATION.to_vec()
    }
}
