//! The package's messages and service as serde structs, field for field in `.msg` order
//! (CDR is positional), and their conversion from the physics core's results.

use ros2_client::builtin_interfaces::Time;
use ros2_client::Message;
use serde::{Deserialize, Serialize};

use crate::scenario::actuator::JumpRequest;
use crate::sim::outcome::{HopSample, Phase, Run};

/// ROS 2 package that owns the interfaces.
pub const PACKAGE: &str = "hopper_actuator";

/// History depth of the state topics: a whole jump's burst at real_time_factor 0 (a
/// 0.1 s jump is 100 samples at 1 kHz) fits many times over.
pub const STATE_DEPTH: usize = 1000;

/// `std_msgs/Header`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Header {
    pub stamp: Time,
    pub frame_id: String,
}

impl Header {
    /// Stamped with the wall clock now.
    pub fn now(frame_id: &str) -> Self {
        Header {
            stamp: Time::now(),
            frame_id: frame_id.to_string(),
        }
    }
}

impl Default for Header {
    fn default() -> Self {
        Header {
            stamp: Time::ZERO,
            frame_id: String::new(),
        }
    }
}

/// `JumpCommand.msg`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct JumpCommand {
    pub header: Header,
    pub mode: u8,
    pub target: f64,
    pub hops: u32,
    pub auto_precharge: bool,
}
impl Message for JumpCommand {}

impl JumpCommand {
    pub const MODE_MAX_EFFORT: u8 = 0;
    pub const MODE_TARGET_VELOCITY: u8 = 1;
    pub const MODE_TARGET_HEIGHT: u8 = 2;
}

/// `Pressures.msg` (Pa).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Pressures {
    pub header: Header,
    pub jump_id: u32,
    pub time: f64,
    pub supply: f64,
    pub chamber_a: f64,
    pub chamber_b: f64,
    pub gas: f64,
    pub tank: f64,
}
impl Message for Pressures {}

/// `Flows.msg` (m^3/s, gas volume m^3).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Flows {
    pub header: Header,
    pub jump_id: u32,
    pub time: f64,
    pub valve: f64,
    pub accumulator: f64,
    pub chamber_a: f64,
    pub chamber_b: f64,
    pub gas_volume: f64,
}
impl Message for Flows {}

/// `PistonState.msg`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct PistonState {
    pub header: Header,
    pub jump_id: u32,
    pub time: f64,
    pub position: f64,
    pub velocity: f64,
    pub acceleration: f64,
    pub force: f64,
    pub power: f64,
    pub valve_opening: f64,
    pub in_contact: bool,
    pub phase: u8,
    pub height: f64,
}
impl Message for PistonState {}

impl PistonState {
    pub const PHASE_STANCE: u8 = 0;
    pub const PHASE_FLIGHT: u8 = 1;
    pub const PHASE_LANDING: u8 = 2;
}

/// `JumpResult.msg`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct JumpResult {
    pub header: Header,
    pub jump_id: u32,
    pub success: bool,
    pub message: String,
    pub end_reason: String,
    pub takeoff_velocity: f64,
    pub kinetic_energy: f64,
    pub supply_energy: f64,
    pub energy_residual: f64,
    pub work_amplification: f64,
    pub separation_time: f64,
    pub separation_position: f64,
    pub peak_power: f64,
    pub precharge_pressure: f64,
    pub accumulator_volume: f64,
    pub accumulator_enabled: bool,
    pub peak_chamber_a_pressure: f64,
    pub peak_chamber_b_pressure: f64,
    pub peak_gas_pressure: f64,
    pub sample_count: u32,
    pub mode: u8,
    pub target: f64,
    pub hop: u32,
    pub hops: u32,
    pub apex_height: f64,
    pub peak_landing_force: f64,
    pub landing_energy_recovered: f64,
}
impl Message for JumpResult {}

/// `OptimizePrecharge.srv` request.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct OptimizePrechargeRequest {
    pub volume: f64,
    pub apply: bool,
}
impl Message for OptimizePrechargeRequest {}

/// `OptimizePrecharge.srv` response.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct OptimizePrechargeResponse {
    pub success: bool,
    pub message: String,
    pub optimal_precharge: f64,
    pub kinetic_energy: f64,
    pub work_amplification: f64,
}
impl Message for OptimizePrechargeResponse {}

