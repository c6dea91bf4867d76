//! One FMU instance: the FMI 3.0 co-simulation state machine around the engine
//! ([`hopper_actuator::sim::driver::Simulation`]), in plain Rust (the C ABI in [`crate::abi`] only
//! converts). Every refusal is an `Err` with the reason, which the ABI logs and turns
//! into `fmi3Error`; a refused value changes nothing.

use hopper_actuator::model::compressible_actuator::{self as cm, idx as cidx};
use hopper_actuator::numerics::dopri5::Dopri5;
use hopper_actuator::numerics::rosenbrock::Rosenbrock;
use hopper_actuator::params::table::{ParamValue, Settings};
use hopper_actuator::scenario::build::{Build, Engine, LegModel};
use hopper_actuator::sim::driver::{Simulation, Status};
use hopper_actuator::sim::hybrid::HybridModel;
use hopper_actuator::sim::options::SimOptions;
use hopper_actuator::sim::outcome::{EnergyAudit, Sample};
use hopper_actuator::sim::outcome::{Hop, LegEvent, Phase};
use hopper_actuator::sim::SimError;

use crate::force::{self, ForceElement};
use crate::force_compressible::{self as fc, CompressibleForce};
use crate::variables::{variables, Causality, Input, Role, Type, Values, Var, Variant};

type FSim = Simulation<ForceElement, Dopri5<{ force::N }>, { force::N }, { force::K }>;
type FCSim = Simulation<CompressibleForce, Rosenbrock<{ cm::N }, { cm::ND }>, { cm::N }, { fc::K }>;

/// What a variant runs: the leg with its load (variant 1, the core's [`Engine`], built by
/// [`Build`]) or the force element (variant 2), each on the model [`LegModel::of`] selects.
#[derive(Debug, Clone)]
enum Running {
    Leg(Engine),
    Force(Box<FSim>),
    ForceCompressible(Box<FCSim>),
}

/// The FMI states an instance can be in (FMI 3.0 section 4.3 for co-simulation).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    Instantiated,
    Configuration,
    Initialization,
    Step,
    Terminated,
    /// A doStep failed: only reset, setFMUState and freeInstance help.
    Failed,
}

/// The input values (u, x, v).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Inputs {
    pub u: f64,
    pub x: f64,
    pub v: f64,
}

/// One doStep as it was called, for [`Instance::serialize`]: the engine replays them.
#[derive(Debug, Clone, Copy, PartialEq)]
struct StepCall {
    t: f64,
    h: f64,
    inputs: Inputs,
}

#[derive(Debug, Clone)]
pub struct Instance {
    pub variant: Variant,
    pub mode: Mode,
    vars: Vec<Var>,
    settings: Settings,
    inputs: Inputs,
    time: f64,
    engine: Option<Running>,
    /// The push's end (variant 1), once it happened.
    takeoff: Option<Hop>,
    /// Variant 1's outputs frozen at the push's end.
    frozen: Option<Vec<f64>>,
    steps: Vec<StepCall>,
    /// Wall-clock time spent in doStep (s) and doStep calls, for the speed report.
    pub step_seconds: f64,
    pub step_calls: u64,
    /// Messages for the importer's logger (warnings), taken by [`Instance::take_notices`].
    notices: Vec<Notice>,
    /// The end stops' clamp has been said (once per instance).
    end_stop_said: bool,
    /// doSteps whose x met an end stop (clamped), and the largest distance clamped (m).
    pub end_stop_steps: u64,
    pub end_stop_max_overshoot: f64,
}

/// A warning for the importer's logger; `key` names its kind, which the ABI says once per
/// instance.
#[derive(Debug, Clone, PartialEq)]
pub struct Notice {
    pub key: &'static str,
    pub message: String,
}

/// How far outside [0, cylinder.stroke] the input x may lie and still meet the end stop
/// (m): min(1 mm, 10 % of the stroke). A master's position passes the stroke by its
/// integrator's rounding (1e-9 m) or by the penetration F/k of a compliant end stop: the
/// stall force p_s*A_a = 10.3 kN on a 1e7 N/m stop, 1 mm. Clamping 1 mm moves chamber A's
/// volume by A_a*1 mm = 4.9e-7 m^3, what the zero-order hold of x misses anyway at 1 m/s
/// and 1 ms steps, so the clamp adds nothing beyond the coupling's own error. 10 % of the
/// stroke caps it on short cylinders (0.1 mm on a 1 mm stroke). Further out the mechanical
/// side has no end stop (or has run away): an error, for its modeller to fix.
pub fn end_stop_tolerance(stroke: f64) -> f64 {
    (1e-3f64).min(0.1 * stroke)
}

fn sim_err(e: SimError) -> String {
    e.to_string()
}

