//! The code's own numbers, pinned in `tests/golden.json` (written and checked by
//! `tests/golden.rs`; refresh with [`UPDATE_COMMAND`] after an intended change, and review
//! the diff of the file).
//!
//! From any integration test: `mod common;`, then e.g.
//! `common::golden::value("paper.accumulator_40ml.takeoff_velocity")` (a number),
//! `text("paper.no_accumulator.end_reason")`, `integer("node.jump_result.sample_count")`,
//! `optional("fidelity_table.no_accumulator.air.accumulator_empty_time")` (null = `None`).
//!
//! The file is one flat JSON object, one `"key": value` per line, keys sorted. Keys are
//! dotted paths, `<section>.<case>.<quantity>`; quantities are SI (m/s, J, s, m, N, Pa,
//! W) unless the name says otherwise:
//!
//! - `paper.{no_accumulator,accumulator_40ml}.*`: the paper-fidelity jump at the default
//!   tolerances (`SimOptions::default()`, rtol 1e-10; `hopper_sim jump --json`): `takeoff_velocity`,
//!   `kinetic_energy`, `supply_energy`, `separation_time`, `separation_position`,
//!   `end_reason`, `accumulator_empty_time` (null without accumulator),
//!   `work_amplification`, `baseline_kinetic_energy`, `energy_residual`, `peak_power`,
//!   `peak_chamber_a_pressure`, `peak_gas_pressure`, `steps`; `paper.settings` the
//!   parameters (Debug).
//! - `compressible.{no_accumulator,accumulator_40ml}.*`: the same with
//!   `FidelityParams::compressible()` at the default `stiff_rtol` 1e-7 (`hopper_sim jump
//!   --json -p fidelity.compressibility.enabled:=true`).
//! - `node.jump_result.*`: the node's JumpResult for the default JumpCommand at
//!   state_rate_hz 1000 (`launch_scripts/run_jump.sh`): `takeoff_velocity`, `end_reason`,
//!   `kinetic_energy`, `supply_energy`, `energy_residual`, `work_amplification`,
//!   `separation_time`, `separation_position`, `precharge_pressure`, `sample_count`.
//! - `optimize.volume_{10,20,40,80}ml.*`: `optimal_precharge` (Pa), `kinetic_energy`,
//!   `takeoff_velocity`, `work_amplification`, `baseline_kinetic_energy`, `evaluations`
//!   (`hopper_sim optimize --volume V`, default tolerances and search).
//! - `fidelity_table.{accumulator_40ml,no_accumulator}.<row>.*`, rows `paper`,
//!   `compressible`, `dead_volumes_10ml`, `air`, `spool_150hz`, `spool_100hz`,
//!   `spool_200hz`, `throttle`, `leakage`, `all_effects` (no `throttle` and
//!   `dead_volumes_10ml` without accumulator): `takeoff_velocity`, `kinetic_energy`,
//!   `separation_time`, `accumulator_empty_time`, `end_reason`, `energy_residual`, `steps`,
//!   at rtol = stiff_rtol = 1e-8 (`examples/fidelity_table.rs`);
//!   `fidelity_table.settings.<row>` each row's `FidelityParams` (Debug).
//! - `hops.{paper,compressible,all_effects}.{max_effort,height_50mm}.*`: the vertical leg
//!   (`examples/hops.rs`): 5 max-effort hops and 3 hops at a 0.05 m apex target, default
//!   tolerances, 1 kHz trace. Run: `hop_count`, `end_time`, `energy_supply`,
//!   `energy_residual`, `impact_loss`, `potential_energy`; per hop `hop<N>.` (N from 1):
//!   `takeoff_velocity`, `takeoff_reason`, `takeoff_time`, `takeoff_extension`,
//!   `apex_height`, `kinetic_energy`, `supply_energy`, `peak_landing_force`,
//!   `landing_energy_recovered`, `landing_bottom_extension` (null without a landing).
//!   `hops.settings.leg` and `hops.settings.<fidelity>` the settings (Debug).
//! - `target.*`: `target.velocity_1ms.*` (`hopper_sim jump --velocity 1.0`, the node's
//!   MODE_TARGET_VELOCITY), `target.auto_precharge.*` (`jump --auto-precharge`),
//!   `target.velocity_1ms_auto_precharge.*` (both), each with `takeoff_velocity`,
//!   `end_reason`, `kinetic_energy`, `supply_energy`, `work_amplification`,
//!   `separation_time`, `precharge_pressure`; `target.horizontal_velocity_1ms.takeoff_velocity`
//!   (`simulate_hops`, no trace); `target.reachable_maximum.{accumulator_40ml,no_accumulator}`
//!   (`hop::reachable_maximum`, the limit a refused target quotes).
//! - The numbers the docs' prose quotes (tests/golden.rs, `docs_*`):
//!   `paper.accumulator_40ml.gas_gives_oil_fraction` (Fig. 4), `paper.accumulator_40ml_rtol_1e-14.*`,
//!   `energy_balance.<case>.*` (tests/physics.rs's settings), `target.accuracy.*` (the worst
//!   target miss at paper fidelity), `node.jump_result_10khz.sample_count`,
//!   `node.height_30mm_3_hops.sample_count`, `fidelity_extra.*` (a 30 Hz spool, stiff oil),
//!   `compressible_all_effects.*` (every effect at the default stiff_rtol and at 1e-10),
//!   `components.accumulator_40ml.{heat_tau_0.01s,isothermal}.*` and every components
//!   case's `supply_energy`, `separation_position`; `fidelity_table.*.supply_energy`;
//!   `hops.<fidelity>.height_30mm.*` (5 hops at 3 cm, as benches/fidelity.rs),
//!   `hops.compressible_stiff_oil.*`, `hops.compressible_spool.*` (launch_scripts/record_hops.sh),
//!   `hops.paper.max_effort_100_hops.*`, `hops.paper.height_{20,30}mm_100_hops.*`;
//!   `stop.height_30mm.*` (the safe stop in hop 2's flight), `live.*` (the live run under an
//!   external valve: a standing opening, a 51 ms pulse with and without the rest rule).