/// The three state messages of one sample of a run: its numbers, the leg's phase and the
/// body's height.
pub fn state_messages(
    h: &HopSample,
    jump_id: u32,
    header: &Header,
) -> (Pressures, Flows, PistonState) {
    let s = &h.sample;
    let pressures = Pressures {
        header: header.clone(),
        jump_id,
        time: s.time,
        supply: s.p_supply,
        chamber_a: s.p_a,
        chamber_b: s.p_b,
        gas: s.p_gas,
        tank: s.p_tank,
    };
    let flows = Flows {
        header: header.clone(),
        jump_id,
        time: s.time,
        valve: s.q_valve,
        accumulator: s.q_accumulator,
        chamber_a: s.q_a,
        chamber_b: s.q_b,
        gas_volume: s.gas_volume,
    };
    let piston = PistonState {
        header: header.clone(),
        jump_id,
        time: s.time,
        position: s.position,
        velocity: s.velocity,
        acceleration: s.acceleration,
        force: s.force,
        power: s.power,
        valve_opening: s.valve_opening,
        in_contact: s.in_contact,
        phase: match h.phase {
            Phase::Stance => PistonState::PHASE_STANCE,
            Phase::Flight => PistonState::PHASE_FLIGHT,
            Phase::Landing => PistonState::PHASE_LANDING,
        },
        height: h.height,
    };
    (pressures, flows, piston)
}

impl JumpResult {
    /// Hop `k` of `run`, with the command that asked for it (`None`: a live run, which
    /// has none: `mode`, `target` and `hops` 0).
    pub fn of_hop(
        run: &Run,
        k: usize,
        command: Option<&JumpRequest>,
        jump_id: u32,
        header: Header,
    ) -> Self {
        let (h, acc) = (&run.hops[k], &run.accumulator);
        let mut m = JumpResult {
            header,
            jump_id,
            success: true,
            message: String::new(),
            end_reason: h.takeoff_reason.as_str().to_string(),
            takeoff_velocity: h.takeoff_velocity,
            kinetic_energy: h.kinetic_energy,
            supply_energy: h.supply_energy,
            energy_residual: run.energy.residual,
            work_amplification: run.work_amplification(k),
            separation_time: h.takeoff_time,
            separation_position: h.takeoff_extension,
            peak_power: h.peak_power,
            precharge_pressure: acc.precharge_pressure,
            accumulator_volume: acc.volume,
            accumulator_enabled: acc.enabled,
            peak_chamber_a_pressure: h.peak_chamber_a_pressure,
            peak_chamber_b_pressure: h.peak_chamber_b_pressure,
            peak_gas_pressure: h.peak_gas_pressure,
            sample_count: u32::try_from(run.samples_of(k).len()).unwrap_or(u32::MAX),
            mode: command.map_or(0, |c| c.mode.code()),
            target: command.map_or(0.0, |c| c.target),
            hop: h.index,
            hops: command.map_or(0, |c| c.hops),
            apex_height: h.apex_height,
            // 0 when there was no landing.
            peak_landing_force: h.peak_landing_force.unwrap_or(0.0),
            landing_energy_recovered: h.landing_energy_recovered.unwrap_or(0.0),
        };
        m.message = m.description();
        m
    }

    /// The `message` of a hop's result: the [`JumpResult::summary_line`], and for a hop
    /// with a flight or of several its apex, landing peak and energy back ("hop k/n" of
    /// a command's n, "hop k" of a live run's).
    pub fn description(&self) -> String {
        let line = self.summary_line();
        if !(self.hops > 1 || self.apex_height > 0.0) {
            return line;
        }
        let of = if self.hops > 0 {
            format!("/{}", self.hops)
        } else {
            String::new()
        };
        format!(
            "{line}; hop {}{of}: apex {:.4} m, landing peak {:.0} N, {:.2} J back into the accumulator",
            self.hop, self.apex_height, self.peak_landing_force, self.landing_energy_recovered
        )
    }

    /// A refused command: jump_id 0, numbers zero, `reason` in `message`.
    pub fn refused(reason: &str, header: Header) -> Self {
        JumpResult {
            header,
            jump_id: 0,
            success: false,
            message: reason.to_string(),
            ..Default::default()
        }
    }