impl Instance {
    pub fn new(variant: Variant) -> Self {
        let vars = variables(variant);
        let mut settings = Settings::default();
        for v in &vars {
            if let (Role::Param(p), Some(s)) = (v.role, v.start) {
                let value = match v.ty {
                    Type::Float64 => ParamValue::Double(s),
                    Type::Boolean => ParamValue::Bool(s != 0.0),
                };
                settings
                    .set_one(p.name, &value)
                    .expect("start values are in range");
            }
        }
        let start = |which| {
            vars.iter()
                .find(|v| matches!(v.role, Role::Input(i) if i == which))
                .and_then(|v| v.start)
                .unwrap_or(0.0)
        };
        let inputs = Inputs {
            u: start(Input::Opening),
            x: start(Input::Position),
            v: start(Input::Velocity),
        };
        Instance {
            variant,
            mode: Mode::Instantiated,
            vars,
            settings,
            inputs,
            time: 0.0,
            engine: None,
            takeoff: None,
            frozen: None,
            steps: Vec::new(),
            step_seconds: 0.0,
            step_calls: 0,
            notices: Vec::new(),
            end_stop_said: false,
            end_stop_steps: 0,
            end_stop_max_overshoot: 0.0,
        }
    }

    /// The warnings since the last call, for the importer's logger.
    pub fn take_notices(&mut self) -> Vec<Notice> {
        std::mem::take(&mut self.notices)
    }

    /// The piston position the hydraulics see for the input `x`: x itself inside
    /// [0, cylinder.stroke]; the end stop it meets within [`end_stop_tolerance`] outside
    /// (the cylinder's ends stop the piston; the chamber volumes are those at the stop,
    /// the velocity stays the mechanical side's); refused further out, naming the value.
    pub fn end_stop(&self, x: f64) -> Result<f64, String> {
        let stroke = self.settings.actuator.cylinder.stroke;
        let tol = end_stop_tolerance(stroke);
        let at = x.clamp(0.0, stroke);
        // (As stroke + tol, not x - stroke > tol: x = 0.101 on a 0.1 m stroke is 1 mm out.)
        if !(x >= -tol && x <= stroke + tol) {
            let x = num(x);
            return Err(format!(
                "input x = {x} m is outside the stroke [0, {stroke}] m by more than the end \
                 stops' tolerance of {tol} m (min(1 mm, 10 % of cylinder.stroke)): the \
                 mechanical side's piston must stop at the cylinder's ends"
            ));
        }
        Ok(at)
    }

    /// [`Instance::end_stop`] for the held input, with the notice (once) when it clamps.
    fn engine_position(&mut self) -> Result<f64, String> {
        let x = self.inputs.x;
        let at = self.end_stop(x)?;
        if at != x && !self.end_stop_said {
            self.end_stop_said = true;
            let stroke = self.settings.actuator.cylinder.stroke;
            self.notices.push(Notice {
                key: END_STOP,
                message: format!(
                    "input x = {} m is {:.3e} m outside the stroke [0, {stroke}] m: the piston \
                     meets its end stop, the hydraulics run at x = {at} m (v as given). \
                     Positions up to {} m (min(1 mm, 10 % of cylinder.stroke)) outside the \
                     stroke are clamped so, further ones are refused; said once",
                    num(x),
                    (x - at).abs(),
                    end_stop_tolerance(stroke)
                ),
            });
        }
        Ok(at)
    }

    pub fn settings(&self) -> &Settings {
        &self.settings
    }

    fn var(&self, vr: u32, ty: Type) -> Result<&Var, String> {
        let v = self
            .vars
            .iter()
            .find(|v| v.vr == vr)
            .ok_or_else(|| format!("no variable has value reference {vr}"))?;
        if v.ty != ty {
            return Err(format!("{} is a {:?} variable, not {:?}", v.name, v.ty, ty));
        }
        Ok(v)
    }

    // ------------------------------------------------------------------ state machine

    pub fn enter_configuration_mode(&mut self) -> Result<(), String> {
        self.expect(&[Mode::Instantiated], "enterConfigurationMode")?;
        self.mode = Mode::Configuration;
        Ok(())
    }

    pub fn exit_configuration_mode(&mut self) -> Result<(), String> {
        self.expect(&[Mode::Configuration], "exitConfigurationMode")?;
        self.mode = Mode::Instantiated;
        Ok(())
    }

    pub fn enter_initialization_mode(&mut self, start_time: f64) -> Result<(), String> {
        self.expect(&[Mode::Instantiated], "enterInitializationMode")?;
        if start_time != 0.0 {
            return Err(format!(
                "the jump starts at rest at t = 0; startTime = {start_time} s is not supported"
            ));
        }
        self.mode = Mode::Initialization;
        Ok(())
    }

