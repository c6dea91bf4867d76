//! The JSON objects `hopper_sim --json` prints (SI units), pretty-printed.

use serde_json::{json, Map, Value};

use super::runs::Command;
use crate::interfaces::messages::{Header, JumpResult};
use crate::params::actuator::ActuatorParams;
use crate::scenario::optimize::Optimum;
use crate::sim::leg::{HopRun, Target};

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

/// The fields of a JumpResult message without `header`, `jump_id`, `success`,
/// `message`, `sample_count`, `hops` and those in `without`: the numbers the node
/// publishes, under their names in the message.
fn result_fields(m: &JumpResult, without: &[&str]) -> Map<String, Value> {
    let mut o = object(serde_json::to_value(m).expect("plain numbers serialise"));
    for key in [
        "header",
        "jump_id",
        "success",
        "message",
        "sample_count",
        "hops",
    ]
    .iter()
    .chain(without)
    {
        o.remove(*key);
    }
    o
}

/// `hopper_sim jump --json`: the paper's jump (its JumpResult's numbers with the energy
/// audit, the switch events and the accumulator's oil) and its work amplification.
pub fn jump(run: &HopRun) -> String {
    let m = JumpResult::of_hop(run, 0, None, 0, Header::default());
    let per_command = ["mode", "target", "hop", "apex_height"];
    let landing = ["peak_landing_force", "landing_energy_recovered"];
    let mut o = result_fields(&m, &[&per_command[..], &landing[..]].concat());
    o.extend(object(json!({
        "energy": run.energy,
        "peak_oil_volume": run.peak_oil_volume,
        "accumulator_empty_time": run.accumulator_empty_time(),
        "baseline_kinetic_energy": run.baseline_kinetic_energy,
        "events": run.events,
        "steps": run.steps,
    })));
    pretty(&o)
}

/// `hopper_sim jump --velocity/--auto-precharge --json`: the node's JumpResult for the
/// command, without the trace range, with the command's `mode` and `target`.
pub fn commanded(c: &Command, run: &HopRun) -> String {
    let mut m = JumpResult::of_hop(run, 0, None, 0, Header::default());
    (m.mode, m.target) = c.mode_target();
    pretty(&result_fields(&m, &[]))
}

/// `hopper_sim hop --json`: the target, every hop and the run's energy.
pub fn hops(target: Target, params: &ActuatorParams, run: &HopRun) -> String {
    let v = json!({
        "target": match target {
            Target::MaxEffort => json!({"mode": "max_effort"}),
            Target::Velocity(v) => json!({"mode": "target_velocity", "value": v}),
            Target::Height(h) => json!({"mode": "target_height", "value": h}),
        },
        "precharge_pressure": params.accumulator.precharge_pressure,
        "fidelity": if params.needs_compressible_model() { "compressible" } else { "paper" },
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
