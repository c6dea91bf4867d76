//! The one entry that builds a leg simulation: raw settings and options in
//! ([`Build::new`], [`Build::actuator_only`], [`Build::from_settings`]), checked once
//! (the parameter table's ranges and cross-field rules, [`crate::params::table`], and
//! [`SimOptions::check`]), one checked value out that every scenario takes: the jump, the
//! hops, the shooting controller, the live run, the optimisers, the FMU. Here, and only
//! here, the leg model is chosen ([`LegModel::of`]: the paper model on DOP853 or the
//! compressible one on RODAS3) and [`Simulation::new`] is called for a leg.

use crate::params::actuator::ActuatorParams;
use crate::params::leg::LegParams;
use crate::params::table::{check_actuator, Settings, Strictness};
use crate::sim::compressible_leg::{self as comp, CompressibleLeg};
use nalgebra::SVector;

use crate::numerics::stepper::{StepControl, Stepper};
use crate::sim::driver::{Frozen, Simulation};
use crate::sim::hybrid::HybridModel;
use crate::sim::options::SimOptions;
use crate::sim::paper_leg::{self, PaperLeg};
use crate::sim::SimError;

/// The paper-fidelity leg on its DOP853 stepper.
pub type PaperSim = Simulation<PaperLeg, paper_leg::LegStepper, { paper_leg::N }, { paper_leg::K }>;
/// The compressible leg on its RODAS3 stepper.
pub type CompressibleSim = Simulation<CompressibleLeg, comp::LegStepper, { comp::N }, { comp::K }>;

/// Which leg model the settings need.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LegModel {
    /// The paper's equations: incompressible oil, massless piston and leg.
    Paper,
    /// Pressure states: any `fidelity.*` effect, gas heat exchange or seal friction.
    Compressible,
}

impl LegModel {
    /// The one choice of model: compressible with any `fidelity` effect, the gas's heat
    /// exchange (a connected accumulator with `thermal_time_constant` > 0) or seal
    /// friction (`coulomb_friction` or `stribeck_friction` > 0); the paper's otherwise.
    pub fn of(p: &ActuatorParams) -> LegModel {
        let a = &p.accumulator;
        let c = &p.cylinder;
        if p.fidelity.any_enabled()
            || (a.enabled && a.thermal_time_constant > 0.0)
            || c.coulomb_friction > 0.0
            || c.stribeck_friction > 0.0
        {
            LegModel::Compressible
        } else {
            LegModel::Paper
        }
    }

    /// "paper" or "compressible", as the JSON outputs name it.
    pub fn name(self) -> &'static str {
        match self {
            LegModel::Paper => "paper",
            LegModel::Compressible => "compressible",
        }
    }
}

/// A leg simulation on the model the settings select.
#[derive(Debug, Clone)]
pub enum Engine {
    Paper(Box<PaperSim>),
    Compressible(Box<CompressibleSim>),
}

/// How a leg run starts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Start {
    /// Hop cycles the controller runs (`u32::MAX`: no end).
    pub hops: u32,
    /// The controller's cutoff velocity for the first push (m/s); `None` = full effort.
    pub v_cut: Option<f64>,
    /// Trace sample rate (Hz); `None` records no trace.
    pub sample_rate: Option<f64>,
    /// Track the peaks (else as [`SimOptions::peaks`] says).
    pub peaks: bool,
    /// Refuse a push that cannot lift the load ([`SimError::NoMotion`]).
    pub needs_motion: bool,
}

/// Settings and options that have passed every check, and the model they select.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Build {
    params: ActuatorParams,
    leg: LegParams,
    opts: SimOptions,
    model: LegModel,
}

impl Build {
    /// The actuator on `leg`, raw values from the library (the scenarios' functions):
    /// each value in its model domain, the model's cross-field rules (the leg's against
    /// the cylinder included) and the options ([`Strictness::Model`]).
    pub fn new(
        params: &ActuatorParams,
        leg: &LegParams,
        opts: &SimOptions,
    ) -> Result<Self, SimError> {
        check_actuator(params, Some(leg), Strictness::Model)?;
        Self::checked(params, leg, opts)
    }

    /// The actuator without a leg of its own (the paper's jump), as [`Build::new`]; the
    /// leg models run on the default (horizontal) leg.
    pub fn actuator_only(params: &ActuatorParams, opts: &SimOptions) -> Result<Self, SimError> {
        check_actuator(params, None, Strictness::Model)?;
        Self::checked(params, &LegParams::default(), opts)
    }

