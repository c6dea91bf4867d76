//! Named settings: every physical parameter and the node's own settings, under the names
//! the ROS 2 node declares and `params/*.yaml` uses, each with its unit, range and
//! description. One table serves the simulator's `--params-file`, the node's parameter
//! services and the docs (docs/node.md).
//!
//! Setting values is transactional: a batch is applied to a copy, the copy is checked
//! as a whole, and only then replaces the current settings. A rejected batch changes
//! nothing and says why.

use std::collections::BTreeMap;
use std::fmt;

use serde::Serialize;

use crate::params::actuator::ActuatorParams;
use crate::params::leg::{LegParams, Orientation};

/// Settings of the node that are not physics.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct NodeSettings {
    /// Trace sample rate published on the state topics (Hz).
    pub state_rate_hz: f64,
    /// Simulated seconds per wall-clock second; 0 = as fast as possible.
    pub real_time_factor: f64,
    /// rosbag2 bag directory the node records to; empty = no recording.
    pub record_path: String,
    /// One bag per jump under `record_path`.
    pub record_split_per_jump: bool,
    /// Split a bag into a new file at this size (bytes); 0 = never (rosbag2's
    /// `max_bagfile_size`).
    pub record_max_bag_size: f64,
    /// Split a bag into a new file after this long (s); 0 = never (rosbag2's
    /// `max_bagfile_duration`).
    pub record_max_bag_duration: f64,
    /// fsync the bag at every flush, not only when a file closes.
    pub record_sync: bool,
    /// Who drives the valve: the jump controller or `~/valve_command`.
    pub control_source: ControlSource,
    /// Simulated time without a valve command after which the valve closes (s).
    pub command_timeout: f64,
    /// Lock-step: `/clock` and one step per valve command.
    pub lockstep: bool,
    /// Rate of `joint_states` and `tf` in simulated time (Hz).
    pub joint_state_rate_hz: f64,
    /// Wall-clock wait for a step's command in lock-step before the last opening is
    /// held (s).
    pub lockstep_timeout: f64,
    /// Rate of the `~/hop` action's feedback in wall-clock time (Hz).
    pub feedback_rate_hz: f64,
    /// Pressure the hydraulic components are rated for (Pa): `/diagnostics` compares the
    /// supply and each run's peak pressures with it.
    pub rated_pressure: f64,
}

/// `control.source`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ControlSource {
    /// The jump controller, on `~/jump` commands.
    Internal,
    /// A user's controller on `~/valve_command`: the node runs the leg continuously.
    External,
}

impl Default for NodeSettings {
    fn default() -> Self {
        NodeSettings {
            state_rate_hz: 1000.0,
            real_time_factor: 1.0,
            record_path: String::new(),
            record_split_per_jump: false,
            record_max_bag_size: 0.0,
            record_max_bag_duration: 0.0,
            record_sync: false,
            control_source: ControlSource::Internal,
            command_timeout: 0.05,
            lockstep: false,
            lockstep_timeout: 1.0,
            joint_state_rate_hz: 100.0,
            feedback_rate_hz: 50.0,
            rated_pressure: 3.5e7,
        }
    }
}

/// Everything a parameter file or the node's parameters can set.
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct Settings {
    pub actuator: ActuatorParams,
    pub leg: LegParams,
    pub node: NodeSettings,
}

/// A parameter value, as ROS 2 types them.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum ParamValue {
    Bool(bool),
    Integer(i64),
    Double(f64),
    String(String),
}

impl fmt::Display for ParamValue {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ParamValue::Bool(b) => write!(f, "{b}"),
            ParamValue::Integer(i) => write!(f, "{i}"),
            ParamValue::Double(d) => write!(f, "{d}"),
            ParamValue::String(s) => write!(f, "'{s}'"),
        }
    }
}

/// The type of a parameter.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ParamKind {
    Bool,
    Double,
    String,
}

/// Which part of [`Settings`] a setting belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Group {
    Actuator,
    Leg,
    Node,
}

impl Group {
    /// The group of a field path's first name (`actuator`, `leg`, `node`).
    const fn of(first: &str) -> Group {
        match first.as_bytes() {
            b"actuator" => Group::Actuator,
            b"leg" => Group::Leg,
            _ => Group::Node,
        }
    }
}

/// What a double's range bounds: a guard for user-facing settings (the equations hold
/// beyond it, up to the sign its lower bound implies, for limit studies through the
/// library), or the physics itself (the model is not defined outside it).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Bounds {
    Guard,
    Physical,
}

/// How far settings are checked.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Strictness {
    /// User-facing settings (parameter files, the node, the FMU, the live run): every
    /// table range and every cross-field rule.
    Settings,
    /// The model can be evaluated (the library's scenarios on raw parameters): each
    /// value in its domain ([`ParamSpec::check_domain`]) and the rules the equations need.
    Model,
}

#[derive(Clone, Copy)]
enum Access {
    Double(fn(&Settings) -> f64, fn(&mut Settings, f64), Group, Bounds),
    Bool(fn(&Settings) -> bool, fn(&mut Settings, bool)),
    /// Getter, and a setter that refuses values it does not know.
    Str(
        fn(&Settings) -> String,
        fn(&mut Settings, &str) -> Result<(), String>,
    ),
}

/// One named setting.
#[derive(Clone, Copy)]
pub struct ParamSpec {
    /// Dotted ROS 2 parameter name.
    pub name: &'static str,
    /// Unit of the value ("" for booleans and ratios).
    pub unit: &'static str,
    /// What it is, for `ros2 param describe` and the docs.
    pub description: &'static str,
    /// Inclusive range for doubles.
    pub min: f64,
    pub max: f64,
    access: Access,
}

impl fmt::Debug for ParamSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("ParamSpec")
            .field("name", &self.name)
            .finish()
    }
}

impl ParamSpec {
    pub fn kind(&self) -> ParamKind {
        match self.access {
            Access::Double(..) => ParamKind::Double,
            Access::Bool(..) => ParamKind::Bool,
            Access::Str(..) => ParamKind::String,
        }
    }

    /// The value of this setting in `s`.
    pub fn get(&self, s: &Settings) -> ParamValue {
        match self.access {
            Access::Double(get, _, _, _) => ParamValue::Double(get(s)),
            Access::Bool(get, _) => ParamValue::Bool(get(s)),
            Access::Str(get, _) => ParamValue::String(get(s)),
        }
    }

    /// Description with unit and range, as `ros2 param describe` shows it.
    pub fn full_description(&self) -> String {
        match self.kind() {
            ParamKind::Double => format!(
                "{} [{}], range {} to {}",
                self.description,
                if self.unit.is_empty() { "-" } else { self.unit },
                num(self.min),
                num(self.max)
            ),
            ParamKind::Bool | ParamKind::String => self.description.to_string(),
        }
    }

