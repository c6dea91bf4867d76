//! The jumps in a recorded bag: its state streams and results decoded with the same CDR
//! deserializer the node's subscriptions use, grouped by `jump_id`, as plot series.

use std::collections::BTreeMap;

use serde::de::DeserializeOwned;

use super::plot::{HopSeries, JumpSeries};
use crate::interfaces::messages::{Flows, JumpResult, PistonState, Pressures};
use crate::record::cdr::from_cdr;
use crate::record::read::Bag;
use crate::record::schemas::{FLOWS, JUMP_RESULT, PISTON_STATE, PRESSURES};

/// One jump as recorded.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RecordedJump {
    pub jump_id: u32,
    pub pressures: Vec<Pressures>,
    pub flows: Vec<Flows>,
    pub piston: Vec<PistonState>,
    /// One per hop (a single jump has one); empty when recording stopped before the
    /// first hop ended.
    pub results: Vec<JumpResult>,
}

fn decode_all<T: DeserializeOwned>(bag: &Bag, type_name: &str) -> Result<Vec<T>, String> {
    bag.messages
        .iter()
        .filter(|m| m.type_name == type_name)
        .map(|m| {
            from_cdr(&m.data)
                .map_err(|e| format!("{} message {} on {}: {e}", type_name, m.sequence, m.topic))
        })
        .collect()
}

/// The bag's jumps by `jump_id`, found by message type (so remapped topics work).
/// Refused commands (JumpResult with jump_id 0) are left out.
pub fn recorded_jumps(bag: &Bag) -> Result<Vec<RecordedJump>, String> {
    let mut jumps: BTreeMap<u32, RecordedJump> = BTreeMap::new();
    fn entry(jumps: &mut BTreeMap<u32, RecordedJump>, id: u32) -> &mut RecordedJump {
        jumps.entry(id).or_insert_with(|| RecordedJump {
            jump_id: id,
            ..Default::default()
        })
    }
    for p in decode_all::<Pressures>(bag, PRESSURES)? {
        entry(&mut jumps, p.jump_id).pressures.push(p);
    }
    for f in decode_all::<Flows>(bag, FLOWS)? {
        entry(&mut jumps, f.jump_id).flows.push(f);
    }
    for x in decode_all::<PistonState>(bag, PISTON_STATE)? {
        entry(&mut jumps, x.jump_id).piston.push(x);
    }
    for r in decode_all::<JumpResult>(bag, JUMP_RESULT)? {
        if r.success && r.jump_id != 0 {
            let id = r.jump_id;
            entry(&mut jumps, id).results.push(r);
        }
    }
    Ok(jumps.into_values().collect())
}

impl RecordedJump {
    /// The JumpResult of a single jump (not of a hop sequence).
    pub fn single_result(&self) -> Option<&JumpResult> {
        match self.results.as_slice() {
            [r] if r.hops <= 1 => Some(r),
            _ => None,
        }
    }

    /// Legend label: the jump id and its accumulator (from the first JumpResult), the
    /// hops of a hop sequence.
    pub fn label(&self) -> String {
        let hops = match self.results.first() {
            Some(r) if r.hops > 1 => format!(", {} of {} hops", self.results.len(), r.hops),
            _ => String::new(),
        };
        match self.results.first() {
            Some(r) if r.accumulator_enabled => format!(
                "jump {}: {:.0} mL at {:.1} bar{hops}",
                self.jump_id,
                r.accumulator_volume * 1e6,
                r.precharge_pressure / 1e5
            ),
            Some(_) => format!("jump {}: no accumulator{hops}", self.jump_id),
            None => format!("jump {} (interrupted)", self.jump_id),
        }
    }

    /// The supply pressure the jump ran with (Pa), from its first Pressures sample.
    pub fn supply_pressure(&self) -> Option<f64> {
        self.pressures.first().map(|p| p.supply)
    }

    /// The hop cycle's series when the jump has a flight phase (vertical leg), else `None`.
    pub fn hop_series(&self) -> Option<HopSeries> {
        let n = self.pressures.len().min(self.piston.len());
        let (p, x) = (&self.pressures[..n], &self.piston[..n]);
        if !x.iter().any(|s| s.phase == PistonState::PHASE_FLIGHT) {
            return None;
        }
        Some(HopSeries {
            label: self.label(),
            time: x.iter().map(|s| s.time).collect(),
            body_height: x.iter().map(|s| s.height).collect(),
            foot_height: x.iter().map(|s| s.height - s.position).collect(),
            p_a: p.iter().map(|s| s.chamber_a).collect(),
            p_b: p.iter().map(|s| s.chamber_b).collect(),
            p_gas: p.iter().map(|s| s.gas).collect(),
            flight: x
                .iter()
                .map(|s| s.phase == PistonState::PHASE_FLIGHT)
                .collect(),
        })
    }

    /// Plot series. The three streams carry the same samples; a stream cut short by a
    /// stop mid-jump shortens all of them to the common length.
    pub fn series(&self) -> JumpSeries {
        let n = self
            .pressures
            .len()
            .min(self.flows.len())
            .min(self.piston.len());
        let (p, f, x) = (&self.pressures[..n], &self.flows[..n], &self.piston[..n]);
        JumpSeries {
            label: self.label(),
            time: x.iter().map(|s| s.time).collect(),
            velocity: x.iter().map(|s| s.velocity).collect(),
            q_valve: f.iter().map(|s| s.valve).collect(),
            q_accumulator: f.iter().map(|s| s.accumulator).collect(),
            q_a: f.iter().map(|s| s.chamber_a).collect(),
            power: x.iter().map(|s| s.power).collect(),
            p_a: p.iter().map(|s| s.chamber_a).collect(),
            // The free load at its takeoff velocity: a single jump only.
            takeoff: self
                .single_result()
                .map(|r| (r.separation_time, r.takeoff_velocity)),
            peak_power: (!self.results.is_empty()).then(|| {
                self.results
                    .iter()
                    .map(|r| r.peak_power)
                    .fold(0.0, f64::max)
            }),
        }
    }
}