    /// User-facing settings of the actuator alone (the FMUs, which have no `leg.*`
    /// parameter): every table range and rule ([`Strictness::Settings`]), and `opts`.
    pub fn from_actuator_settings(
        params: &ActuatorParams,
        opts: &SimOptions,
    ) -> Result<Self, SimError> {
        check_actuator(params, None, Strictness::Settings)?;
        Self::checked(params, &LegParams::default(), opts)
    }

    /// Everything a parameter file or the node's parameters set ([`Settings::validate`]),
    /// with `opts`: the live run.
    pub fn from_settings(s: &Settings, opts: &SimOptions) -> Result<Self, SimError> {
        s.validate()?;
        Self::checked(&s.actuator, &s.leg, opts)
    }

    fn checked(
        params: &ActuatorParams,
        leg: &LegParams,
        opts: &SimOptions,
    ) -> Result<Self, SimError> {
        opts.check()?;
        Ok(Build {
            params: *params,
            leg: *leg,
            opts: *opts,
            model: LegModel::of(params),
        })
    }

    pub fn params(&self) -> &ActuatorParams {
        &self.params
    }
    pub fn leg(&self) -> &LegParams {
        &self.leg
    }
    pub fn opts(&self) -> &SimOptions {
        &self.opts
    }
    pub fn model(&self) -> LegModel {
        self.model
    }

    /// The same checked build with other settings of the accumulator's (volume m^3,
    /// precharge Pa) or without it, re-checked: what the optimisers and the baseline vary.
    pub fn with_params(&self, params: &ActuatorParams) -> Result<Self, SimError> {
        check_actuator(params, None, Strictness::Model)?;
        Ok(Build {
            params: *params,
            model: LegModel::of(params),
            ..*self
        })
    }

    /// The same build without the accumulator (a check it passed still holds).
    pub fn without_accumulator(&self) -> Self {
        let params = self.params.without_accumulator();
        Build {
            params,
            model: LegModel::of(&params),
            ..*self
        }
    }

    /// The same build recording no trace.
    pub fn untraced(&self) -> Self {
        let mut b = *self;
        b.opts.sample_rate = None;
        b
    }

    /// The same build for a run that reads only its takeoff: no trace, no peaks.
    pub fn takeoff_only(&self) -> Self {
        let mut b = self.untraced();
        b.opts.peaks = false;
        b
    }

    /// The controller's run: `hops` from rest at the options' opening, traced at their
    /// rate, peaks as they say, a push that cannot lift the load refused.
    pub fn controlled(&self, hops: u32, v_cut: Option<f64>) -> Start {
        Start {
            hops,
            v_cut,
            sample_rate: self.opts.sample_rate,
            peaks: self.opts.peaks,
            needs_motion: true,
        }
    }

    /// The paper-fidelity leg at rest at the start of its first push, the valve at
    /// `opening`.
    pub fn paper(&self, start: Start, opening: f64) -> Result<PaperSim, SimError> {
        let o = &self.opts;
        let model = PaperLeg::new(&self.params, &self.leg, start.hops, opening);
        let (y, ctx, push) = model.initial(start.v_cut);
        if start.needs_motion && push <= 0.0 {
            return Err(SimError::NoMotion(push));
        }
        let stepper = model.stepper(o.rtol, o.paper_max_step);
        let mut sim = Simulation::new(model, y, ctx, stepper, start.sample_rate);
        if !start.peaks {
            sim.without_peaks();
        }
        Ok(sim)
    }

    /// The compressible leg at rest at the start of its first push, the valve at
    /// `opening`.
    pub fn compressible(&self, start: Start, opening: f64) -> Result<CompressibleSim, SimError> {
        let o = &self.opts;
        let model = CompressibleLeg::new(&self.params, &self.leg, start.hops, opening)?;
        if start.needs_motion {
            let stall = model.stall_margin();
            if stall <= 0.0 {
                return Err(SimError::NoMotion(stall));
            }
        }
        let (y, ctx) = model.initial(start.v_cut);
        let stepper = model.stepper(o.stiff_rtol, o.max_step);
        let mut sim = Simulation::new(model, y, ctx, stepper, start.sample_rate);
        if !start.peaks {
            sim.without_peaks();
        }
        Ok(sim)
    }