    /// The range check of a double: finite and in [min, max]. The one place a
    /// parameter's range is checked.
    pub fn check(&self, value: f64) -> Result<(), ParamError> {
        if !value.is_finite() {
            return Err(ParamError::NotFinite {
                name: self.name,
                value,
            });
        }
        if value < self.min || value > self.max {
            return Err(ParamError::OutOfRange {
                name: self.name,
                value,
                unit: self.unit,
                min: self.min,
                max: self.max,
            });
        }
        Ok(())
    }

    /// The model's domain of a double: its table range where the range is physical,
    /// else finite and of the sign the range's lower bound implies (> 0 for a positive
    /// bound, at or above it otherwise).
    pub fn check_domain(&self, value: f64) -> Result<(), ParamError> {
        if matches!(self.access, Access::Double(_, _, _, Bounds::Physical)) {
            return self.check(value);
        }
        let (ok, bound) = if self.min > 0.0 {
            (value > 0.0, "> 0")
        } else {
            (value >= self.min, ">= 0")
        };
        if value.is_finite() && ok {
            Ok(())
        } else {
            Err(ParamError::Domain {
                name: self.name,
                value,
                bound,
            })
        }
    }

    /// Type and range check of one value, then writes it into `s`.
    fn apply(&self, s: &mut Settings, value: &ParamValue) -> Result<(), String> {
        match (self.access, value) {
            (Access::Double(_, set, _, _), ParamValue::Double(_) | ParamValue::Integer(_)) => {
                let v = match value {
                    ParamValue::Double(d) => *d,
                    ParamValue::Integer(i) => *i as f64,
                    _ => unreachable!(),
                };
                self.check(v).map_err(|e| e.to_string())?;
                set(s, v);
                Ok(())
            }
            (Access::Bool(_, set), ParamValue::Bool(b)) => {
                set(s, *b);
                Ok(())
            }
            (Access::Str(_, set), ParamValue::String(v)) => {
                set(s, v).map_err(|e| format!("{}: {e}", self.name))
            }
            _ => Err(format!(
                "{} expects a {}, got {value}",
                self.name,
                match self.kind() {
                    ParamKind::Double => "double",
                    ParamKind::Bool => "bool",
                    ParamKind::String => "string",
                }
            )),
        }
    }
}

macro_rules! double {
    ($name:literal, $first:ident $(. $field:ident)+, $unit:literal, $min:expr, $max:expr, $desc:literal) => {
        double!(@ Bounds::Guard, $name, $first $(. $field)+, $unit, $min, $max, $desc)
    };
    (physical $name:literal, $first:ident $(. $field:ident)+, $unit:literal, $min:expr, $max:expr, $desc:literal) => {
        double!(@ Bounds::Physical, $name, $first $(. $field)+, $unit, $min, $max, $desc)
    };
    (@ $bounds:expr, $name:literal, $first:ident $(. $field:ident)+, $unit:literal, $min:expr, $max:expr, $desc:literal) => {
        ParamSpec {
            name: $name,
            unit: $unit,
            description: $desc,
            min: $min,
            max: $max,
            access: Access::Double(
                |s| s.$first$(.$field)+,
                |s, v| s.$first$(.$field)+ = v,
                Group::of(stringify!($first)),
                $bounds,
            ),
        }
    };
}