    pub fn exit_initialization_mode(&mut self) -> Result<(), String> {
        self.expect(&[Mode::Initialization], "exitInitializationMode")?;
        self.build()?;
        self.mode = Mode::Step;
        Ok(())
    }

    pub fn terminate(&mut self) -> Result<(), String> {
        self.expect(&[Mode::Step, Mode::Failed], "terminate")?;
        self.mode = Mode::Terminated;
        Ok(())
    }

    /// Back to the state right after instantiation, every value at its start value.
    pub fn reset(&mut self) {
        *self = Instance::new(self.variant);
    }

    fn expect(&self, allowed: &[Mode], call: &str) -> Result<(), String> {
        if allowed.contains(&self.mode) {
            Ok(())
        } else {
            Err(format!(
                "{call} is not allowed in state {:?} (allowed in {allowed:?})",
                self.mode
            ))
        }
    }

    /// The engine for the current settings and inputs, at t = 0.
    fn build(&mut self) -> Result<(), String> {
        if self.engine.is_some() {
            return Ok(());
        }
        // The actuator's checks, once: the FMUs have no leg (no `leg.*` parameter), so
        // the leg's checks against the cylinder do not apply.
        let b = Build::from_actuator_settings(&self.settings.actuator, &SimOptions::default())
            .map_err(|e| e.detail())?;
        let x = if self.variant == Variant::Force {
            self.engine_position()?
        } else {
            self.inputs.x
        };
        let p = b.params();
        let o = b.opts();
        let u = self.inputs.u;
        let engine = match (self.variant, b.model()) {
            (Variant::Load, _) => Running::Leg(b.external(1, u).map_err(sim_err)?),
            (Variant::Force, LegModel::Compressible) => {
                let model = CompressibleForce::new(p);
                let (mut y, ctx) = model.initial(u);
                CompressibleForce::set_kinematics(&mut y, x, self.inputs.v);
                let stepper = model.stepper(o.stiff_rtol, o.max_step);
                Running::ForceCompressible(Box::new(Simulation::new(model, y, ctx, stepper, None)))
            }
            (Variant::Force, LegModel::Paper) => {
                let model = ForceElement::new(p);
                let (y, mut ctx) = model.initial(u);
                model.set_kinematics(&y, &mut ctx, x, self.inputs.v);
                let stepper = Dopri5::new(
                    hopper_actuator::numerics::control::Tolerances {
                        rtol: o.rtol,
                        atol: force_atol(&model, o.rtol),
                    },
                    o.max_step,
                );
                Running::Force(Box::new(Simulation::new(model, y, ctx, stepper, None)))
            }
        };
        self.engine = Some(engine);
        Ok(())
    }

    // ------------------------------------------------------------------ values

    /// Float64 values by value reference.
    pub fn get_f64(&mut self, vrs: &[u32], out: &mut [f64]) -> Result<(), String> {
        self.get(vrs, out, Type::Float64)
    }

    pub fn get_bool(&mut self, vrs: &[u32], out: &mut [bool]) -> Result<(), String> {
        let mut v = vec![0.0; vrs.len()];
        self.get(vrs, &mut v, Type::Boolean)?;
        for (o, x) in out.iter_mut().zip(v) {
            *o = x != 0.0;
        }
        Ok(())
    }

    fn get(&mut self, vrs: &[u32], out: &mut [f64], ty: Type) -> Result<(), String> {
        if out.len() != vrs.len() {
            return Err(format!(
                "{} values for {} value references",
                out.len(),
                vrs.len()
            ));
        }
        let mut outputs: Option<Vec<f64>> = None;
        for (k, &vr) in vrs.iter().enumerate() {
            let role = self.var(vr, ty)?.role;
            out[k] = match role {
                Role::Time => self.time,
                Role::Input(Input::Opening) => self.inputs.u,
                Role::Input(Input::Position) => self.inputs.x,
                Role::Input(Input::Velocity) => self.inputs.v,
                Role::Param(p) => match p.get(&self.settings) {
                    ParamValue::Double(d) => d,
                    ParamValue::Bool(b) => f64::from(u8::from(b)),
                    other => return Err(format!("{} is {other}, not a number", p.name)),
                },
                Role::Output(i) => {
                    if outputs.is_none() {
                        self.expect(
                            &[Mode::Initialization, Mode::Step, Mode::Terminated],
                            "getting an output",
                        )?;
                        outputs = Some(self.outputs()?);
                    }
                    outputs.as_ref().expect("computed above")[i]
                }
            };
        }
        Ok(())
    }

    pub fn set_f64(&mut self, vrs: &[u32], values: &[f64]) -> Result<(), String> {
        self.set(vrs, values, Type::Float64)
    }