    /// One line with the result's numbers, for `message` and the log.
    pub fn summary_line(&self) -> String {
        let acc = if self.accumulator_enabled {
            format!(
                "accumulator {:.1} mL at {:.2} bar",
                self.accumulator_volume * 1e6,
                self.precharge_pressure / 1e5
            )
        } else {
            "no accumulator".to_string()
        };
        format!(
            "jump {}: {} at t={:.4} s x={:.4} m, v={:.4} m/s, E_k={:.2} J, supply {:.2} J, \
             amplification {:.3}, peak p_a {:.2} bar, {}, {} samples",
            self.jump_id,
            self.end_reason,
            self.separation_time,
            self.separation_position,
            self.takeoff_velocity,
            self.kinetic_energy,
            self.supply_energy,
            self.work_amplification,
            self.peak_chamber_a_pressure / 1e5,
            acc,
            self.sample_count
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::actuator::ActuatorParams;
    use crate::scenario::jump::simulate_with_baseline;
    use crate::sim::options::SimOptions;

    #[test]
    fn sample_conversion_keeps_every_field() {
        let report = simulate_with_baseline(
            &ActuatorParams::default(),
            &SimOptions::default().with_rate(1000.0),
        )
        .unwrap();
        let s = report.trace[10].sample;
        let h = Header::now("hopper_actuator");
        let (p, f, x) = state_messages(&report.trace[10], 7, &h);
        assert_eq!((p.jump_id, f.jump_id, x.jump_id), (7, 7, 7));
        assert_eq!((p.time, f.time, x.time), (s.time, s.time, s.time));
        assert_eq!(p.header.frame_id, "hopper_actuator");
        assert_eq!(
            (p.supply, p.chamber_a, p.chamber_b, p.gas, p.tank),
            (s.p_supply, s.p_a, s.p_b, s.p_gas, s.p_tank)
        );
        assert_eq!(
            (
                f.valve,
                f.accumulator,
                f.chamber_a,
                f.chamber_b,
                f.gas_volume
            ),
            (s.q_valve, s.q_accumulator, s.q_a, s.q_b, s.gas_volume)
        );
        assert_eq!(
            (
                x.position,
                x.velocity,
                x.acceleration,
                x.force,
                x.power,
                x.valve_opening
            ),
            (
                s.position,
                s.velocity,
                s.acceleration,
                s.force,
                s.power,
                s.valve_opening
            )
        );
        assert!(x.in_contact);
        assert_eq!(x.phase, PistonState::PHASE_STANCE);
        assert_eq!(x.height, s.position);
    }

    #[test]
    fn result_from_report() {
        let report = simulate_with_baseline(
            &ActuatorParams::default(),
            &SimOptions::default().with_rate(1000.0),
        )
        .unwrap();
        let (s, h) = (&report, &report.hops[0]);
        let r = JumpResult::of_hop(&report, 0, None, 3, Header::default());
        assert!(r.success);
        assert_eq!(r.jump_id, 3);
        assert_eq!(r.end_reason, h.takeoff_reason.as_str());
        assert_eq!(r.takeoff_velocity, h.takeoff_velocity);
        assert_eq!(r.kinetic_energy, h.kinetic_energy);
        assert_eq!(r.supply_energy, s.energy.supply);
        assert_eq!(r.energy_residual, s.energy.residual);
        assert_eq!(
            r.work_amplification,
            h.kinetic_energy / report.baseline_kinetic_energy.unwrap()
        );
        assert_eq!(r.separation_time, h.takeoff_time);
        assert_eq!(r.precharge_pressure, 92.3e5);
        assert_eq!(r.accumulator_volume, 40e-6);
        assert!(r.accumulator_enabled);
        assert_eq!(r.sample_count as usize, report.trace.len());
        // The paper's jump, 1.152 m/s to its last digit.
        crate::accuracy::close_over(
            "the result's takeoff velocity against 1.152 m/s (m/s)",
            r.takeoff_velocity,
            1.152,
            1.0,
            5e-4,
        );
        assert!(
            r.message.contains("jump 3") && r.message.contains("m/s"),
            "{}",
            r.message
        );

        let refused = JumpResult::refused("bad mode", Header::default());
        assert!(!refused.success);
        assert_eq!(refused.jump_id, 0);
        assert_eq!(refused.message, "bad mode");
        assert_eq!(refused.takeoff_velocity, 0.0);
    }

    #[test]
    fn cdr_layout_matches_msg_order() {
        // Pressures: header (sec i32, nanosec u32, frame_id string) then u32 + six f64.
        let p = Pressures {
            header: Header {
                stamp: Time::from_nanos(1_500_000_000),
                frame_id: "ab".into(),
            },
            jump_id: 5,
            time: 1.0,
            ..Default::default()
        };
        use rustdds::no_key::SerializerAdapter;
        let bytes = rustdds::CDRSerializerAdapter::<Pressures>::to_bytes(&p).unwrap();
        assert_eq!(&bytes[0..4], &1i32.to_le_bytes()); // sec
        assert_eq!(&bytes[4..8], &500_000_000u32.to_le_bytes()); // nanosec
        assert_eq!(&bytes[8..12], &3u32.to_le_bytes()); // "ab\0"
        assert_eq!(&bytes[12..15], b"ab\0");
        assert_eq!(&bytes[16..20], &5u32.to_le_bytes()); // jump_id, aligned to 4
        assert_eq!(&bytes[24..32], &1.0f64.to_le_bytes()); // time, aligned to 8
        assert_eq!(bytes.len(), 24 + 6 * 8);
    }
}

/// `ValveCommand.msg`: the external valve command (control.source external).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct ValveCommand {
    pub header: Header,
    /// Signed spool opening u in [-1, 1].
    pub opening: f64,
}
impl Message for ValveCommand {}

/// `rosgraph_msgs/msg/Clock`: simulated time on `/clock` (lock-step).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Clock {
    pub clock: Time,
}
impl Message for Clock {}