/// Every setting, in the order the node declares them.
pub static PARAMETERS: &[ParamSpec] = &[
    double!("supply_pressure", actuator.supply_pressure, "Pa", 1e5, 1e8,
        "Supply pressure p_s at the servo valve's P port"),
    double!("tank_pressure", actuator.tank_pressure, "Pa", 0.0, 1e7,
        "Return pressure p_t at the servo valve's T port"),
    double!("valve.rated_flow", actuator.valve.rated_flow, "m^3/s", 1e-7, 1e-1,
        "Servo valve rated flow q_n per metering edge at the rated pressure drop (30 L/min = 5e-4)"),
    double!("valve.rated_pressure_drop", actuator.valve.rated_pressure_drop, "Pa", 1e4, 1e8,
        "Pressure drop p_n per metering edge at which the rated flow is given"),
    double!("cylinder.piston_diameter", actuator.cylinder.piston_diameter, "m", 1e-3, 0.5,
        "Piston diameter D (chamber A side)"),
    double!("cylinder.rod_diameter", actuator.cylinder.rod_diameter, "m", 0.0, 0.5,
        "Rod diameter d (chamber B side); must be smaller than the piston diameter"),
    double!("cylinder.stroke", actuator.cylinder.stroke, "m", 1e-3, 2.0,
        "Usable piston stroke"),
    double!("cylinder.coulomb_friction", actuator.cylinder.coulomb_friction, "N", 0.0, 1e5,
        "Coulomb force F_c of the piston seals, F_f = (F_c + F_st*exp(-(v/v_s)^2))*tanh(v/v_eps); 0 with cylinder.stribeck_friction 0 = no seal friction (the paper), above 0 the compressible model runs"),
    double!("cylinder.stribeck_friction", actuator.cylinder.stribeck_friction, "N", 0.0, 1e5,
        "Stribeck excess F_st of the seal friction: the breakaway force above cylinder.coulomb_friction (breakaway = F_c + F_st); above 0 the compressible model runs"),
    double!("cylinder.stribeck_velocity", actuator.cylinder.stribeck_velocity, "m/s", 1e-5, 10.0,
        "Stribeck velocity v_s over which the seal friction falls from breakaway to Coulomb"),
    double!("cylinder.friction_smoothing_velocity", actuator.cylinder.friction_smoothing_velocity, "m/s", 1e-7, 1.0,
        "Smoothing velocity v_eps of the seal friction's sign, tanh(v/v_eps), for the stiff solver; below cylinder.stribeck_velocity while cylinder.stribeck_friction > 0 (v_s/10 keeps 93 % of the breakaway excess)"),
    double!("load.mass", actuator.load.mass, "kg", 1e-3, 1e5,
        "Mass m of the load pushed by the piston"),
    double!("load.viscous_friction", actuator.load.viscous_friction, "N/(m/s)", 0.0, 1e6,
        "Viscous friction coefficient B, f = B*v"),
    ParamSpec {
        name: "accumulator.enabled",
        unit: "",
        description: "Connect the gas accumulator to chamber A",
        min: 0.0,
        max: 1.0,
        access: Access::Bool(|s| s.actuator.accumulator.enabled, |s, v| s.actuator.accumulator.enabled = v),
    },
    // At most 1 L: a miniature accumulator (the paper sweeps 10-80 mL on its 49 mL
    // cylinder). At 1 L a full stroke of the default cylinder moves the gas pressure by 7 %
    // only (P*V^1.4): a second supply, no longer the gas spring the precharge is tuned for.
    // The bound refuses the unit slip of litres typed as m^3 (4e-3 for 4 mL).
    double!("accumulator.volume", actuator.accumulator.volume, "m^3", 1e-8, 1e-3,
        "Accumulator size V0: gas volume at precharge (40 mL = 4e-5); a miniature accumulator, at most 1 L"),
    double!("accumulator.precharge_pressure", actuator.accumulator.precharge_pressure, "Pa", 1e4, 1e8,
        "Gas precharge pressure P0; must be below supply_pressure while the accumulator is enabled"),
    double!(physical "accumulator.polytropic_index", actuator.accumulator.polytropic_index, "", 1.0, 1.67,
        "Polytropic index n of the gas, P*V^n = const (1.0 isothermal, 1.4 adiabatic)"),
    double!("accumulator.thermal_time_constant", actuator.accumulator.thermal_time_constant, "s", 0.0, 1e4,
        "Thermal time constant tau of the gas-to-shell heat exchange (seconds for small accumulators); 0 = off, P*V^n = const as in the paper. Above 0 the compressible model runs and accumulator.polytropic_index is the gas's c_p/c_v (> 1)"),
    double!("accumulator.gas_temperature", actuator.accumulator.gas_temperature, "K", 100.0, 1000.0,
        "Gas temperature T0 at precharge, also the shell's; read with accumulator.thermal_time_constant > 0 only"),
    ParamSpec {
        name: "fidelity.compressibility.enabled",
        unit: "",
        description: "Compressible oil with pressure states (needed by the other effects); off = paper model",
        min: 0.0,
        max: 1.0,
        access: Access::Bool(|s| s.actuator.fidelity.compressibility.enabled, |s, v| s.actuator.fidelity.compressibility.enabled = v),
    },
    double!("fidelity.compressibility.bulk_modulus", actuator.fidelity.compressibility.bulk_modulus, "Pa", 1e8, 1e10,
        "Bulk modulus of the air-free oil (mineral oil ~1.4e9)"),
    double!(physical "fidelity.compressibility.air_fraction", actuator.fidelity.compressibility.air_fraction, "", 0.0, 0.2,
        "Entrained air volume fraction at atmospheric pressure (0.005 = 0.5 %)"),
    double!(physical "fidelity.compressibility.air_polytropic_index", actuator.fidelity.compressibility.air_polytropic_index, "", 1.0, 1.67,
        "Polytropic index of the entrained air (1.0 isothermal, 1.4 adiabatic)"),
    double!("fidelity.dead_volume_a", actuator.fidelity.dead_volume_a, "m^3", 1e-9, 1e-3,
        "Oil volume of chamber A at x = 0, with its passage to the valve"),
    double!("fidelity.dead_volume_b", actuator.fidelity.dead_volume_b, "m^3", 1e-9, 1e-3,
        "Oil volume of chamber B at the stroke end, with its passage to the valve"),
    double!("fidelity.line_volume", actuator.fidelity.line_volume, "m^3", 0.0, 1e-3,
        "Oil in the line from chamber A to the accumulator (counts while it is enabled)"),
    ParamSpec {
        name: "fidelity.spool.enabled",
        unit: "",
        description: "Second-order servo-valve spool dynamics; needs fidelity.compressibility.enabled",
        min: 0.0,
        max: 1.0,
        access: Access::Bool(|s| s.actuator.fidelity.spool.enabled, |s, v| s.actuator.fidelity.spool.enabled = v),
    },
    double!("fidelity.spool.natural_frequency", actuator.fidelity.spool.natural_frequency, "Hz", 1.0, 10_000.0,
        "Natural frequency of the spool (a 30 L/min servo valve: ~100-200 Hz)"),
    double!("fidelity.spool.damping_ratio", actuator.fidelity.spool.damping_ratio, "", 0.05, 5.0,
        "Damping ratio of the spool response"),
    ParamSpec {
        name: "fidelity.accumulator_throttle.enabled",
        unit: "",
        description: "Turbulent orifice at the accumulator inlet; needs fidelity.compressibility.enabled",
        min: 0.0,
        max: 1.0,
        access: Access::Bool(|s| s.actuator.fidelity.accumulator_throttle.enabled, |s, v| s.actuator.fidelity.accumulator_throttle.enabled = v),
    },
    double!("fidelity.accumulator_throttle.rated_flow", actuator.fidelity.accumulator_throttle.rated_flow, "m^3/s", 1e-7, 1e-1,
        "Accumulator inlet flow at its rated pressure drop, q = q_r*sqrt(dp/dp_r) (30 L/min = 5e-4)"),
    double!("fidelity.accumulator_throttle.rated_pressure_drop", actuator.fidelity.accumulator_throttle.rated_pressure_drop, "Pa", 1e3, 1e8,
        "Pressure drop at which the accumulator inlet passes its rated flow"),
    ParamSpec {
        name: "fidelity.leakage.enabled",
        unit: "",
        description: "Laminar leakage across the piston, A <-> B; needs fidelity.compressibility.enabled",
        min: 0.0,
        max: 1.0,
        access: Access::Bool(|s| s.actuator.fidelity.leakage.enabled, |s, v| s.actuator.fidelity.leakage.enabled = v),
    },
    double!("fidelity.leakage.coefficient", actuator.fidelity.leakage.coefficient, "m^3/(s*Pa)", 0.0, 1e-9,
        "Leakage coefficient c_l, q_l = c_l*(p_a - p_b) (1e-13 = 0.06 L/min at 100 bar)"),
    ParamSpec {
        name: "leg.orientation",
        unit: "",
        description: "How the cylinder is mounted: 'horizontal' (the paper: pushes a load, no gravity) or 'vertical' (a hopping leg: gravity, ground contact, flight, landing)",
        min: 0.0,
        max: 0.0,
        access: Access::Str(
            |s| match s.leg.orientation {
                Orientation::Horizontal => "horizontal".into(),
                Orientation::Vertical => "vertical".into(),
            },
            |s, v| {
                s.leg.orientation = match v {
                    "horizontal" => Orientation::Horizontal,
                    "vertical" => Orientation::Vertical,
                    other => return Err(format!("'{other}' is not an orientation (horizontal or vertical)")),
                };
                Ok(())
            },
        ),
    },
    double!("leg.gravity", leg.gravity, "m/s^2", 0.0, 100.0,
        "Gravitational acceleration on the body when the leg is vertical"),
    double!("leg.landing_extension", leg.landing_extension, "m", 1e-3, 2.0,
        "Leg extension the controller retracts to during flight, ready to land; at most the stroke"),
    double!(physical "leg.reposition_opening", leg.reposition_opening, "", 0.01, 1.0,
        "Valve opening |u| used to retract the leg during flight (and to land without accumulator)"),
    double!("leg.foot_mass", leg.foot_mass, "kg", 1e-3, 100.0,
        "Moving mass below the cylinder (piston, rod and foot), in flight and at touchdown; compressible model (any fidelity.* effect) only, the paper-fidelity leg is massless"),
    double!("leg.position_gain", leg.position_gain, "1/m", 1.0, 1e5,
        "Gain K_x of the flight position loop, u = K_x*(x_ref - x) limited to leg.reposition_opening; compressible model only (paper fidelity moves at full opening)"),
    double!("leg.rest_velocity", leg.rest_velocity, "m/s", 0.0, 0.5,
        "Rest rule of the vertical leg: a bounce (valve closed or reversed, or on the top stop) slower than this ends in contact, at rest (its kinetic energy booked as an impact loss) instead of a hop; the default 0.05 m/s is a 10 ms flight to 0.13 mm, below a real foot pad's compliance; 0 = off"),
    double!("state_rate_hz", node.state_rate_hz, "Hz", 1.0, 100_000.0,
        "Sample rate of the pressures, flows and piston_state topics, in simulated time"),
    double!("real_time_factor", node.real_time_factor, "", 0.0, 100.0,
        "Simulated seconds per wall-clock second when publishing a jump; 0 = as fast as possible"),
    double!("joint_state_rate_hz", node.joint_state_rate_hz, "Hz", 1.0, 100_000.0,
        "Rate of /joint_states (leg_extension: position, velocity, effort = piston force) and /tf (world -> base_link -> foot), in simulated time during runs (at most the state_rate_hz samples are there to send), in wall time between them (the last pose held)"),
    double!("feedback_rate_hz", node.feedback_rate_hz, "Hz", 1.0, 1000.0,
        "Rate of the ~/hop action's feedback (hop, phase, time, position, velocity, height, chamber and gas pressures), in wall-clock time while the goal's run is published"),
    double!("diagnostics.rated_pressure", node.rated_pressure, "Pa", 1e5, 1e9,
        "Pressure rating of the hydraulic components: /diagnostics is ERROR when supply_pressure or a run's peak chamber or gas pressure exceeds it, WARN above 90 % of it"),
    ParamSpec {
        name: "record.path",
        unit: "",
        description: "rosbag2 (MCAP) bag directory the node records its topics and /rosout lines to, created by the node (new or empty; a file, a directory with files in it or one the node cannot write is refused, at start and at a set); empty = no recording. With record.split_per_jump: the directory of one bag per jump (jump_0001, ...)",
        min: 0.0,
        max: 0.0,
        access: Access::Str(
            |s| s.node.record_path.clone(),
            |s, v| {
                s.node.record_path = v.to_string();
                Ok(())
            },
        ),
    },
    ParamSpec {
        name: "record.split_per_jump",
        unit: "",
        description: "Record one bag per jump under record.path instead of one bag per node run",
        min: 0.0,
        max: 1.0,
        access: Access::Bool(|s| s.node.record_split_per_jump, |s, v| s.node.record_split_per_jump = v),
    },
    double!("record.max_bag_size", node.record_max_bag_size, "B", 0.0, 1e15,
        "Split the bag into a new file (DIR_1.mcap, DIR_2.mcap, ..., all in one metadata.yaml) once its file reaches this size, as rosbag2's --max-bag-size; 0 = no split. Also bounds the chunk index kept in memory until a file closes (about 0.2 kB per jump)"),
    double!("record.max_bag_duration", node.record_max_bag_duration, "s", 0.0, 1e9,
        "Split the bag into a new file once a message is this long after the file's first, as rosbag2's --max-bag-duration; 0 = no split"),
    ParamSpec {
        name: "record.sync",
        unit: "",
        description: "fsync the bag file and metadata.yaml at every flush (every JumpResult, and every 2 s of idle streams), for power loss; off: a killed node loses nothing flushed, the OS keeps it",
        min: 0.0,
        max: 1.0,
        access: Access::Bool(|s| s.node.record_sync, |s, v| s.node.record_sync = v),
    },
    ParamSpec {
        name: "control.source",
        unit: "",
        description: "Who drives the valve: 'internal' (the jump controller, on ~/jump commands) or 'external' (~/valve_command: the node runs the leg continuously at state_rate_hz, the valve holding each command until the next); takes effect at start and at ~/reset",
        min: 0.0,
        max: 0.0,
        access: Access::Str(
            |s| match s.node.control_source {
                ControlSource::Internal => "internal".into(),
                ControlSource::External => "external".into(),
            },
            |s, v| {
                s.node.control_source = match v {
                    "internal" => ControlSource::Internal,
                    "external" => ControlSource::External,
                    other => return Err(format!("'{other}' is not a control source (internal or external)")),
                };
                Ok(())
            },
        ),
    },
    double!("control.command_timeout", node.command_timeout, "s", 1e-4, 60.0,
        "Watchdog of control.source external: simulated time without a ~/valve_command after which the valve closes (said once on /rosout, and again when commands return)"),
    ParamSpec {
        name: "control.lockstep",
        unit: "",
        description: "Lock-step (control.source external): the node publishes /clock (rosgraph_msgs/msg/Clock, simulated time) and advances one step only when the valve command for that step has arrived; off = free-running, paced by real_time_factor",
        min: 0.0,
        max: 1.0,
        access: Access::Bool(|s| s.node.lockstep, |s, v| s.node.lockstep = v),
    },
    double!("control.lockstep_timeout", node.lockstep_timeout, "s", 1e-3, 3600.0,
        "Lock-step: wall-clock wait for a step's valve command, after which the step runs on the last opening with a warning"),
];