    pub fn set_bool(&mut self, vrs: &[u32], values: &[bool]) -> Result<(), String> {
        let v: Vec<f64> = values.iter().map(|&b| f64::from(u8::from(b))).collect();
        self.set(vrs, &v, Type::Boolean)
    }

    /// Sets all values or none.
    fn set(&mut self, vrs: &[u32], values: &[f64], ty: Type) -> Result<(), String> {
        if values.len() != vrs.len() {
            return Err(format!(
                "{} values for {} value references",
                values.len(),
                vrs.len()
            ));
        }
        // All or none: a refused value puts back what the earlier ones changed.
        // (An engine dropped on the way is built again when next needed.)
        let (settings, inputs) = (self.settings.clone(), self.inputs);
        for (&vr, &x) in vrs.iter().zip(values) {
            if let Err(e) = self.set_one(vr, x, ty) {
                self.settings = settings;
                self.inputs = inputs;
                return Err(e);
            }
        }
        if self.settings != settings {
            // A parameter set during initialization: the engine is built anew.
            self.engine = None;
        }
        Ok(())
    }

    fn set_one(&mut self, vr: u32, x: f64, ty: Type) -> Result<(), String> {
        let var = self.var(vr, ty)?.clone();
        let allowed: &[Mode] = match var.causality {
            Causality::Independent => return Err("time cannot be set".into()),
            Causality::Output => return Err(format!("{} is an output", var.name)),
            Causality::Structural => &[Mode::Instantiated, Mode::Configuration],
            Causality::Parameter => &[Mode::Instantiated, Mode::Initialization],
            Causality::Input => &[Mode::Instantiated, Mode::Initialization, Mode::Step],
        };
        self.expect(allowed, &format!("setting {}", var.name))?;
        match var.role {
            Role::Param(p) => {
                let value = match ty {
                    Type::Float64 => ParamValue::Double(x),
                    Type::Boolean => ParamValue::Bool(x != 0.0),
                };
                self.settings.set_one(p.name, &value)
            }
            Role::Input(which) => {
                if !x.is_finite() {
                    return Err(format!(
                        "input {} = {x} {} must be a finite number",
                        var.name, var.unit
                    ));
                }
                if !(x >= var.min && x <= var.max) {
                    return Err(format!(
                        "input {} = {x} {} is out of range [{}, {}]",
                        var.name, var.unit, var.min, var.max
                    ));
                }
                // The stroke is fixed from initialization's end on: x is checked against it
                // now; before, the stroke may still change, and x is checked when
                // initialization ends.
                if which == Input::Position && self.mode == Mode::Step {
                    self.end_stop(x)?;
                }
                match which {
                    Input::Opening => self.inputs.u = x,
                    Input::Position => self.inputs.x = x,
                    Input::Velocity => self.inputs.v = x,
                }
                if self.mode == Mode::Initialization {
                    self.engine = None;
                }
                Ok(())
            }
            Role::Time | Role::Output(_) => unreachable!("refused above"),
        }
    }

    // ------------------------------------------------------------------ stepping

    /// doStep from `t` by `h`: the engine advances to t + h with the inputs held, its
    /// events located inside the step. Returns whether the push has ended (variant 1).
    pub fn do_step(&mut self, t: f64, h: f64) -> Result<bool, String> {
        self.expect(&[Mode::Step], "doStep")?;
        if !(h.is_finite() && h > 0.0) {
            return Err(format!("communication step size must be > 0, got {h} s"));
        }
        if (t - self.time).abs() > 1e-9 * self.time.abs().max(1.0) {
            return Err(format!(
                "currentCommunicationPoint {t} s is not the FMU's time {} s",
                self.time
            ));
        }
        let call = StepCall {
            t,
            h,
            inputs: self.inputs,
        };
        match self.advance(t + h) {
            Ok(()) => {
                let x = self.inputs.x;
                match self.end_stop(x) {
                    Ok(at) if self.variant == Variant::Force && at != x => {
                        self.end_stop_steps += 1;
                        let d = (x - at).abs();
                        self.end_stop_max_overshoot = self.end_stop_max_overshoot.max(d);
                    }
                    _ => {}
                }
                self.steps.push(call);
                Ok(self.takeoff.is_some())
            }
            Err(e) => {
                self.mode = Mode::Failed;
                Err(e)
            }
        }
    }

