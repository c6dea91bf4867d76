//! The JSON objects `hopper_sim --json` prints (SI units), pretty-printed.

use serde_json::{json, Map, Value};

use super::runs::{Commanded, Hops};
use crate::scenario::actuator::HopReport;
use crate::scenario::jump::JumpReport;
use crate::scenario::optimize::Optimum;
use crate::sim::leg::Target;

fn pretty(v: &impl serde::Serialize) -> String {
    // Structs of numbers, strings and flags with derived Serialize: no error case.
    serde_json::to_string_pretty(v).expect("plain numbers serialise")
}

/// The fields of a `json!({...})`.
fn object(v: Value) -> Map<String, Value> {
    match v {
        Value::Object(o) => o,
        _ => unreachable!("json! of braces is an object"),
    }
}

/// The numbers of a JumpResult, as the node publishes them for `r` (SI units, no trace
/// range): what `jump --json` and `jump --velocity/--auto-precharge --json` share.
fn result_fields(r: &HopReport) -> Map<String, Value> {
    let h = &r.hop;
    object(json!({
        "end_reason": h.takeoff_reason.as_str(),
        "takeoff_velocity": h.takeoff_velocity,
        "kinetic_energy": h.kinetic_energy,
        "supply_energy": h.supply_energy,
        "energy_residual": r.energy_residual,
        "work_amplification": r.work_amplification,
        "separation_time": h.takeoff_time,
        "separation_position": h.takeoff_extension,
        "peak_power": h.peak_power,
        "peak_chamber_a_pressure": h.peak_chamber_a_pressure,
        "peak_chamber_b_pressure": h.peak_chamber_b_pressure,
        "peak_gas_pressure": h.peak_gas_pressure,
        "accumulator_enabled": r.accumulator.enabled,
        "precharge_pressure": r.accumulator.precharge_pressure,
        "accumulator_volume": r.accumulator.volume,
    }))
}

/// `hopper_sim jump --json`: the paper's jump (its JumpResult's numbers with the energy
/// audit, the switch events and the accumulator's oil) and its work amplification.
pub fn jump(r: &JumpReport) -> String {
    let s = &r.jump.summary;
    let mut o = result_fields(&HopReport::of_jump(r));
    o.extend(object(json!({
        "energy": s.energy,
        "peak_oil_volume": s.peak_oil_volume,
        "accumulator_empty_time": s.accumulator_empty_time,
        "baseline_kinetic_energy": r.baseline_kinetic_energy,
        "events": s.events,
        "steps": s.steps,
    })));
    pretty(&o)
}

/// `hopper_sim jump --velocity/--auto-precharge --json`: the node's JumpResult for the
/// command, without the trace range, with the command's `mode` and `target`.
pub fn commanded(c: &Commanded) -> String {
    let (mode, target) = c.command.mode_target();
    let r = c.result();
    let mut o = result_fields(r);
    o.extend(object(json!({
        "hop": r.hop.index,
        "apex_height": r.hop.apex_height,
        // 0 when there was no landing, as in the message.
        "peak_landing_force": r.hop.peak_landing_force.unwrap_or(0.0),
        "landing_energy_recovered": r.hop.landing_energy_recovered.unwrap_or(0.0),
        "mode": mode,
        "target": target,
    })));
    pretty(&o)
}

/// `hopper_sim hop --json`: the target, every hop and the run's energy.
pub fn hops(h: &Hops) -> String {
    let (params, run) = (&h.params, &h.run);
    let v = json!({
        "target": match h.target {
            Target::MaxEffort => json!({"mode": "max_effort"}),
            Target::Velocity(v) => json!({"mode": "target_velocity", "value": v}),
            Target::Height(h) => json!({"mode": "target_height", "value": h}),
        },
        "precharge_pressure": params.accumulator.precharge_pressure,
        "fidelity": crate::scenario::build::LegModel::of(params).name(),
        "hops": run.hops,
        "energy": run.energy,
        "potential_energy": run.potential_energy,
        "impact_loss": run.impact_loss,
        "end_time": run.end_time,
    });
    pretty(&v)
}

/// `hopper_sim optimize --json`.
pub fn optimum(o: &Optimum) -> String {
    pretty(o)
}