/// Types a `-p` value as rcl's YAML parser does: quoted -> string; true/false (and
/// yes/no/on/off) -> bool; a whole integer -> integer; a float -> double; else string.
pub fn parse_param_value(text: &str) -> Result<ParamValue, String> {
    let t = text.trim();
    if t.len() >= 2
        && ((t.starts_with('"') && t.ends_with('"')) || (t.starts_with('\'') && t.ends_with('\'')))
    {
        return Ok(ParamValue::String(t[1..t.len() - 1].to_string()));
    }
    if t.starts_with('[') || t.starts_with('{') {
        return Err(format!(
            "'{t}': arrays and maps are not supported by this node's parameters"
        ));
    }
    match t {
        "true" | "True" | "TRUE" | "yes" | "Yes" | "YES" | "on" | "On" | "ON" | "y" | "Y" => {
            return Ok(ParamValue::Bool(true))
        }
        "false" | "False" | "FALSE" | "no" | "No" | "NO" | "off" | "Off" | "OFF" | "n" | "N" => {
            return Ok(ParamValue::Bool(false))
        }
        _ => {}
    }
    if let Ok(i) = t.parse::<i64>() {
        return Ok(ParamValue::Integer(i));
    }
    let lower = t.to_ascii_lowercase();
    let special = match lower.as_str() {
        ".nan" => Some(f64::NAN),
        ".inf" | "+.inf" => Some(f64::INFINITY),
        "-.inf" => Some(f64::NEG_INFINITY),
        _ => None,
    };
    if let Some(v) = special {
        return Ok(ParamValue::Double(v));
    }
    // Rust's float syntax is close to strtod's; reject its words ("inf", "nan") as YAML does.
    if t.chars().any(|c| c.is_ascii_digit()) {
        if let Ok(d) = t.parse::<f64>() {
            return Ok(ParamValue::Double(d));
        }
    }
    Ok(ParamValue::String(t.to_string()))
}

