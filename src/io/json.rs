//! The JSON objects `hopper_sim --json` prints (SI units), pretty-printed.

use serde_json::json;

use super::runs::{Commanded, Hops};
use crate::hop::Target;
use crate::jump::JumpReport;
use crate::optimize::Optimum;

fn pretty(v: &impl serde::Serialize) -> String {
    // Structs of numbers, strings and flags with derived Serialize: no error case.
    serde_json::to_string_pretty(v).expect("plain numbers serialise")
}

/// `hopper_sim jump --json`: the paper's jump and its work amplification.
pub fn jump(r: &JumpReport) -> String {
    let s = &r.jump.summary;
    let v = json!({
        "takeoff_velocity": s.takeoff_velocity,
        "kinetic_energy": s.kinetic_energy,
        "separation_time": s.separation_time,
        "separation_position": s.separation_position,
        "end_reason": s.end_reason.as_str(),
        "supply_energy": s.energy.supply,
        "energy_residual": s.energy.residual,
        "energy": s.energy,
        "peak_power": s.peak_power,
        "peak_chamber_a_pressure": s.peak_chamber_a_pressure,
        "peak_chamber_b_pressure": s.peak_chamber_b_pressure,
        "peak_gas_pressure": s.peak_gas_pressure,
        "peak_oil_volume": s.peak_oil_volume,
        "accumulator_enabled": s.accumulator_enabled,
        "accumulator_empty_time": s.accumulator_empty_time,
        "precharge_pressure": s.precharge_pressure,
        "accumulator_volume": s.accumulator_volume,
        "work_amplification": r.work_amplification,
        "baseline_kinetic_energy": r.baseline_kinetic_energy,
        "events": s.events,
        "steps": s.steps,
    });
    pretty(&v)
}

/// `hopper_sim jump --velocity/--auto-precharge --json`: the node's JumpResult for the
/// command, without the trace range, with the command's `mode` and `target`.
pub fn commanded(c: &Commanded) -> String {
    let (mode, target) = c.command.mode_target();
    let mut v = serde_json::to_value(c.result()).expect("plain numbers serialise");
    if let Some(o) = v.as_object_mut() {
        o.remove("samples");
        o.insert("mode".into(), json!(mode));
        o.insert("target".into(), json!(target));
    }
    pretty(&v)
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