    /// Hands the inputs to the engine (the valve command, and variant 2's kinematics),
    /// where they changed: outputs with direct feedthrough see them at once, and the next
    /// doStep holds them.
    fn apply_inputs(&mut self) -> Result<(), String> {
        self.build()?;
        let Inputs { u, v, .. } = self.inputs;
        let x = if self.variant == Variant::Force {
            self.engine_position()?
        } else {
            self.inputs.x
        };
        match self.engine.as_mut().expect("built") {
            Running::Leg(Engine::Paper(sim)) => sim.set_valve(Some(u)),
            Running::Leg(Engine::Compressible(sim)) => sim.set_valve(Some(u)),
            Running::Force(sim) => {
                let (m, y, ctx) = (*sim.model(), *sim.state(), sim.ctx());
                if (ctx.x, ctx.v) != (x, v) {
                    sim.edit(|_, _, ctx| m.set_kinematics(&y, ctx, x, v));
                }
                sim.set_valve(Some(u));
            }
            Running::ForceCompressible(sim) => {
                let y = sim.state();
                if (y[cidx::X], y[cidx::V]) != (x, v) {
                    sim.edit(|_, y, _| CompressibleForce::set_kinematics(y, x, v));
                }
                sim.set_valve(Some(u));
            }
        }
        Ok(())
    }

    fn advance(&mut self, t1: f64) -> Result<(), String> {
        self.apply_inputs()?;
        let u = self.inputs.u;
        let reports = match self.engine.as_mut().expect("built") {
            Running::Leg(Engine::Paper(sim)) => {
                sim.advance_to(t1, Some(u)).map_err(sim_err)?.1.reports
            }
            Running::Leg(Engine::Compressible(sim)) => {
                sim.advance_to(t1, Some(u)).map_err(sim_err)?.1.reports
            }
            Running::Force(sim) => {
                let (status, _) = sim.advance_to(t1, Some(u)).map_err(sim_err)?;
                debug_assert_eq!(status, Status::Reached);
                Vec::new()
            }
            Running::ForceCompressible(sim) => {
                let (status, _) = sim.advance_to(t1, Some(u)).map_err(sim_err)?;
                debug_assert_eq!(status, Status::Reached);
                Vec::new()
            }
        };
        self.time = t1;
        if self.takeoff.is_none() {
            if let Some(h) = reports.iter().find_map(|r| match r {
                LegEvent::HopDone(h) => Some(*h),
                _ => None,
            }) {
                self.takeoff = Some(h);
                self.frozen = Some(self.outputs()?);
            }
        }
        Ok(())
    }

    // ------------------------------------------------------------------ outputs

    /// The output vector of the variant (booleans 0/1).
    pub fn outputs(&mut self) -> Result<Vec<f64>, String> {
        if let Some(f) = &self.frozen {
            return Ok(f.clone());
        }
        self.apply_inputs()?;
        let engine = self.engine.as_ref().expect("built");
        let takeoff = self.takeoff;
        let values = match engine {
            // After the push's end the outputs are those at the separation: the state
            // still is, read in the phase the push ended in.
            Running::Leg(Engine::Paper(sim)) => {
                let (m, y) = (sim.model(), sim.state());
                let mut ctx = sim.ctx().clone();
                ctx.phase = Phase::Stance;
                let o = m.outputs(y, &ctx);
                let (e, _) = m.energy(y, sim.ctx());
                let s = m.sample(sim.time(), y, &o, &ctx).sample;
                load_values(s, o.o.supply_power, 0.0, e, takeoff)
            }
            Running::Leg(Engine::Compressible(sim)) => {
                let (m, y) = (sim.model(), sim.state());
                let mut ctx = sim.ctx().clone();
                ctx.phase = Phase::Stance;
                let o = m.outputs(y, &ctx);
                let (e, _) = m.energy(y, sim.ctx());
                let s = m.sample(sim.time(), y, &o, &ctx).sample;
                load_values(s, o.supply_power, o.seal_force, e, takeoff)
            }
            Running::Force(sim) => {
                let (o, y, m) = (sim.outputs(), sim.state(), sim.model());
                let [supply, tank, throttling] = ForceElement::energies(y);
                Values {
                    s: sim.sample_now(),
                    supply_power: o.supply_power,
                    seal_friction: 0.0,
                    energy: EnergyAudit {
                        supply,
                        tank,
                        throttling,
                        gas_stored: m.gas_energy(y),
                        ..EnergyAudit::default()
                    },
                    takeoff: None,
                }
            }
            Running::ForceCompressible(sim) => {
                let (o, y, m, ctx) = (sim.outputs(), sim.state(), sim.model(), sim.ctx());
                let e = |i: usize| y[i];
                Values {
                    s: sim.sample_now(),
                    supply_power: o.supply_power,
                    seal_friction: o.seal_force,
                    energy: EnergyAudit {
                        supply: e(cidx::E_SUPPLY),
                        tank: e(cidx::E_TANK),
                        throttling: e(cidx::E_VALVE),
                        inlet_throttling: e(cidx::E_INLET),
                        leakage: e(cidx::E_LEAKAGE),
                        oil_compression: e(cidx::E_COMPRESSION),
                        seal_friction: e(cidx::E_SEAL),
                        gas_heat: e(cidx::E_HEAT),
                        gas_stored: m.gas_energy(y, ctx),
                        ..EnergyAudit::default()
                    },
                    takeoff: None,
                }
            }
        };
        Ok(self
            .variant
            .outputs()
            .iter()
            .map(|o| (o.get)(&values))
            .collect())
    }