/// The spec of a setting by name.
pub fn spec(name: &str) -> Option<&'static ParamSpec> {
    PARAMETERS.iter().find(|p| p.name == name)
}

impl Settings {
    /// Every check of user-facing settings: each double's range from the table, then the
    /// cross-field rules ([`check_rules`]), the leg's against the cylinder included.
    pub fn validate(&self) -> Result<(), ParamError> {
        let all = [Group::Actuator, Group::Leg, Group::Node];
        check_values(self, &all, Strictness::Settings)?;
        check_rules(&self.actuator, Some(&self.leg), Strictness::Settings)
    }

    /// The checks of the actuator alone (its ranges and its cross-field rules), without
    /// the leg's: what a model without the leg (the FMUs, whose parameters have no
    /// `leg.*`) must satisfy.
    pub fn validate_actuator(&self) -> Result<(), ParamError> {
        check_actuator(&self.actuator, None, Strictness::Settings)
    }

    /// The value of a named setting.
    pub fn get(&self, name: &str) -> Option<ParamValue> {
        spec(name).map(|p| p.get(self))
    }

    /// Applies all `changes` or none: each must name a known setting with a value of the
    /// right type and range, and the result must pass [`Settings::validate`].
    pub fn set_all(&mut self, changes: &[(String, ParamValue)]) -> Result<(), String> {
        let next = self.with_changes(changes)?;
        *self = next;
        Ok(())
    }

    /// Sets one named setting after its type and range check only, without the
    /// cross-field checks of [`Settings::validate`] (a client that sets values one at a
    /// time, as an FMI importer does, validates the whole once it has set them all).
    pub fn set_one(&mut self, name: &str, value: &ParamValue) -> Result<(), String> {
        let p = spec(name).ok_or_else(|| format!("unknown parameter '{name}'"))?;
        p.apply(self, value)
    }

    /// The settings that `changes` would give, or why they are refused.
    pub fn with_changes(&self, changes: &[(String, ParamValue)]) -> Result<Settings, String> {
        let mut next = self.clone();
        for (name, value) in changes {
            let p = spec(name).ok_or_else(|| format!("unknown parameter '{name}'"))?;
            p.apply(&mut next, value)?;
        }
        next.validate().map_err(|e| e.to_string())?;
        Ok(next)
    }

    /// All settings by name.
    pub fn to_map(&self) -> BTreeMap<&'static str, ParamValue> {
        PARAMETERS.iter().map(|p| (p.name, p.get(self))).collect()
    }
}

/// Why settings were refused: a value outside its table range, or a cross-field rule.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ParamError {
    #[error("{name} must be a finite number, got {value}")]
    NotFinite { name: &'static str, value: f64 },
    #[error("{name} must be a finite number {bound}, got {value}")]
    Domain {
        name: &'static str,
        value: f64,
        bound: &'static str,
    },
    #[error("{name} = {value} {unit} is out of range [{min}, {max}] {unit}")]
    OutOfRange {
        name: &'static str,
        value: f64,
        unit: &'static str,
        min: f64,
        max: f64,
    },
    /// A cross-field rule ([`check_rules`]), or a value an optimiser was asked about.
    #[error("{0}")]
    Rule(String),
}

/// Every double in `groups` against its table entry: its range ([`ParamSpec::check`])
/// or its domain ([`ParamSpec::check_domain`]).
fn check_values(s: &Settings, groups: &[Group], how: Strictness) -> Result<(), ParamError> {
    for p in PARAMETERS {
        if let Access::Double(get, _, g, _) = p.access {
            if groups.contains(&g) {
                match how {
                    Strictness::Settings => p.check(get(s))?,
                    Strictness::Model => p.check_domain(get(s))?,
                }
            }
        }
    }
    Ok(())
}

/// The actuator's values (from the table) and the cross-field rules, with `leg` its
/// values and its rule against the cylinder too: the one check of settings.
pub fn check_actuator(
    p: &ActuatorParams,
    leg: Option<&LegParams>,
    how: Strictness,
) -> Result<(), ParamError> {
    let s = Settings {
        actuator: *p,
        leg: leg.copied().unwrap_or_default(),
        ..Settings::default()
    };
    let groups: &[Group] = match leg {
        Some(_) => &[Group::Actuator, Group::Leg],
        None => &[Group::Actuator],
    };
    check_values(&s, groups, how)?;
    check_rules(p, leg, how)
}

/// The cross-field rules, the only ones: each value's own range is the table's. `leg`
/// adds the leg's rule against the cylinder (none for a model without a leg). The
/// precharge's rule against the supply is for settings only: the model runs a precharge
/// at or above supply as no accumulator.
fn check_rules(
    a: &ActuatorParams,
    leg: Option<&LegParams>,
    how: Strictness,
) -> Result<(), ParamError> {
    let rule = |m: String| Err(ParamError::Rule(m));
    let (c, acc) = (&a.cylinder, &a.accumulator);
    if c.rod_diameter >= c.piston_diameter {
        return rule(format!(
            "cylinder.rod_diameter ({} m) must be smaller than cylinder.piston_diameter ({} m)",
            c.rod_diameter, c.piston_diameter
        ));
    }
    if a.tank_pressure >= a.supply_pressure {
        return rule(format!(
            "tank_pressure ({} Pa) must be below supply_pressure ({} Pa)",
            a.tank_pressure, a.supply_pressure
        ));
    }
    if acc.enabled && acc.thermal_time_constant > 0.0 && acc.polytropic_index <= 1.0 {
        return rule(format!(
            "accumulator.polytropic_index must be above 1 while \
             accumulator.thermal_time_constant > 0 ({} s): the heat exchange reads it as \
             the gas's heat capacity ratio c_p/c_v (1.4 for nitrogen), got {}; for a \
             nearly isothermal gas make the time constant short instead",
            acc.thermal_time_constant, acc.polytropic_index
        ));
    }
    if c.stribeck_friction > 0.0 && c.friction_smoothing_velocity >= c.stribeck_velocity {
        return rule(format!(
            "cylinder.friction_smoothing_velocity ({} m/s) must be below \
             cylinder.stribeck_velocity ({} m/s) while cylinder.stribeck_friction > 0: \
             otherwise the Stribeck excess has decayed before the smoothed friction rises \
             and the breakaway peak is lost (a tenth or less keeps 93 % of it)",
            c.friction_smoothing_velocity, c.stribeck_velocity
        ));
    }
    let f = &a.fidelity;
    if f.any_enabled() && !f.compressibility.enabled {
        let on: Vec<&str> = [
            (f.spool.enabled, "fidelity.spool.enabled"),
            (
                f.accumulator_throttle.enabled,
                "fidelity.accumulator_throttle.enabled",
            ),
            (f.leakage.enabled, "fidelity.leakage.enabled"),
        ]
        .iter()
        .filter(|(b, _)| *b)
        .map(|(_, n)| *n)
        .collect();
        return rule(format!(
            "{} needs fidelity.compressibility.enabled = true: with incompressible oil, spool \
             dynamics, an accumulator throttle or leakage make the chamber pressures implicit \
             algebraic equations that only the compressible model (pressure states) resolves",
            on.join(", ")
        ));
    }
    if how == Strictness::Settings && acc.enabled && acc.precharge_pressure >= a.supply_pressure {
        return rule(format!(
            "accumulator.precharge_pressure ({:.2} bar) must be below supply_pressure ({:.2} bar): \
             at or above it the accumulator never takes oil (set accumulator.enabled to false instead)",
            acc.precharge_pressure / 1e5,
            a.supply_pressure / 1e5
        ));
    }
    if let Some(leg) = leg {
        if leg.landing_extension > c.stroke {
            return rule(format!(
                "leg.landing_extension ({} m) must not exceed cylinder.stroke ({} m)",
                leg.landing_extension, c.stroke
            ));
        }
    }
    Ok(())
}