/// `std_srvs/srv/Trigger` request: no fields; rosidl gives an empty struct one byte.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct TriggerRequest {
    pub structure_needs_at_least_one_member: u8,
}
impl Message for TriggerRequest {}

/// `std_srvs/srv/Trigger` response.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct TriggerResponse {
    pub success: bool,
    pub message: String,
}
impl Message for TriggerResponse {}

/// `Hop.action` goal: JumpCommand's fields without the header.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct HopGoal {
    pub mode: u8,
    pub target: f64,
    pub hops: u32,
    pub auto_precharge: bool,
}
impl Message for HopGoal {}

/// `Hop.action` result.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct HopOutcome {
    pub success: bool,
    pub message: String,
    /// One per hop done.
    pub hops: Vec<JumpResult>,
}
impl Message for HopOutcome {}

/// `Hop.action` feedback.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct HopFeedback {
    pub jump_id: u32,
    pub hop: u32,
    pub phase: u8,
    pub time: f64,
    pub position: f64,
    pub velocity: f64,
    pub height: f64,
    pub chamber_a_pressure: f64,
    pub chamber_b_pressure: f64,
    pub gas_pressure: f64,
}
impl Message for HopFeedback {}

impl HopFeedback {
    /// The feedback of one published sample of hop `hop`.
    pub fn of(h: &HopSample, jump_id: u32, hop: u32) -> Self {
        let (_, _, x) = state_messages(h, jump_id, &Header::default());
        HopFeedback {
            jump_id,
            hop,
            phase: x.phase,
            time: h.sample.time,
            position: h.sample.position,
            velocity: h.sample.velocity,
            height: h.height,
            chamber_a_pressure: h.sample.p_a,
            chamber_b_pressure: h.sample.p_b,
            gas_pressure: h.sample.p_gas,
        }
    }
}

/// `diagnostic_msgs/msg/KeyValue`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct KeyValue {
    pub key: String,
    pub value: String,
}

/// `diagnostic_msgs/msg/DiagnosticStatus`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct DiagnosticStatus {
    /// OK, WARN, ERROR or STALE.
    pub level: u8,
    pub name: String,
    pub message: String,
    pub hardware_id: String,
    pub values: Vec<KeyValue>,
}

impl DiagnosticStatus {
    pub const OK: u8 = 0;
    pub const WARN: u8 = 1;
    pub const ERROR: u8 = 2;
}

/// `diagnostic_msgs/msg/DiagnosticArray` (`/diagnostics`).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct DiagnosticArray {
    pub header: Header,
    pub status: Vec<DiagnosticStatus>,
}
impl Message for DiagnosticArray {}
