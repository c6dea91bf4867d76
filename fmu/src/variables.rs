//! The FMU's variables: value references, names, units, ranges, causality. The
//! parameters are the physical settings of the parameter table (`config::PARAMETERS`), so
//! the FMU, the ROS 2 node and `hopper_sim` name, bound and describe them alike.

use hopper_actuator::params::table::{ParamKind, ParamSpec, ParamValue, Settings, PARAMETERS};
use hopper_actuator::sim::outcome::Hop;
use hopper_actuator::sim::outcome::{EnergyAudit, Sample};

/// Which FMU: one binary serves both, told apart by the instantiation token.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Variant {
    /// 1: the actuator with its load; input the valve opening.
    Load,
    /// 2: the actuator as a force element; inputs the valve opening and the piston's
    /// position and velocity.
    Force,
}

impl Variant {
    pub const ALL: [Variant; 2] = [Variant::Load, Variant::Force];

    pub fn model_identifier(self) -> &'static str {
        match self {
            Variant::Load => "HopperActuator",
            Variant::Force => "HopperActuatorForce",
        }
    }

    pub fn token(self) -> &'static str {
        match self {
            Variant::Load => "{8c4e810f-3df3-4a00-8276-176fa3c9f000}",
            Variant::Force => "{8c4e810f-3df3-4a00-8276-176fa3c9f001}",
        }
    }

    pub fn from_token(token: &str) -> Option<Variant> {
        Variant::ALL.into_iter().find(|v| v.token() == token)
    }

    pub fn code(self) -> u8 {
        match self {
            Variant::Load => 1,
            Variant::Force => 2,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Type {
    Float64,
    Boolean,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Causality {
    Independent,
    Input,
    Output,
    Parameter,
    /// A parameter that selects the model and so its state vector (accumulator and
    /// `fidelity.*` switches): fixed once initialization ends.
    Structural,
}

/// An FMU input (index into [`crate::instance::Inputs`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Input {
    Opening,
    Position,
    Velocity,
}

/// What a variable reads or writes.
#[derive(Debug, Clone, Copy)]
pub enum Role {
    Time,
    Input(Input),
    /// Index into the output vector.
    Output(usize),
    Param(&'static ParamSpec),
}

#[derive(Debug, Clone)]
pub struct Var {
    pub vr: u32,
    pub name: String,
    pub ty: Type,
    pub causality: Causality,
    pub unit: &'static str,
    pub description: String,
    /// Start value (booleans 0/1), range for Float64.
    pub start: Option<f64>,
    pub min: f64,
    pub max: f64,
    pub role: Role,
}

/// What the outputs are read from: the engine's state at the current time.
#[derive(Debug, Clone, Copy)]
pub struct Values {
    /// Pressures, flows, kinematics, as a trace sample has them.
    pub s: Sample,
    pub supply_power: f64,
    /// Piston seal friction force F_f(v) (N), 0 without seal friction.
    pub seal_friction: f64,
    pub energy: EnergyAudit,
    /// The push's end (variant 1), once it happened.
    pub takeoff: Option<Hop>,
}

/// An output: name, unit, description, type, which FMUs have it, how it is read.
pub struct OutputSpec {
    pub name: &'static str,
    pub unit: &'static str,
    pub description: &'static str,
    pub ty: Type,
    /// Variant 1 only (else both).
    pub load_only: bool,
    pub get: fn(&Values) -> f64,
}

macro_rules! outputs {
    ($($name:literal, $unit:literal, $ty:ident, $only:literal, |$v:ident| $get:expr, $desc:literal;)*) => {
        &[$(OutputSpec {
            name: $name,
            unit: $unit,
            description: $desc,
            ty: Type::$ty,
            load_only: $only,
            get: |$v: &Values| $get,
        }),*]
    };
}

fn flag(b: bool) -> f64 {
    f64::from(u8::from(b))
}

fn takeoff(v: &Values, f: fn(&Hop) -> f64) -> f64 {
    v.takeoff.as_ref().map_or(0.0, f)
}

/// Every output, in value-reference order within each variant.
pub static OUTPUTS: &[OutputSpec] = outputs! {
    "position", "m", Float64, true, |v| v.s.position,
        "Piston (load) position x from the start; held at takeoff after the push ends";
    "velocity", "m/s", Float64, true, |v| v.s.velocity,
        "Piston (load) velocity v; the takeoff velocity after the push ends";
    "acceleration", "m/s^2", Float64, true, |v| v.s.acceleration,
        "Load acceleration dv/dt = (F - B*v)/m; 0 after the push ends";
    "force", "N", Float64, false, |v| v.s.force,
        "Piston pressure force F = p_a*A_a - p_b*A_b (the rod delivers force - seal_friction)";
    "p_a", "Pa", Float64, false, |v| v.s.p_a, "Chamber A (piston side) pressure";
    "p_b", "Pa", Float64, false, |v| v.s.p_b, "Chamber B (rod side) pressure";
    "p_gas", "Pa", Float64, false, |v| v.s.p_gas,
        "Accumulator gas pressure (P0 while empty, 0 without accumulator)";
    "q_valve", "m^3/s", Float64, false, |v| v.s.q_valve, "Valve flow towards chamber A";
    "q_accumulator", "m^3/s", Float64, false, |v| v.s.q_accumulator,
        "Accumulator flow, > 0 when it gives oil to chamber A";
    "q_a", "m^3/s", Float64, false, |v| v.s.q_a, "Flow into chamber A (valve + accumulator)";
    "q_b", "m^3/s", Float64, false, |v| v.s.q_b, "Flow out of chamber B";
    "gas_volume", "m^3", Float64, false, |v| v.s.gas_volume,
        "Accumulator gas volume V_gas (0 without accumulator)";
    "supply_power", "W", Float64, false, |v| v.supply_power,
        "Hydraulic power drawn from the supply, p_s*q_s";
    "energy.supply", "J", Float64, false, |v| v.energy.supply,
        "Energy audit: supply work since the start";
    "energy.tank", "J", Float64, false, |v| v.energy.tank, "Energy audit: work returned to tank";
    "energy.throttling", "J", Float64, false, |v| v.energy.throttling,
        "Energy audit: valve throttling loss";
    "energy.friction", "J", Float64, true, |v| v.energy.friction,
        "Energy audit: viscous friction loss B*v^2";
    "energy.gas_stored", "J", Float64, false, |v| v.energy.gas_stored,
        "Energy audit: energy held by the accumulator gas";
    "energy.kinetic", "J", Float64, true, |v| v.energy.kinetic,
        "Energy audit: kinetic energy of the load";
    "energy.inlet_throttling", "J", Float64, false, |v| v.energy.inlet_throttling,
        "Energy audit: accumulator inlet throttle loss (compressible model)";
    "energy.leakage", "J", Float64, false, |v| v.energy.leakage,
        "Energy audit: internal leakage loss (compressible model)";
    "energy.oil_compression", "J", Float64, false, |v| v.energy.oil_compression,
        "Energy audit: compressibility work of the oil (compressible model)";
    "energy.seal_friction", "J", Float64, false, |v| v.energy.seal_friction,
        "Energy audit: piston seal friction loss (compressible model)";
    "energy.gas_heat", "J", Float64, false, |v| v.energy.gas_heat,
        "Energy audit: heat from the gas to the shell (compressible model)";
    "energy.residual", "J", Float64, true, |v| v.energy.residual,
        "Energy audit: supply minus all the rest (the integration error)";
    "takeoff_velocity", "m/s", Float64, true, |v| takeoff(v, |h| h.takeoff_velocity),
        "Load velocity when the push ended (separation or stroke end); 0 before";
    "takeoff_kinetic_energy", "J", Float64, true, |v| takeoff(v, |h| h.kinetic_energy),
        "Load kinetic energy when the push ended; 0 before";
    "takeoff_time", "s", Float64, true, |v| takeoff(v, |h| h.takeoff_time),
        "Time the push ended, located inside doStep; 0 before";
    "pushing", "", Boolean, true, |v| flag(v.takeoff.is_none()),
        "The piston still pushes the load (false from separation or stroke end on)";
    "accumulator_holding", "", Boolean, false, |v| flag(v.s.accumulator_holding),
        "The accumulator holds oil";
    "seal_friction", "N", Float64, false, |v| v.seal_friction,
        "Piston seal friction force F_f(v) along v (compressible model; 0 without seal friction)";
};

impl Variant {
    pub fn outputs(self) -> Vec<&'static OutputSpec> {
        OUTPUTS
            .iter()
            .filter(|o| self == Variant::Load || !o.load_only)
            .collect()
    }
}

/// Is this setting an FMU parameter of `variant`? The physical settings are; the leg's
/// (the FMU is the paper's horizontal set-up) and the node's are not. The force element
/// leaves the load (`load.*`) to the mechanical side; the rest, `fidelity.*`, the seal
/// friction and the gas heat exchange included, it has as variant 1 does.
pub fn is_parameter(variant: Variant, p: &ParamSpec) -> bool {
    let physical = !(p.name.starts_with("leg.")
        || p.name.starts_with("record.")
        || p.name.starts_with("control.")
        || p.name.starts_with("diagnostics.")
        || p.name.ends_with("_rate_hz")
        || p.name == "real_time_factor");
    match variant {
        Variant::Load => physical,
        Variant::Force => physical && !p.name.starts_with("load."),
    }
}

/// Switches that change the model (and its state vector).
fn is_structural(p: &ParamSpec) -> bool {
    p.kind() == ParamKind::Bool
}

/// Value references: 0 time, 1-3 inputs, 100.. outputs, 1000 + table index parameters.
pub const VR_OUTPUT: u32 = 100;
pub const VR_PARAM: u32 = 1000;

/// Every variable of `variant`, in value-reference order.
pub fn variables(variant: Variant) -> Vec<Var> {
    let mut v = vec![time_variable()];
    v.extend(input_variables(variant));
    v.extend(output_variables(variant));
    v.extend(parameter_variables(variant));
    v
}

/// The independent variable.
fn time_variable() -> Var {
    Var {
        vr: 0,
        name: "time".into(),
        ty: Type::Float64,
        causality: Causality::Independent,
        unit: "s",
        description: "Simulation time".into(),
        start: None,
        min: f64::NEG_INFINITY,
        max: f64::INFINITY,
        role: Role::Time,
    }
}

/// The inputs: u, and for the force element x and v.
fn input_variables(variant: Variant) -> Vec<Var> {
    let mut v = Vec::new();
    let input = |vr, name: &str, unit, description: &str, start, min, max, which| Var {
        vr,
        name: name.into(),
        ty: Type::Float64,
        causality: Causality::Input,
        unit,
        description: description.into(),
        start: Some(start),
        min,
        max,
        role: Role::Input(which),
    };
    v.push(input(
        1,
        "u",
        "",
        "Normalised valve opening, +1 fully open towards chamber A (extends), -1 fully open towards chamber B",
        1.0,
        -1.0,
        1.0,
        Input::Opening,
    ));
    if variant == Variant::Force {
        // No min/max in the XML: FMI 3.0 fixes them when the FMU is built, but x's range is
        // [0, cylinder.stroke], a parameter, and a master overshoots it a little. The FMU
        // checks x against the stroke it runs with (`Instance::end_stop`).
        v.push(input(
            2,
            "x",
            "m",
            "Piston position from the mechanical side, 0 .. cylinder.stroke (held over a step); \
             up to min(1 mm, 10 % of the stroke) outside it meets the end stop (clamped, said once \
             through the logger), further is refused",
            0.0,
            f64::NEG_INFINITY,
            f64::INFINITY,
            Input::Position,
        ));
        v.push(input(
            3,
            "v",
            "m/s",
            "Piston velocity from the mechanical side (held over a step)",
            0.0,
            -100.0,
            100.0,
            Input::Velocity,
        ));
    }
    v
}

/// The outputs, from [`VR_OUTPUT`].
fn output_variables(variant: Variant) -> Vec<Var> {
    let mut v = Vec::new();
    for (i, o) in variant.outputs().iter().enumerate() {
        v.push(Var {
            vr: VR_OUTPUT + i as u32,
            name: o.name.into(),
            ty: o.ty,
            causality: Causality::Output,
            unit: o.unit,
            description: o.description.into(),
            start: None,
            min: f64::NEG_INFINITY,
            max: f64::INFINITY,
            role: Role::Output(i),
        });
    }
    v
}

/// The parameter table's entries the variant exposes, from [`VR_PARAM`] + table index,
/// started at their defaults.
fn parameter_variables(variant: Variant) -> Vec<Var> {
    let mut v = Vec::new();
    let defaults = Settings::default();
    for (i, p) in PARAMETERS.iter().enumerate() {
        if !is_parameter(variant, p) {
            continue;
        }
        let (ty, start) = match p.get(&defaults) {
            ParamValue::Double(d) => (Type::Float64, d),
            ParamValue::Bool(b) => (Type::Boolean, f64::from(u8::from(b))),
            _ => continue,
        };
        v.push(Var {
            vr: VR_PARAM + i as u32,
            name: p.name.into(),
            ty,
            causality: if is_structural(p) {
                Causality::Structural
            } else {
                Causality::Parameter
            },
            unit: p.unit,
            description: p.description.into(),
            start: Some(start),
            min: p.min,
            max: p.max,
            role: Role::Param(p),
        });
    }
    v
}