/// A number as a person reads it: 2.1e7 rather than 21000000, 0.025 as it is.
fn num(v: f64) -> String {
    if v != 0.0 && (v.abs() < 1e-3 || v.abs() >= 1e5) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// The parameters as a Markdown table (name, type, unit, default, range, description),
/// for docs/node.md.
pub fn markdown_table() -> String {
    let defaults = Settings::default();
    let mut out = String::from(
        "| parameter | type | unit | default | range | description |\n|---|---|---|---|---|---|\n",
    );
    for p in PARAMETERS {
        let (kind, range) = match p.kind() {
            ParamKind::Double => ("double", format!("{} .. {}", num(p.min), num(p.max))),
            ParamKind::Bool => ("bool", "true, false".to_string()),
            ParamKind::String => ("string", "see description".to_string()),
        };
        let default = match p.get(&defaults) {
            ParamValue::String(s) if s.is_empty() => "\"\" (empty)".to_string(),
            ParamValue::String(s) => format!("`{s}`"),
            ParamValue::Double(d) => num(d),
            v => format!("{v}"),
        };
        let unit = if p.unit.is_empty() { "-" } else { p.unit };
        out.push_str(&format!(
            "| `{}` | {} | {} | {} | {} | {} |\n",
            p.name, kind, unit, default, range, p.description
        ));
    }
    out
}

/// A parameter file could not be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct ConfigError(pub String);

/// Reads a ROS 2 parameter file (`node_name: ros__parameters: {...}`) and returns the
/// parameters that apply to the node `node_fqn` (e.g. `/hopper_actuator` or
/// `/left_leg/hopper_actuator`), in file order, wildcard entries (`/**`) first. Nested maps
/// and dotted names are both flattened to dotted names, as the ROS 2 parser does.
pub fn parse_params_yaml(
    text: &str,
    node_fqn: &str,
) -> Result<Vec<(String, ParamValue)>, ConfigError> {
    use serde_yaml_ng::Value;
    let root: Value =
        serde_yaml_ng::from_str(text).map_err(|e| ConfigError(format!("not valid YAML: {e}")))?;
    let Value::Mapping(nodes) = root else {
        return Err(ConfigError(
            "a parameter file must be a mapping of node names".into(),
        ));
    };
    let fqn = if node_fqn.starts_with('/') {
        node_fqn.to_string()
    } else {
        format!("/{node_fqn}")
    };
    let base = fqn.rsplit('/').next().unwrap_or("").to_string();
    let mut wildcard = Vec::new();
    let mut specific = Vec::new();
    for (key, body) in &nodes {
        let Some(key) = key.as_str() else {
            return Err(ConfigError("node names must be strings".into()));
        };
        let is_wild = key == "/**" || key == "**";
        let matches = is_wild || key == fqn || key == base || format!("/{key}") == fqn;
        if !matches {
            continue;
        }
        let params = body
            .get("ros__parameters")
            .ok_or_else(|| ConfigError(format!("'{key}' has no 'ros__parameters' map")))?;
        let out = if is_wild {
            &mut wildcard
        } else {
            &mut specific
        };
        flatten("", params, out)?;
    }
    wildcard.extend(specific);
    Ok(wildcard)
}

fn flatten(
    prefix: &str,
    v: &serde_yaml_ng::Value,
    out: &mut Vec<(String, ParamValue)>,
) -> Result<(), ConfigError> {
    use serde_yaml_ng::Value;
    match v {
        Value::Mapping(m) => {
            for (k, child) in m {
                let k = match k {
                    Value::String(s) => s.clone(),
                    other => serde_yaml_ng::to_string(other)
                        .map(|s| s.trim().to_string())
                        .unwrap_or_default(),
                };
                let name = if prefix.is_empty() {
                    k
                } else {
                    format!("{prefix}.{k}")
                };
                flatten(&name, child, out)?;
            }
            Ok(())
        }
        Value::Bool(b) => {
            out.push((prefix.to_string(), ParamValue::Bool(*b)));
            Ok(())
        }
        Value::Number(n) => {
            let pv = if let Some(i) = n.as_i64() {
                ParamValue::Integer(i)
            } else {
                ParamValue::Double(n.as_f64().unwrap_or(f64::NAN))
            };
            out.push((prefix.to_string(), pv));
            Ok(())
        }
        Value::String(s) => {
            out.push((prefix.to_string(), ParamValue::String(s.clone())));
            Ok(())
        }
        Value::Tagged(t) => flatten(prefix, &t.value, out),
        Value::Null | Value::Sequence(_) => Err(ConfigError(format!(
            "parameter '{prefix}' has an unsupported value (null or list)"
        ))),
    }
}

/// Reads a parameter file and applies it on top of `base` for the node `node_fqn`.
/// Unknown names, wrong types, out-of-range or inconsistent values are errors naming
/// the file and the parameter.
pub fn load_params_file(
    path: &std::path::Path,
    node_fqn: &str,
    base: &Settings,
) -> Result<Settings, ConfigError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| ConfigError(format!("cannot read {}: {e}", path.display())))?;
    let changes = parse_params_yaml(&text, node_fqn)
        .map_err(|e| ConfigError(format!("{}: {}", path.display(), e.0)))?;
    base.with_changes(&changes)
        .map_err(|e| ConfigError(format!("{}: {e}", path.display())))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The table's ranges are the only ones: at each bound of each physical double both
    /// checks take the value, and just outside it both refuse it with the table's range;
    /// a guard's bounds are taken by both, and outside them only the settings' check
    /// refuses (the model's domain is the sign its lower bound implies).
    #[test]
    fn each_table_range_is_what_the_checks_accept_at_its_bounds() {
        let mut physical = 0;
        for p in PARAMETERS {
            let Access::Double(_, set, _, bounds) = p.access else {
                continue;
            };
            let at = |v: f64| {
                let mut s = Settings::default();
                set(&mut s, v);
                let all = [Group::Actuator, Group::Leg, Group::Node];
                (
                    check_values(&s, &all, Strictness::Settings),
                    check_values(&s, &all, Strictness::Model),
                )
            };
            for v in [p.min, p.max] {
                let (settings, model) = at(v);
                assert_eq!(settings, Ok(()), "{} at {v}", p.name);
                assert_eq!(model, Ok(()), "{} at {v}", p.name);
            }
            let step = |v: f64| (v.abs() * 1e-6).max(1e-12);
            for v in [p.min - step(p.min), p.max + step(p.max)] {
                let (settings, model) = at(v);
                let range = ParamError::OutOfRange {
                    name: p.name,
                    value: v,
                    unit: p.unit,
                    min: p.min,
                    max: p.max,
                };
                assert_eq!(settings, Err(range.clone()), "{}", p.name);
                match bounds {
                    Bounds::Physical => assert_eq!(model, Err(range), "{}", p.name),
                    Bounds::Guard if v < 0.0 || (p.min > 0.0 && v <= 0.0) => {
                        assert!(model.is_err(), "{} at {v}", p.name)
                    }
                    Bounds::Guard => assert_eq!(model, Ok(()), "{} at {v}", p.name),
                }
            }
            if bounds == Bounds::Physical {
                physical += 1;
            }
        }
        assert_eq!(physical, 4);
    }

    /// Entrained air: one range, [0, 0.2], for a parameter set, the settings' check and
    /// the model's; the compressible jump runs at its top.
    #[test]
    fn air_fraction_has_one_range() {
        let name = "fidelity.compressibility.air_fraction";
        let p = spec(name).unwrap();
        assert_eq!((p.min, p.max), (0.0, 0.2));
        let mut s = Settings::default();
        s.actuator.fidelity.compressibility.enabled = true;
        s.actuator.fidelity.compressibility.air_fraction = 0.25;
        let text = "fidelity.compressibility.air_fraction = 0.25  is out of range [0, 0.2] ";
        assert_eq!(s.validate().unwrap_err().to_string(), text);
        let model = check_actuator(&s.actuator, None, Strictness::Model);
        assert_eq!(model.unwrap_err().to_string(), text);
        let mut t = Settings::default();
        let err = t.set_all(&[(name.into(), ParamValue::Double(0.25))]);
        assert_eq!(err.unwrap_err(), text);
        s.actuator.fidelity.compressibility.air_fraction = 0.2;
        assert_eq!(s.validate(), Ok(()));
        let o = crate::sim::options::SimOptions::default();
        let jump = crate::scenario::jump::simulate(&s.actuator, &o).unwrap();
        assert!(
            jump.hops[0].takeoff_velocity > 0.5,
            "{}",
            jump.hops[0].takeoff_velocity
        );
    }

    const DEFAULT_YAML: &str = include_str!("../../params/default.yaml");

    #[test]
    fn default_file_is_table_ii() {
        let s = Settings::default()
            .with_changes(&parse_params_yaml(DEFAULT_YAML, "/hopper_actuator").unwrap())
            .unwrap();
        assert_eq!(s, Settings::default());
        // Every setting is in the file.
        let names: Vec<String> = parse_params_yaml(DEFAULT_YAML, "hopper_actuator")
            .unwrap()
            .into_iter()
            .map(|(n, _)| n)
            .collect();
        for p in PARAMETERS {
            assert!(
                names.iter().any(|n| n == p.name),
                "{} missing from default.yaml",
                p.name
            );
        }
    }

    #[test]
    fn nested_and_dotted_names_agree() {
        let nested = "hopper_actuator:\n  ros__parameters:\n    load:\n      mass: 150\n";
        let dotted = "/hopper_actuator:\n  ros__parameters:\n    load.mass: 150.0\n";
        let wild = "/**:\n  ros__parameters:\n    load.mass: 150.0\n";
        for y in [nested, dotted, wild] {
            let s = Settings::default()
                .with_changes(&parse_params_yaml(y, "/hopper_actuator").unwrap())
                .unwrap();
            assert_eq!(s.actuator.load.mass, 150.0);
        }
        // Another node's section does not apply.
        let other = "other_node:\n  ros__parameters:\n    load.mass: 1.0\n";
        assert!(parse_params_yaml(other, "/hopper_actuator")
            .unwrap()
            .is_empty());
        // Namespaced node.
        let ns = "/left_leg/hopper_actuator:\n  ros__parameters:\n    load.mass: 90.0\n";
        assert_eq!(
            parse_params_yaml(ns, "/left_leg/hopper_actuator")
                .unwrap()
                .len(),
            1
        );
    }

    #[test]
    fn refusals_change_nothing() {
        let mut s = Settings::default();
        let before = s.clone();
        let cases: Vec<(&str, ParamValue, &str)> = vec![
            ("load.mass", ParamValue::Double(-1.0), "out of range"),
            ("load.mass", ParamValue::Double(f64::NAN), "finite"),
            ("load.mass", ParamValue::Bool(true), "expects a double"),
            (
                "cylinder.rod_diameter",
                ParamValue::Double(0.03),
                "smaller than",
            ),
            (
                "accumulator.precharge_pressure",
                ParamValue::Double(250e5),
                "below supply_pressure",
            ),
            (
                "supply_pressure",
                ParamValue::Double(90e5),
                "below supply_pressure",
            ),
            (
                "no.such.thing",
                ParamValue::Double(1.0),
                "unknown parameter",
            ),
            (
                "accumulator.polytropic_index",
                ParamValue::Double(2.0),
                "out of range",
            ),
            // 4 mL typed in litres as m^3: 4 L, no miniature accumulator.
            (
                "accumulator.volume",
                ParamValue::Double(4e-3),
                "out of range",
            ),
            (
                "fidelity.spool.enabled",
                ParamValue::Bool(true),
                "needs fidelity.compressibility.enabled",
            ),
            (
                "fidelity.leakage.enabled",
                ParamValue::Bool(true),
                "needs fidelity.compressibility.enabled",
            ),
            (
                "fidelity.compressibility.air_fraction",
                ParamValue::Double(0.5),
                "out of range",
            ),
            (
                "accumulator.thermal_time_constant",
                ParamValue::Double(-1.0),
                "out of range",
            ),
            (
                "accumulator.gas_temperature",
                ParamValue::Double(0.0),
                "out of range",
            ),
            (
                "cylinder.coulomb_friction",
                ParamValue::Double(-10.0),
                "out of range",
            ),
            (
                "cylinder.friction_smoothing_velocity",
                ParamValue::Double(0.0),
                "out of range",
            ),
        ];
        for (name, value, why) in cases {
            let err = s.set_all(&[(name.to_string(), value)]).unwrap_err();
            assert!(err.contains(why), "{name}: '{err}' should say '{why}'");
            assert_eq!(s, before);
        }
        // A batch is atomic: one bad entry refuses the good one too.
        let err = s
            .set_all(&[
                ("load.mass".into(), ParamValue::Double(100.0)),
                ("load.viscous_friction".into(), ParamValue::Double(-5.0)),
            ])
            .unwrap_err();
        assert!(err.contains("load.viscous_friction"));
        assert_eq!(s, before);
        // Precharge above supply is fine with the accumulator off.
        s.set_all(&[
            ("accumulator.enabled".into(), ParamValue::Bool(false)),
            (
                "accumulator.precharge_pressure".into(),
                ParamValue::Double(250e5),
            ),
        ])
        .unwrap();
        assert!(!s.actuator.accumulator.enabled);
        // Integers are taken for doubles, as users type them.
        s.set_all(&[("load.mass".into(), ParamValue::Integer(150))])
            .unwrap();
        assert_eq!(s.actuator.load.mass, 150.0);
    }

    /// The leg's check against the cylinder is the leg's: the actuator alone (as the FMUs
    /// have it) takes a stroke shorter than leg.landing_extension.
    #[test]
    fn the_actuator_alone_does_not_answer_for_the_leg() {
        let mut s = Settings::default();
        s.actuator.cylinder.stroke = 0.05;
        assert!(s.leg.landing_extension > 0.05);
        assert_eq!(s.validate_actuator(), Ok(()));
        let err = s.validate().unwrap_err().to_string();
        assert!(err.contains("leg.landing_extension"), "{err}");
        // The actuator's own cross-field checks stay in both.
        s.actuator.accumulator.precharge_pressure = 250e5;
        for e in [s.validate_actuator(), s.validate()] {
            assert!(e.unwrap_err().to_string().contains("below supply_pressure"));
        }
    }

    #[test]
    fn thermal_and_seal_friction_cross_checks() {
        let mut s = Settings::default();
        let before = s.clone();
        let d = |name: &str, v: f64| (name.to_string(), ParamValue::Double(v));
        // A heat exchange reads the polytropic index as c_p/c_v: it must be above 1 ...
        let err = s
            .set_all(&[
                d("accumulator.thermal_time_constant", 2.0),
                d("accumulator.polytropic_index", 1.0),
            ])
            .unwrap_err();
        assert!(err.contains("must be above 1"), "{err}");
        assert_eq!(s, before);
        // ... which an isothermal polytrope without it need not be.
        s.set_all(&[d("accumulator.polytropic_index", 1.0)])
            .unwrap();
        s.set_all(&[d("accumulator.polytropic_index", 1.4)])
            .unwrap();
        // The smoothing must stay below the Stribeck velocity while there is a Stribeck peak.
        let err = s
            .set_all(&[
                d("cylinder.stribeck_friction", 100.0),
                d("cylinder.friction_smoothing_velocity", 0.02),
            ])
            .unwrap_err();
        assert!(err.contains("below cylinder.stribeck_velocity"), "{err}");
        assert_eq!(s, before);
        // Coulomb friction alone does not care, and a batch can move both together.
        s.set_all(&[
            d("cylinder.coulomb_friction", 200.0),
            d("cylinder.friction_smoothing_velocity", 0.02),
        ])
        .unwrap();
        s.set_all(&[
            d("cylinder.stribeck_friction", 100.0),
            d("cylinder.stribeck_velocity", 0.05),
        ])
        .unwrap();
        let model = crate::scenario::build::LegModel::of;
        let compressible = crate::scenario::build::LegModel::Compressible;
        assert_eq!(model(&s.actuator), compressible);
        let mut t = Settings::default();
        t.set_all(&[
            d("accumulator.thermal_time_constant", 2.0),
            d("accumulator.gas_temperature", 310.0),
        ])
        .unwrap();
        assert_eq!(model(&t.actuator), compressible);
        assert_ne!(model(&Settings::default().actuator), compressible);
    }

    #[test]
    fn string_settings() {
        let mut s = Settings::default();
        assert_eq!(
            s.get("leg.orientation"),
            Some(ParamValue::String("horizontal".into()))
        );
        s.set_all(&[(
            "leg.orientation".into(),
            ParamValue::String("vertical".into()),
        )])
        .unwrap();
        assert_eq!(s.leg.orientation, Orientation::Vertical);
        let before = s.clone();
        let err = s
            .set_all(&[(
                "leg.orientation".into(),
                ParamValue::String("upside_down".into()),
            )])
            .unwrap_err();
        assert!(
            err.contains("leg.orientation") && err.contains("horizontal or vertical"),
            "{err}"
        );
        let err = s
            .set_all(&[("leg.orientation".into(), ParamValue::Double(1.0))])
            .unwrap_err();
        assert!(err.contains("expects a string"), "{err}");
        let err = s
            .set_all(&[("leg.landing_extension".into(), ParamValue::Double(0.5))])
            .unwrap_err();
        assert!(err.contains("cylinder.stroke"), "{err}");
        assert_eq!(s, before);
    }

    #[test]
    fn record_settings_are_typed() {
        let mut s = Settings::default();
        assert_eq!(
            s.get("record.path"),
            Some(ParamValue::String(String::new()))
        );
        assert_eq!(
            s.get("record.split_per_jump"),
            Some(ParamValue::Bool(false))
        );
        assert_eq!(spec("record.path").unwrap().kind(), ParamKind::String);
        s.set_all(&[
            (
                "record.path".into(),
                ParamValue::String("/tmp/bags/run".into()),
            ),
            ("record.split_per_jump".into(), ParamValue::Bool(true)),
        ])
        .unwrap();
        assert_eq!(
            (s.node.record_path.as_str(), s.node.record_split_per_jump),
            ("/tmp/bags/run", true)
        );
        let before = s.clone();
        let err = s
            .set_all(&[("record.path".into(), ParamValue::Double(1.0))])
            .unwrap_err();
        assert!(err.contains("expects a string"), "{err}");
        let err = s
            .set_all(&[(
                "record.split_per_jump".into(),
                ParamValue::String("yes".into()),
            )])
            .unwrap_err();
        assert!(err.contains("expects a bool"), "{err}");
        assert_eq!(s, before);
        // From a parameter file, nested as params/default.yaml has it.
        let y = "hopper_actuator:\n  ros__parameters:\n    record:\n      path: out/bag\n      split_per_jump: true\n";
        let s = Settings::default()
            .with_changes(&parse_params_yaml(y, "/hopper_actuator").unwrap())
            .unwrap();
        assert_eq!(
            (s.node.record_path.as_str(), s.node.record_split_per_jump),
            ("out/bag", true)
        );
    }

    #[test]
    fn bad_files() {
        assert!(parse_params_yaml("[1, 2", "/hopper_actuator").is_err());
        assert!(parse_params_yaml("hopper_actuator: {}", "/hopper_actuator").is_err());
        let unknown = "hopper_actuator:\n  ros__parameters:\n    load.weight: 1.0\n";
        let changes = parse_params_yaml(unknown, "/hopper_actuator").unwrap();
        assert!(Settings::default()
            .with_changes(&changes)
            .unwrap_err()
            .contains("load.weight"));
    }
}
