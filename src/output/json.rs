//! The JSON objects `hopper_sim --json` prints (SI units), pretty-printed.

use serde_json::{json, Map, Value};

use super::runs::Command;
use crate::params::actuator::ActuatorParams;
use crate::scenario::optimize::Optimum;
use crate::sim::leg::Target;
use crate::sim::outcome::Run;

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

/// Hop `k`'s fields that its JumpResult message publishes, under the message's names,
/// without the trace range: serde of the hop's result and of the accumulator setting.
fn result_fields(run: &Run, k: usize) -> Map<String, Value> {
    let mut hop = object(json!(run.hops[k]));
    // The message's names for the push's end.
    for (from, to) in [
        ("takeoff_reason", "end_reason"),
        ("takeoff_time", "separation_time"),
        ("takeoff_extension", "separation_position"),
    ] {
        let v = hop.remove(from).expect("a hop's result has it");
        hop.insert(to.into(), v);
    }
    let published = [
        "end_reason",
        "takeoff_velocity",
        "kinetic_energy",
        "supply_energy",
        "separation_time",
        "separation_position",
        "peak_power",
        "peak_chamber_a_pressure",
        "peak_chamber_b_pressure",
        "peak_gas_pressure",
    ];
    hop.retain(|key, _| published.contains(&key.as_str()));
    hop.extend(object(json!(run.accumulator)));
    hop.extend(object(json!({
        "energy_residual": run.energy.residual,
        "work_amplification": run.work_amplification(k),
    })));
    hop
}

/// `hopper_sim jump --json`: the paper's jump (its JumpResult's numbers with the energy
/// audit, the switch events and the accumulator's oil) and its work amplification.
pub fn jump(run: &Run) -> String {
    pretty(&jump_value(run))
}

/// [`jump`]'s object as a value (the Python binding's result dict).
pub fn jump_value(run: &Run) -> Value {
    let mut o = result_fields(run, 0);
    o.extend(object(json!({
        "energy": run.energy,
        "peak_oil_volume": run.peak_oil_volume,
        "accumulator_empty_time": run.accumulator_empty_time(),
        "baseline_kinetic_energy": run.baseline_kinetic_energy,
        "events": run.events,
        "steps": run.steps,
    })));
    Value::Object(o)
}

/// `hopper_sim jump --velocity/--auto-precharge --json`: the node's JumpResult for the
/// command, without the trace range, with the command's `mode` and `target`.
pub fn commanded(c: &Command, run: &Run) -> String {
    pretty(&commanded_value(c, run))
}

/// [`commanded`]'s object as a value.
pub fn commanded_value(c: &Command, run: &Run) -> Value {
    let (mode, target) = c.mode_target();
    let h = &run.hops[0];
    let mut o = result_fields(run, 0);
    o.extend(object(json!({
        "hop": h.index,
        "apex_height": h.apex_height,
        // 0 when there was no landing, as in the message.
        "peak_landing_force": h.peak_landing_force.unwrap_or(0.0),
        "landing_energy_recovered": h.landing_energy_recovered.unwrap_or(0.0),
        "mode": mode,
        "target": target,
    })));
    Value::Object(o)
}

/// `hopper_sim hop --json`: the target, every hop and the run's energy.
pub fn hops(target: Target, params: &ActuatorParams, run: &Run) -> String {
    pretty(&hops_value(target, params, run))
}

/// [`hops`]'s object as a value.
pub fn hops_value(target: Target, params: &ActuatorParams, run: &Run) -> Value {
    json!({
        "target": match target {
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
    })
}

/// `hopper_sim optimize --json`.
pub fn optimum(o: &Optimum) -> String {
    pretty(o)
}