    // ------------------------------------------------------------------ FMU state

    /// The serialized FMU state: the settings, the inputs and the doStep calls so far,
    /// which [`Instance::deserialize`] replays (the engine is deterministic, so the
    /// replay is bit-identical).
    pub fn serialize(&self) -> Vec<u8> {
        let mut b = Vec::new();
        b.extend_from_slice(MAGIC);
        b.push(self.variant.code());
        b.push(match self.mode {
            Mode::Instantiated | Mode::Configuration => 0,
            Mode::Initialization => 1,
            Mode::Step | Mode::Failed => 2,
            Mode::Terminated => 3,
        });
        let params: Vec<&Var> = self.params().collect();
        let mut f = |x: f64| b.extend_from_slice(&x.to_le_bytes());
        for v in &params {
            let Role::Param(p) = v.role else {
                unreachable!()
            };
            f(match p.get(&self.settings) {
                ParamValue::Double(d) => d,
                ParamValue::Bool(x) => f64::from(u8::from(x)),
                _ => 0.0,
            });
        }
        for x in [self.inputs.u, self.inputs.x, self.inputs.v] {
            f(x);
        }
        f(self.steps.len() as f64);
        for s in &self.steps {
            for x in [s.t, s.h, s.inputs.u, s.inputs.x, s.inputs.v] {
                f(x);
            }
        }
        b
    }

    fn params(&self) -> impl Iterator<Item = &Var> {
        self.vars
            .iter()
            .filter(|v| matches!(v.role, Role::Param(_)))
    }

    pub fn deserialize(variant: Variant, bytes: &[u8]) -> Result<Instance, String> {
        let bad = |why: &str| format!("not a serialized state of this FMU: {why}");
        if bytes.len() < MAGIC.len() + 2 || &bytes[..MAGIC.len()] != MAGIC {
            return Err(bad("wrong header"));
        }
        if bytes[MAGIC.len()] != variant.code() {
            return Err(bad("made by the other variant"));
        }
        let mode = bytes[MAGIC.len() + 1];
        let mut rest = bytes[MAGIC.len() + 2..].chunks_exact(8);
        let mut next = || -> Result<f64, String> {
            rest.next()
                .map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes")))
                .ok_or_else(|| bad("too short"))
        };
        let mut inst = Instance::new(variant);
        let params: Vec<(u32, Type)> = inst.params().map(|v| (v.vr, v.ty)).collect();
        for (vr, ty) in params {
            let x = next()?;
            inst.set_one(vr, x, ty)?;
        }
        let inputs = Inputs {
            u: next()?,
            x: next()?,
            v: next()?,
        };
        let n = next()? as usize;
        if mode >= 1 {
            inst.mode = Mode::Initialization;
        }
        if mode >= 2 {
            for _ in 0..n {
                let (t, h) = (next()?, next()?);
                inst.inputs = Inputs {
                    u: next()?,
                    x: next()?,
                    v: next()?,
                };
                if inst.mode == Mode::Initialization {
                    inst.exit_initialization_mode()?;
                }
                inst.do_step(t, h)?;
            }
            if inst.mode == Mode::Initialization {
                inst.inputs = inputs;
                inst.exit_initialization_mode()?;
            }
        }
        inst.inputs = inputs;
        if mode == 3 {
            inst.mode = Mode::Terminated;
        }
        Ok(inst)
    }
}

const MAGIC: &[u8; 8] = b"HAFMU\x01\x00\x00";