    /// The leg under an external valve command from t = 0 (the live run, the FMU): at
    /// rest at x = 0, the valve at `u`, no trace, peaks tracked, on the selected model.
    /// The controller's push opening only seeds it; the command overrides it.
    pub fn external(&self, hops: u32, u: f64) -> Result<Engine, SimError> {
        let start = Start {
            hops,
            v_cut: None,
            sample_rate: None,
            peaks: true,
            needs_motion: false,
        };
        Ok(match self.model {
            LegModel::Paper => {
                let mut sim = self.paper(start, 1.0)?;
                sim.set_valve(Some(u));
                Engine::Paper(Box::new(sim))
            }
            LegModel::Compressible => {
                let mut sim = self.compressible(start, 1.0)?;
                sim.set_valve(Some(u));
                Engine::Compressible(Box::new(sim))
            }
        })
    }
}

/// A leg's run continued from (t, y, ctx) as a new simulation, its peaks from there and
/// no trace: the live run's next push where the jump's run would have ended.
pub fn resumed<M, S, const N: usize, const K: usize>(
    model: M,
    t: f64,
    y: SVector<f64, N>,
    ctx: M::Ctx,
    stepper: S,
) -> Simulation<M, S, N, K>
where
    M: HybridModel<N, K> + Clone,
    S: StepControl<N> + for<'a> Stepper<N, Frozen<'a, M, N, K>>,
{
    let mut next = Simulation::new(model, y, ctx, stepper, None);
    next.without_trace();
    next.resume_at(t, y, |_, _| {});
    next
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn which_settings_need_the_compressible_model() {
        let p = ActuatorParams::default();
        assert_eq!(LegModel::of(&p), LegModel::Paper);
        let mut f = p;
        f.fidelity.compressibility.enabled = true;
        assert_eq!(LegModel::of(&f), LegModel::Compressible);
        let mut t = p;
        t.accumulator.thermal_time_constant = 3.0;
        assert_eq!(LegModel::of(&t), LegModel::Compressible);
        // No gas, no heat exchange.
        assert_eq!(LegModel::of(&t.without_accumulator()), LegModel::Paper);
        let seal: [fn(&mut ActuatorParams); 2] = [
            |p| p.cylinder.coulomb_friction = 50.0,
            |p| p.cylinder.stribeck_friction = 50.0,
        ];
        for set in seal {
            let mut s = p;
            set(&mut s);
            assert_eq!(LegModel::of(&s), LegModel::Compressible);
            assert!(check_actuator(&s, None, Strictness::Settings).is_ok());
        }
        // The velocities alone switch nothing on.
        let mut v = p;
        v.cylinder.stribeck_velocity = 0.5;
        v.cylinder.friction_smoothing_velocity = 0.9;
        assert_eq!(LegModel::of(&v), LegModel::Paper);
        assert!(check_actuator(&v, None, Strictness::Settings).is_ok());
    }

    /// Bad options and the one message every path gives for each.
    fn bad_options() -> Vec<(SimOptions, &'static str)> {
        let o = SimOptions::default();
        vec![
            (
                SimOptions { rtol: 0.1, ..o },
                "invalid options: rtol must be in (0, 1e-2), got 0.1",
            ),
            (
                SimOptions {
                    stiff_rtol: f64::NAN,
                    ..o
                },
                "invalid options: stiff_rtol must be in (0, 1e-2), got NaN",
            ),
            (
                SimOptions {
                    valve_opening: 0.0,
                    ..o
                },
                "invalid options: valve opening must be in (0, 1], got 0",
            ),
            (
                SimOptions {
                    valve_opening: 1.5,
                    ..o
                },
                "invalid options: valve opening must be in (0, 1], got 1.5",
            ),
            (
                o.with_rate(2e7),
                "invalid options: sample rate must be in (0, 10 MHz], got 20000000 Hz",
            ),
        ]
    }

    #[test]
    fn every_builder_refuses_the_same_bad_options() {
        let p = ActuatorParams::default();
        for (o, text) in bad_options() {
            let all = [
                Build::new(&p, &LegParams::default(), &o),
                Build::actuator_only(&p, &o),
                Build::from_actuator_settings(&p, &o),
                Build::from_settings(&Settings::default(), &o),
            ];
            for b in all {
                assert_eq!(b.unwrap_err().to_string(), text);
            }
        }
        assert!(Build::new(&p, &LegParams::default(), &SimOptions::default()).is_ok());
    }

    /// The jump, the hops (run, stopped, checked against a target), the optimisers and
    /// the live run, on either model and leg, refuse each bad option with its message.
    #[test]
    fn every_scenario_refuses_the_same_bad_options() {
        use crate::params::leg::Orientation;
        use crate::scenario::{hop, jump, live_run::LiveRun, optimize};
        use crate::sim::leg::Target;
        let mut vertical = Settings::default();
        vertical.leg.orientation = Orientation::Vertical;
        let mut compressible = vertical.clone();
        compressible.actuator.fidelity.compressibility.enabled = true;
        for s in [Settings::default(), vertical, compressible] {
            let (p, leg) = (&s.actuator, &s.leg);
            for (o, text) in bad_options() {
                let opt = optimize::OptimizeOptions::default();
                let got = [
                    jump::simulate(p, &o).map(|_| ()).unwrap_err().to_string(),
                    jump::simulate_with_baseline(p, &o)
                        .map(|_| ())
                        .unwrap_err()
                        .to_string(),
                    hop::simulate_hops(p, leg, Target::MaxEffort, 1, &o)
                        .map(|_| ())
                        .unwrap_err()
                        .to_string(),
                    hop::stop_hops(p, leg, Target::MaxEffort, 1, &o, 0.01)
                        .map(|_| ())
                        .unwrap_err()
                        .to_string(),
                    hop::check_target(p, leg, Target::Velocity(0.5), &o).unwrap_err(),
                    optimize::optimal_precharge(p, 40e-6, &o, &opt)
                        .map(|_| ())
                        .unwrap_err()
                        .to_string(),
                    optimize::sweep(p, &[40e-6], &[50e5], &o)
                        .map(|_| ())
                        .unwrap_err()
                        .to_string(),
                ];
                for (i, g) in got.iter().enumerate() {
                    assert_eq!(g, text, "path {i}");
                }
                // The live run names its refusals itself, as the parameter services do.
                let live = LiveRun::new(&s, 1000.0, &o).map(|_| ()).unwrap_err();
                assert_eq!(Some(live.as_str()), text.strip_prefix("invalid options: "));
            }
        }
    }

    /// A bad parameter is refused with one message on the library's paths, and the
    /// settings' paths (the live run, the FMU's build) give the table's for a rule.
    #[test]
    fn every_path_refuses_the_same_bad_parameters() {
        use crate::scenario::{hop, jump, live_run::LiveRun};
        use crate::sim::leg::Target;
        let o = SimOptions::default();
        let mut s = Settings::default();
        s.actuator.cylinder.rod_diameter = s.actuator.cylinder.piston_diameter;
        let text = "invalid parameters: cylinder.rod_diameter (0.025 m) must be smaller than \
                    cylinder.piston_diameter (0.025 m)";
        let (p, leg) = (&s.actuator, &s.leg);
        let got = [
            jump::simulate(p, &o).map(|_| ()).unwrap_err().to_string(),
            hop::simulate_hops(p, leg, Target::MaxEffort, 1, &o)
                .map(|_| ())
                .unwrap_err()
                .to_string(),
            Build::from_actuator_settings(p, &o)
                .unwrap_err()
                .to_string(),
        ];
        for g in got {
            assert_eq!(g, text);
        }
        // The live run names its refusals itself, as the parameter services do.
        let live = LiveRun::new(&s, 1000.0, &o).map(|_| ()).unwrap_err();
        assert_eq!(
            Some(live.as_str()),
            text.strip_prefix("invalid parameters: ")
        );
        // A value outside a physical bound: the table's range, on every path.
        let mut a = ActuatorParams::default();
        a.fidelity.compressibility.enabled = true;
        a.fidelity.compressibility.air_fraction = 0.3;
        let text = "invalid parameters: fidelity.compressibility.air_fraction = 0.3  is out of \
                    range [0, 0.2] ";
        assert_eq!(jump::simulate(&a, &o).unwrap_err().to_string(), text);
        assert_eq!(
            Build::from_actuator_settings(&a, &o)
                .unwrap_err()
                .to_string(),
            text
        );
        let mut t = Settings::default();
        let err = t
            .set_all(&[(
                "fidelity.compressibility.air_fraction".into(),
                crate::params::table::ParamValue::Double(0.3),
            )])
            .unwrap_err();
        assert_eq!(format!("invalid parameters: {err}"), text);
    }
}