use std::collections::BTreeMap;
use std::sync::OnceLock;

/// Relative tolerance of tests/golden.rs's comparison of the code with the file (why so
/// tight: there).
pub const RTOL: f64 = 1e-12;

/// The command that rewrites `tests/golden.json` from the code.
pub const UPDATE_COMMAND: &str = "UPDATE_GOLDEN=1 cargo test --release --test golden";

/// One golden value.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    /// A computed number (f64, full precision).
    Number(f64),
    /// A count (steps, samples, hops): compared exactly.
    Integer(u64),
    /// A name (end reason) or a settings description: compared exactly.
    Text(String),
    /// No value (an `Option` that is `None`).
    Null,
}

/// Parses the golden file's format (see the module docs). Numbers go through
/// `str::parse::<f64>`, which rounds correctly, so every value reads back bit for bit.
pub fn parse(text: &str) -> Result<BTreeMap<String, Value>, String> {
    let mut map = BTreeMap::new();
    for (n, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line == "{" || line == "}" || line == "{}" {
            continue;
        }
        let at = |what: &str| format!("tests/golden.json:{}: {what}: {line}", n + 1);
        let line = line.strip_suffix(',').unwrap_or(line);
        let split = line
            .find("\": ")
            .ok_or_else(|| at("expected \"key\": value"))?;
        let key: String = serde_json::from_str(&line[..=split]).map_err(|e| at(&e.to_string()))?;
        let raw = &line[split + 3..];
        let value = if raw == "null" {
            Value::Null
        } else if raw.starts_with('"') {
            Value::Text(serde_json::from_str(raw).map_err(|e| at(&e.to_string()))?)
        } else if raw.bytes().all(|b| b.is_ascii_digit()) {
            Value::Integer(raw.parse().map_err(|_| at("bad integer"))?)
        } else {
            Value::Number(raw.parse().map_err(|_| at("bad number"))?)
        };
        if map.insert(key, value).is_some() {
            return Err(at("duplicate key"));
        }
    }
    Ok(map)
}

/// Writes `map` in the golden file's format.
pub fn render(map: &BTreeMap<String, Value>) -> String {
    let mut out = String::from("{\n");
    for (i, (key, value)) in map.iter().enumerate() {
        let value = match value {
            Value::Null => "null".to_string(),
            Value::Integer(n) => n.to_string(),
            Value::Text(s) => serde_json::to_string(s).unwrap(),
            // serde_json writes the shortest digits that read back to the same f64.
            Value::Number(x) => {
                assert!(x.is_finite(), "{key} = {x}: not a JSON number");
                serde_json::to_string(x).unwrap()
            }
        };
        let comma = if i + 1 < map.len() { "," } else { "" };
        out += &format!(
            "  {}: {value}{comma}\n",
            serde_json::to_string(key).unwrap()
        );
    }
    out + "}\n"
}

/// The golden values as compiled into the test (`include_str!`).
pub fn all() -> &'static BTreeMap<String, Value> {
    static GOLDEN: OnceLock<BTreeMap<String, Value>> = OnceLock::new();
    GOLDEN.get_or_init(|| parse(include_str!("../golden.json")).unwrap())
}

/// One value, or a panic that names the key.
pub fn get(name: &str) -> &'static Value {
    all().get(name).unwrap_or_else(|| {
        panic!("tests/golden.json has no key '{name}' (key names: tests/common/golden.rs)")
    })
}

/// A number (a count reads as a number too).
pub fn value(name: &str) -> f64 {
    match get(name) {
        Value::Number(x) => *x,
        Value::Integer(n) => *n as f64,
        other => panic!("tests/golden.json: '{name}' is {other:?}, not a number"),
    }
}

/// A number that may be null (`None`).
pub fn optional(name: &str) -> Option<f64> {
    match get(name) {
        Value::Null => None,
        _ => Some(value(name)),
    }
}

/// A count.
pub fn integer(name: &str) -> u64 {
    match get(name) {
        Value::Integer(n) => *n,
        other => panic!("tests/golden.json: '{name}' is {other:?}, not a count"),
    }
}

/// A name or description.
pub fn text(name: &str) -> &'static str {
    match get(name) {
        Value::Text(s) => s,
        other => panic!("tests/golden.json: '{name}' is {other:?}, not a string"),
    }
}

/// Asserts that `x`, the code's own number now, is the golden `key` to rounding
/// ([`PIN`]): what a change that is meant to keep the physics must keep. Recorded as an
/// accuracy assertion (a looser pin would be stale: the numbers are met bit for bit).
#[track_caller]
pub fn assert_near(x: f64, key: &str) {
    let g = value(key);
    let e = super::accuracy::rel_err(x, g);
    let what = if e <= PIN {
        format!("{key} against tests/golden.json")
    } else {
        format!("{key}: {x} vs golden {g}; after an intended change: {UPDATE_COMMAND}")
    };
    super::accuracy::within(&what, e, PIN);
}

/// How far (relative) [`assert_near`] lets a golden number move: a few ulp. Measured:
/// 0, or 1.9e-16 where `hopper_sim jump --json` prints a takeoff velocity.
pub const PIN: f64 = 2e-15;