/// A number in a message as a person (and Python's repr) reads it: -1e-12, not
/// -0.000000000001; 0.100000001 as it is.
fn num(x: f64) -> String {
    if x != 0.0 && x.is_finite() && (x.abs() < 1e-4 || x.abs() >= 1e16) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

/// [`Notice::key`] of the end stops' clamp.
pub const END_STOP: &str = "end stop";

/// Absolute tolerances of the force element's states from the problem's scales.
fn force_atol(m: &ForceElement, rtol: f64) -> force::State {
    let sys = &m.sys;
    let e = sys.supply_pressure * sys.cylinder.area_a * sys.cylinder.stroke;
    let vol = sys.accumulator.map_or(1e-6, |a| a.volume);
    force::State::from_column_slice(&[vol, e, e, e]) * rtol
}

/// Variant 1's values from a trace sample. After the push's end the load has left: its
/// velocity is the takeoff velocity.
fn load_values(
    mut s: Sample,
    supply_power: f64,
    seal_friction: f64,
    energy: EnergyAudit,
    takeoff: Option<Hop>,
) -> Values {
    if let Some(h) = &takeoff {
        s.position = h.takeoff_extension;
        s.velocity = h.takeoff_velocity;
        s.acceleration = 0.0;
    }
    Values {
        s,
        supply_power,
        seal_friction,
        energy,
        takeoff,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::accuracy::{plausible, rel_err, within};

    fn output(inst: &mut Instance, name: &str) -> f64 {
        let i = inst.variant.outputs().iter().position(|o| o.name == name);
        inst.outputs().unwrap()[i.expect(name)]
    }

    /// Both variants refuse settings that break a cross-field rule at initialization's
    /// end, with the reason the library's builder gives (the one check).
    #[test]
    fn a_broken_rule_is_refused_with_the_builders_reason() {
        use hopper_actuator::scenario::build::Build;
        for variant in Variant::ALL {
            let mut a = Instance::new(variant);
            let vr = |name: &str| a.vars.iter().find(|v| v.name == name).unwrap().vr;
            let (rod, piston) = (vr("cylinder.rod_diameter"), vr("cylinder.piston_diameter"));
            a.set_f64(&[rod, piston], &[0.02, 0.02]).unwrap();
            a.enter_initialization_mode(0.0).unwrap();
            let err = a.exit_initialization_mode().unwrap_err();
            let want = Build::from_actuator_settings(&a.settings.actuator, &SimOptions::default())
                .unwrap_err();
            assert_eq!(err, want.detail());
            assert_eq!(
                err,
                "cylinder.rod_diameter (0.02 m) must be smaller than cylinder.piston_diameter (0.02 m)"
            );
        }
    }

    #[test]
    fn outputs_at_rest_are_the_precharged_accumulator() {
        for variant in Variant::ALL {
            let mut a = Instance::new(variant);
            a.enter_initialization_mode(0.0).unwrap();
            assert_eq!(output(&mut a, "gas_volume"), 40e-6);
            assert_eq!(output(&mut a, "p_gas"), 92.3e5);
            assert_eq!(output(&mut a, "energy.supply"), 0.0);
        }
        let mut a = Instance::new(Variant::Load);
        a.enter_initialization_mode(0.0).unwrap();
        assert_eq!(output(&mut a, "pushing"), 1.0);
        assert_eq!(output(&mut a, "takeoff_velocity"), 0.0);
    }

    /// Variant 2 on the compressible model with the inputs held: the accumulator's switch
    /// is located inside doStep, so 40 steps of 0.5 ms and one of 20 ms end alike (to the
    /// RODAS3 tolerance: measured 1.4e-7 relative at most), and the gas has taken oil.
    #[test]
    fn compressible_force_element_does_not_depend_on_the_step() {
        let run = |n: usize| {
            let mut a = Instance::new(Variant::Force);
            let vr = |name: &str| a.vars.iter().find(|v| v.name == name).unwrap().vr;
            let (c, x, v) = (vr("fidelity.compressibility.enabled"), vr("x"), vr("v"));
            a.set_bool(&[c], &[true]).unwrap();
            a.enter_initialization_mode(0.0).unwrap();
            a.set_f64(&[x, v], &[0.02, 0.3]).unwrap();
            a.exit_initialization_mode().unwrap();
            assert_eq!(output(&mut a, "p_a"), 0.0);
            let h = 0.02 / n as f64;
            for k in 0..n {
                a.do_step(k as f64 * h, h).unwrap();
            }
            [
                "p_a",
                "p_b",
                "gas_volume",
                "energy.supply",
                "energy.oil_compression",
            ]
            .map(|name| output(&mut a, name))
        };
        let (fine, coarse) = (run(40), run(1));
        // Charged: p_a above the precharge, gas below V0.
        plausible("p_a after 20 ms (Pa)", fine[0], 92.3e5, f64::INFINITY);
        plausible("gas volume after 20 ms (m^3)", fine[2], 0.0, 40e-6);
        let worst = fine
            .iter()
            .zip(coarse)
            .map(|(f, c)| rel_err(c, *f))
            .fold(0.0, f64::max);
        within(
            "one 20 ms step against 40 of 0.5 ms (relative)",
            worst,
            1e-6,
        );
    }

    fn vr(a: &Instance, name: &str) -> u32 {
        a.vars.iter().find(|v| v.name == name).unwrap().vr
    }

    /// Variant 2 started with `params`, at rest.
    fn force(params: &[(&str, f64)], compressible: bool) -> Instance {
        let mut a = Instance::new(Variant::Force);
        let c = vr(&a, "fidelity.compressibility.enabled");
        a.set_bool(&[c], &[compressible]).unwrap();
        for (name, value) in params {
            a.set_f64(&[vr(&a, name)], &[*value]).unwrap();
        }
        a.enter_initialization_mode(0.0).unwrap();
        a.exit_initialization_mode().unwrap();
        a
    }

    /// The range of x is the stroke the FMU runs with, and the leg's settings (which the
    /// FMU has no parameter for) do not bound the stroke.
    #[test]
    fn x_ranges_over_the_stroke_set() {
        let mut a = force(&[("cylinder.stroke", 0.2)], false);
        let x = vr(&a, "x");
        a.set_f64(&[x], &[0.15]).unwrap();
        a.do_step(0.0, 1e-3).unwrap();
        let e = a.set_f64(&[x], &[0.25]).unwrap_err();
        assert!(e.contains("x = 0.25 m") && e.contains("[0, 0.2] m"), "{e}");
        assert_eq!(a.inputs.x, 0.15);
        // Below leg.landing_extension (0.08 m): a force element has no leg.
        assert!(Settings::default().leg.landing_extension > 0.05);
        let mut b = force(&[("cylinder.stroke", 0.05)], false);
        b.set_f64(&[x], &[0.04]).unwrap();
        b.do_step(0.0, 1e-3).unwrap();
        // An x beyond the stroke set in initialization is refused when it ends.
        let mut c = Instance::new(Variant::Force);
        c.enter_initialization_mode(0.0).unwrap();
        c.set_f64(&[x], &[0.15]).unwrap();
        let e = c.exit_initialization_mode().unwrap_err();
        assert!(e.contains("x = 0.15 m") && e.contains("[0, 0.1] m"), "{e}");
    }

    /// x just outside the stroke meets the end stop: the hydraulics run at the stop (the
    /// compressible model's chamber volumes are x's), said once; further out, refused.
    #[test]
    fn x_just_outside_the_stroke_meets_the_end_stop() {
        assert_eq!(end_stop_tolerance(0.1), 1e-3);
        assert_eq!(end_stop_tolerance(0.01), 1e-3);
        assert_eq!(end_stop_tolerance(0.005), 5e-4);
        let names = [
            "force",
            "p_a",
            "p_b",
            "gas_volume",
            "energy.oil_compression",
        ];
        let run = |x_over: f64, x_at: f64| {
            let mut a = force(&[("fidelity.compressibility.air_fraction", 0.01)], true);
            let (x, v) = (vr(&a, "x"), vr(&a, "v"));
            let mut notices = Vec::new();
            let mut outs = Vec::new();
            for (k, xi) in [x_at, x_over, x_over, x_at, x_over].into_iter().enumerate() {
                a.set_f64(&[x, v], &[xi, 0.2]).unwrap();
                a.do_step(k as f64 * 1e-3, 1e-3).unwrap();
                outs.push(names.map(|n| output(&mut a, n)));
                notices.extend(a.take_notices());
            }
            (outs, notices, a.end_stop_steps, a.end_stop_max_overshoot)
        };
        for (over, at) in [(0.1 + 1e-9, 0.1), (-1e-12, 0.0), (0.1 + 1e-3, 0.1)] {
            let (clamped, notices, steps, max) = run(over, at);
            let (exact, none, _, _) = run(at, at);
            assert_eq!(clamped, exact, "x = {over}");
            assert!(none.is_empty());
            assert_eq!(notices.len(), 1, "{notices:?}");
            assert!(notices[0].message.contains(&format!("x = {} m", num(over))));
            assert_eq!((steps, max), (3, (over - at).abs()));
        }
        // Beyond the tolerance: refused, naming the value, and the run goes on.
        let mut a = force(&[], false);
        let x = vr(&a, "x");
        a.set_f64(&[x], &[0.05]).unwrap();
        for bad in [0.1 + 1.001e-3, -2e-3, f64::NAN] {
            let e = a.set_f64(&[x], &[bad]).unwrap_err();
            assert!(e.contains(&format!("x = {} m", num(bad))), "{e}");
        }
        assert_eq!(a.inputs.x, 0.05);
        a.do_step(0.0, 1e-3).unwrap();
    }

    #[test]
    fn a_refused_batch_changes_nothing() {
        let mut a = Instance::new(Variant::Load);
        let vr = |name: &str| a.vars.iter().find(|v| v.name == name).unwrap().vr;
        let (mass, stroke) = (vr("load.mass"), vr("cylinder.stroke"));
        let before = a.settings.clone();
        let e = a.set_f64(&[mass, stroke], &[100.0, 5.0]).unwrap_err();
        assert!(e.contains("cylinder.stroke"), "{e}");
        assert_eq!(a.settings, before);
        a.set_f64(&[mass], &[100.0]).unwrap();
        assert_eq!(a.settings.actuator.load.mass, 100.0);
    }
}
