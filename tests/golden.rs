//! Regression pins: the code's own numbers, recomputed and compared with
//! `tests/golden.json` (key names in `tests/common/golden.rs`).
//!
//! These are not references (those are the paper's numbers, in tests/physics.rs): they say
//! "the code still computes what it computed when the file was written". An intended
//! change refreshes the file with
//!
//!   UPDATE_GOLDEN=1 cargo test --release --test golden
//!
//! and the changed numbers show up as the diff of tests/golden.json in review. The README's
//! tables are rendered from this file (tests/readme.rs).

mod common;

use std::collections::BTreeMap;

use common::golden::{self, Value, UPDATE_COMMAND};
use hopper_actuator::params::actuator::ActuatorParams;
use hopper_actuator::params::leg::{LegParams, Orientation};
use hopper_actuator::params::table::Settings;
use hopper_actuator::scenario::actuator::{Actuator, JumpRequest, SimulatedActuator};
use hopper_actuator::scenario::cases::{
    fidelity_rows, fidelity_rows_without_accumulator, fidelity_table_options, hop_fidelities,
    hop_options,
};
use hopper_actuator::scenario::hop::{reachable_maximum, simulate_hops};
use hopper_actuator::scenario::jump::{simulate, simulate_with_baseline};
use hopper_actuator::scenario::optimize::{optimal_precharge, OptimizeOptions};
use hopper_actuator::sim::leg::Target;
use hopper_actuator::sim::options::SimOptions;
use hopper_actuator::sim::outcome::Run;

// RTOL (tests/common/golden.rs) is the relative tolerance of the comparison. The file is
// written and checked on the same kind of machine (x86-64, the same compiler and flags)
// and the code is deterministic (no threads, clocks or randomness in these runs), so the
// numbers repeat bit for bit; the margin only absorbs the last-digit noise of a harmless
// reordering of floating-point operations, while any change to the physics, the
// integrators or a tolerance moves them by far more (an rtol 1e-10 stepper changes
// results at ~1e-11 and above).
use common::golden::RTOL;

/// Energy residuals are the round-off and truncation left in a balance of terms ~1e2-1e3 J:
/// their digits (and sign) change with any reordering of the audit's sums. They are pinned
/// by their order of magnitude: |now| within a factor of this of |golden|.
const RESIDUAL_FACTOR: f64 = 10.0;

#[derive(Default)]
struct Golden(BTreeMap<String, Value>);

impl Golden {
    fn put(&mut self, key: String, value: Value) {
        assert!(
            self.0.insert(key.clone(), value).is_none(),
            "{key} computed twice"
        );
    }
    fn num(&mut self, key: impl Into<String>, x: f64) {
        let key = key.into();
        assert!(x.is_finite(), "{key} = {x}");
        self.put(key, Value::Number(x));
    }
    fn opt(&mut self, key: impl Into<String>, x: Option<f64>) {
        match x {
            Some(x) => self.num(key, x),
            None => self.put(key.into(), Value::Null),
        }
    }
    fn int(&mut self, key: impl Into<String>, n: usize) {
        self.put(key.into(), Value::Integer(n as u64));
    }
    fn text(&mut self, key: impl Into<String>, s: &str) {
        self.put(key.into(), Value::Text(s.to_string()));
    }
}

fn jump_report(g: &mut Golden, prefix: &str, r: &Run) {
    let s = &r;
    g.num(
        format!("{prefix}.takeoff_velocity"),
        s.hops[0].takeoff_velocity,
    );
    g.num(format!("{prefix}.kinetic_energy"), s.hops[0].kinetic_energy);
    g.num(format!("{prefix}.supply_energy"), s.energy.supply);
    g.num(format!("{prefix}.separation_time"), s.hops[0].takeoff_time);
    g.num(
        format!("{prefix}.separation_position"),
        s.hops[0].takeoff_extension,
    );
    g.text(
        format!("{prefix}.end_reason"),
        s.hops[0].takeoff_reason.as_str(),
    );
    g.opt(
        format!("{prefix}.accumulator_empty_time"),
        s.accumulator_empty_time(),
    );
    g.num(
        format!("{prefix}.work_amplification"),
        r.work_amplification(0),
    );
    g.num(
        format!("{prefix}.baseline_kinetic_energy"),
        r.baseline_kinetic_energy.unwrap(),
    );
    g.num(format!("{prefix}.energy_residual"), s.energy.residual);
    g.num(format!("{prefix}.peak_power"), s.hops[0].peak_power);
    g.num(
        format!("{prefix}.peak_chamber_a_pressure"),
        s.hops[0].peak_chamber_a_pressure,
    );
    g.num(
        format!("{prefix}.peak_gas_pressure"),
        s.hops[0].peak_gas_pressure,
    );
    g.int(format!("{prefix}.steps"), s.steps);
}

/// A JumpResult as the node and `hopper_sim jump --velocity/--auto-precharge` give it.
fn hop_report(g: &mut Golden, prefix: &str, run: &Run) {
    let h = &run.hops[0];
    g.num(format!("{prefix}.takeoff_velocity"), h.takeoff_velocity);
    g.text(format!("{prefix}.end_reason"), h.takeoff_reason.as_str());
    g.num(format!("{prefix}.kinetic_energy"), h.kinetic_energy);
    g.num(format!("{prefix}.supply_energy"), h.supply_energy);
    g.num(
        format!("{prefix}.work_amplification"),
        run.work_amplification(0),
    );
    g.num(format!("{prefix}.separation_time"), h.takeoff_time);
    g.num(
        format!("{prefix}.precharge_pressure"),
        run.accumulator.precharge_pressure,
    );
}

fn compute() -> Golden {
    let mut g = Golden::default();
    let paper = ActuatorParams::default();
    let defaults = SimOptions::default();

    // The paper's jump, and the same with compressible oil, at the CLI's tolerances.
    g.text("paper.settings", &format!("{paper:?}"));
    let mut compressible = paper;
    compressible.fidelity = hopper_actuator::params::fidelity::FidelityParams::compressible();
    for (section, p) in [("paper", paper), ("compressible", compressible)] {
        for (case, p) in [
            ("no_accumulator", p.without_accumulator()),
            ("accumulator_40ml", p),
        ] {
            let r = simulate_with_baseline(&p, &defaults).unwrap();
            jump_report(&mut g, &format!("{section}.{case}"), &r);
        }
    }

    // The node's JumpResult for the default command (launch_scripts/run_jump.sh).
    let settings = Settings::default();
    let node = SimulatedActuator::default();
    let run = node
        .jump(
            &settings,
            &JumpRequest::new(0, 0.0, 1, false, settings.node.state_rate_hz).unwrap(),
        )
        .unwrap();
    let h = &run.hops[0];
    hop_report(&mut g, "node.jump_result", &run);
    g.num("node.jump_result.energy_residual", run.energy.residual);
    g.num("node.jump_result.separation_position", h.takeoff_extension);
    g.int("node.jump_result.sample_count", run.samples_of(0).len());

    // Fig. 3: the optimal precharge per volume (hopper_sim optimize --volume V).
    for ml in [10, 20, 40, 80] {
        let o = optimal_precharge(
            &paper,
            ml as f64 * 1e-6,
            &defaults,
            &OptimizeOptions::default(),
        )
        .unwrap();
        let k = format!("optimize.volume_{ml}ml");
        g.num(format!("{k}.optimal_precharge"), o.optimal_precharge);
        g.num(format!("{k}.kinetic_energy"), o.kinetic_energy);
        g.num(format!("{k}.takeoff_velocity"), o.takeoff_velocity);
        g.num(format!("{k}.work_amplification"), o.work_amplification);
        g.num(
            format!("{k}.baseline_kinetic_energy"),
            o.baseline_kinetic_energy,
        );
        g.int(format!("{k}.evaluations"), o.evaluations);
    }
    // The optimum with compressible oil and the spool (tests/fidelity.rs), stiff_rtol 1e-7.
    let mut spool = paper;
    spool.fidelity = hopper_actuator::params::fidelity::FidelityParams::compressible();
    spool.fidelity.spool.enabled = true;
    let o = optimal_precharge(
        &spool,
        40e-6,
        &SimOptions {
            rtol: 1e-7,
            stiff_rtol: 1e-7,
            ..SimOptions::default()
        },
        &OptimizeOptions::default(),
    )
    .unwrap();
    let k = "optimize.compressible_spool_40ml";
    g.num(format!("{k}.optimal_precharge"), o.optimal_precharge);
    g.num(format!("{k}.kinetic_energy"), o.kinetic_energy);
    g.num(format!("{k}.work_amplification"), o.work_amplification);

    // The fidelity table (examples/fidelity_table.rs).
    let opts = fidelity_table_options();
    // The components beyond the paper on the compressible 40 mL jump (the README's table,
    // examples/components_table.rs): gas heat exchange at three time constants, seal
    // friction with and without its Stribeck excess, against compressible oil alone.
    let mut cases = vec![("compressible".to_string(), compressible)];
    for tau in [0.5, 2.0, 10.0] {
        let mut p = compressible;
        p.accumulator.thermal_time_constant = tau;
        cases.push((format!("heat_tau_{tau}s"), p));
    }
    for (fc, fst) in [(50.0, 0.0), (50.0, 25.0), (200.0, 0.0), (200.0, 100.0)] {
        let mut p = compressible;
        p.cylinder.coulomb_friction = fc;
        p.cylinder.stribeck_friction = fst;
        cases.push((format!("seal_{fc}n_{fst}n"), p));
    }
    // The heat exchange near the push's own time scale, and the isothermal gas it tends
    // to as tau -> 0 (docs/physics.md).
    let mut p = compressible;
    p.accumulator.thermal_time_constant = 0.01;
    cases.push(("heat_tau_0.01s".to_string(), p));
    let mut p = compressible;
    p.accumulator.polytropic_index = 1.0;
    cases.push(("isothermal".to_string(), p));
    for (case, p) in cases {
        let r = simulate_with_baseline(&p, &opts).unwrap();
        let s = &r;
        let k = format!("components.accumulator_40ml.{case}");
        g.num(format!("{k}.takeoff_velocity"), s.hops[0].takeoff_velocity);
        g.num(format!("{k}.kinetic_energy"), s.hops[0].kinetic_energy);
        g.num(format!("{k}.work_amplification"), r.work_amplification(0));
        g.num(format!("{k}.gas_heat"), s.energy.gas_heat);
        g.num(format!("{k}.gas_stored"), s.energy.gas_stored);
        g.num(format!("{k}.seal_friction"), s.energy.seal_friction);
        g.num(format!("{k}.energy_residual"), s.energy.residual);
        g.int(format!("{k}.steps"), s.steps);
        g.num(format!("{k}.supply_energy"), s.energy.supply);
        g.num(
            format!("{k}.separation_position"),
            s.hops[0].takeoff_extension,
        );
    }
    for (case, rows) in [
        ("accumulator_40ml", fidelity_rows(&paper)),
        ("no_accumulator", fidelity_rows_without_accumulator(&paper)),
    ] {
        for row in rows {
            if case == "accumulator_40ml" {
                g.text(
                    format!("fidelity_table.settings.{}", row.key),
                    &format!("{:?}", row.params.fidelity),
                );
            }
            let s = simulate(&row.params, &opts).unwrap();
            let k = format!("fidelity_table.{case}.{}", row.key);
            g.num(format!("{k}.takeoff_velocity"), s.hops[0].takeoff_velocity);
            g.num(format!("{k}.kinetic_energy"), s.hops[0].kinetic_energy);
            g.num(format!("{k}.separation_time"), s.hops[0].takeoff_time);
            g.opt(
                format!("{k}.accumulator_empty_time"),
                s.accumulator_empty_time(),
            );
            g.text(format!("{k}.end_reason"), s.hops[0].takeoff_reason.as_str());
            g.num(format!("{k}.energy_residual"), s.energy.residual);
            g.int(format!("{k}.steps"), s.steps);
            g.num(format!("{k}.supply_energy"), s.energy.supply);
        }
    }

    // The hopping leg (examples/hops.rs) at the three fidelities.
    let leg = LegParams {
        orientation: Orientation::Vertical,
        ..LegParams::default()
    };
    g.text("hops.settings.leg", &format!("{leg:?}"));
    for (fidelity, f) in hop_fidelities() {
        g.text(format!("hops.settings.{fidelity}"), &format!("{f:?}"));
        let mut p = paper;
        p.fidelity = f;
        for (case, target, n) in [
            ("max_effort", Target::MaxEffort, 5),
            ("height_50mm", Target::Height(0.05), 3),
        ] {
            let run = simulate_hops(&p, &leg, target, n, &hop_options()).unwrap();
            let k = format!("hops.{fidelity}.{case}");
            g.int(format!("{k}.hop_count"), run.hops.len());
            g.num(format!("{k}.end_time"), run.end_time);
            g.num(format!("{k}.energy_supply"), run.energy.supply);
            g.num(format!("{k}.energy_residual"), run.energy.residual);
            g.num(format!("{k}.impact_loss"), run.impact_loss);
            g.num(format!("{k}.potential_energy"), run.potential_energy);
            for h in &run.hops {
                let k = format!("{k}.hop{}", h.index);
                g.num(format!("{k}.takeoff_velocity"), h.takeoff_velocity);
                g.text(format!("{k}.takeoff_reason"), h.takeoff_reason.as_str());
                g.num(format!("{k}.takeoff_time"), h.takeoff_time);
                g.num(format!("{k}.takeoff_extension"), h.takeoff_extension);
                g.num(format!("{k}.apex_height"), h.apex_height);
                g.num(format!("{k}.kinetic_energy"), h.kinetic_energy);
                g.num(format!("{k}.supply_energy"), h.supply_energy);
                g.opt(format!("{k}.peak_landing_force"), h.peak_landing_force);
                g.opt(
                    format!("{k}.landing_energy_recovered"),
                    h.landing_energy_recovered,
                );
                g.opt(
                    format!("{k}.landing_bottom_extension"),
                    h.landing_bottom_extension,
                );
            }
        }
    }

    // Target modes as `hopper_sim jump --velocity / --auto-precharge` run them (the node's
    // path, a 100 Hz trace), and the maximum a refused target quotes.
    for (case, mode, target, auto) in [
        ("velocity_1ms", 1, 1.0, false),
        ("auto_precharge", 0, 0.0, true),
        ("velocity_1ms_auto_precharge", 1, 1.0, true),
    ] {
        let request = JumpRequest::new(mode, target, 1, auto, 100.0).unwrap();
        let run = node.jump(&settings, &request).unwrap();
        hop_report(&mut g, &format!("target.{case}"), &run);
    }
    let horizontal = LegParams::default();
    let h = simulate_hops(&paper, &horizontal, Target::Velocity(1.0), 1, &defaults).unwrap();
    g.num(
        "target.horizontal_velocity_1ms.takeoff_velocity",
        h.hops[0].takeoff_velocity,
    );
    for (case, p) in [
        ("accumulator_40ml", paper),
        ("no_accumulator", paper.without_accumulator()),
    ] {
        let (v, _) = reachable_maximum(&p, &horizontal, &defaults).unwrap();
        g.num(format!("target.reachable_maximum.{case}"), v);
    }
    docs_paper_numbers(&mut g);
    docs_fidelity_numbers(&mut g);
    docs_hop_numbers(&mut g);
    docs_long_hop_runs(&mut g);
    docs_live_runs(&mut g);
    docs_recorded_hops(&mut g);
    g
}

/// The hopping leg: the default leg, vertical.
fn vertical_leg() -> LegParams {
    LegParams {
        orientation: Orientation::Vertical,
        ..LegParams::default()
    }
}

/// More of the paper model's numbers that docs/physics.md and docs/hopping.md quote.
fn docs_paper_numbers(g: &mut Golden) {
    let paper = ActuatorParams::default();
    let defaults = SimOptions::default();
    // Fig. 4: the part of the push in which the gas gives oil back (chamber A's flow is
    // then above the valve's limit), on a 100 kHz trace.
    let r = simulate(&paper, &defaults.with_rate(1e5)).unwrap();
    let t_sep = r.hops[0].takeoff_time;
    let giving = r
        .samples()
        .iter()
        .find(|s| s.q_accumulator > 0.0)
        .unwrap()
        .time;
    g.num(
        "paper.accumulator_40ml.gas_gives_oil_fraction",
        (t_sep - giving) / t_sep,
    );
    // The accumulator-empty event against a run at rtol 1e-14.
    let tight = SimOptions {
        rtol: 1e-14,
        ..defaults
    };
    let r = simulate(&paper, &tight).unwrap();
    g.opt(
        "paper.accumulator_40ml_rtol_1e-14.accumulator_empty_time",
        r.accumulator_empty_time(),
    );
    // The energy balance over the settings of tests/physics.rs (energy_balance_closes).
    for (case, volume, precharge) in [
        ("10ml_50bar", 10e-6, 50e5),
        ("80ml_150bar", 80e-6, 150e5),
        ("40ml_15bar", 40e-6, 15e5),
    ] {
        let r = simulate(&paper.with_accumulator(volume, precharge), &defaults).unwrap();
        g.num(
            format!("energy_balance.{case}.energy_residual"),
            r.energy.residual,
        );
        g.num(
            format!("energy_balance.{case}.supply_energy"),
            r.energy.supply,
        );
    }
    // Target modes: velocities at every tenth of the reachable range (horizontal),
    // heights at every eighth (vertical), the largest miss of each (tests/hop.rs).
    let horizontal = LegParams::default();
    let (v_max, _) = reachable_maximum(&paper, &horizontal, &defaults).unwrap();
    let worst_v = (1..=10)
        .map(|k| {
            let target = v_max * k as f64 / 10.0;
            let run =
                simulate_hops(&paper, &horizontal, Target::Velocity(target), 1, &defaults).unwrap();
            (run.hops[0].takeoff_velocity - target).abs() / target
        })
        .fold(0.0, f64::max);
    g.num(
        "target.accuracy.velocity_tenths_max_relative_error",
        worst_v,
    );
    let vertical = vertical_leg();
    let (_, h_max) = reachable_maximum(&paper, &vertical, &defaults).unwrap();
    let worst_h = (1..=8)
        .map(|k| {
            let target = h_max * k as f64 / 8.0;
            let run =
                simulate_hops(&paper, &vertical, Target::Height(target), 1, &defaults).unwrap();
            (run.hops[0].apex_height - target).abs()
        })
        .fold(0.0, f64::max);
    g.num("target.accuracy.height_eighths_max_error", worst_h);
    // The node's JumpResult sample count at 10 kHz (the 10 kHz bursts and recordings).
    let settings = Settings::default();
    let run = SimulatedActuator::default()
        .jump(&settings, &JumpRequest::new(0, 0.0, 1, false, 1e4).unwrap())
        .unwrap();
    g.int(
        "node.jump_result_10khz.sample_count",
        run.samples_of(0).len(),
    );
}

/// Compressible-model numbers of docs/physics.md and docs/benchmarks.md.
fn docs_fidelity_numbers(g: &mut Golden) {
    use hopper_actuator::params::fidelity::FidelityParams;
    use hopper_actuator::scenario::cases::all_effects;
    let paper = ActuatorParams::default();
    // A 30 Hz spool (fidelity table's options, rtol 1e-8).
    let mut p = paper;
    p.fidelity = FidelityParams::compressible();
    p.fidelity.spool.enabled = true;
    p.fidelity.spool.natural_frequency = 30.0;
    let r = simulate(&p, &fidelity_table_options()).unwrap();
    let k = "fidelity_extra.accumulator_40ml.spool_30hz";
    g.num(format!("{k}.takeoff_velocity"), r.hops[0].takeoff_velocity);
    g.num(format!("{k}.separation_time"), r.hops[0].takeoff_time);
    // Stiff oil in tiny dead volumes (tests/fidelity.rs), rtol = stiff_rtol = 1e-7.
    let mut p = paper;
    p.fidelity = FidelityParams::compressible();
    p.fidelity.compressibility.bulk_modulus = 1e10;
    p.fidelity.dead_volume_a = 1e-9;
    p.fidelity.dead_volume_b = 1e-9;
    p.fidelity.line_volume = 0.0;
    let o = SimOptions {
        rtol: 1e-7,
        stiff_rtol: 1e-7,
        ..SimOptions::default()
    };
    let r = simulate(&p, &o).unwrap();
    g.int(
        "fidelity_extra.accumulator_40ml.stiff_oil_10gpa.steps",
        r.steps,
    );
    // Every effect at the default stiff_rtol, and at 1e-10.
    let mut p = paper;
    p.fidelity = all_effects();
    let r = simulate(&p, &SimOptions::default()).unwrap();
    let k = "compressible_all_effects.accumulator_40ml";
    g.num(format!("{k}.takeoff_velocity"), r.hops[0].takeoff_velocity);
    g.num(format!("{k}.energy_residual"), r.energy.residual);
    g.num(format!("{k}.supply_energy"), r.energy.supply);
    g.int(format!("{k}.steps"), r.steps);
    let tight = SimOptions {
        stiff_rtol: 1e-10,
        ..SimOptions::default()
    };
    let r = simulate(&p, &tight).unwrap();
    g.num(
        "compressible_all_effects.accumulator_40ml_stiff_rtol_1e-10.takeoff_velocity",
        r.hops[0].takeoff_velocity,
    );
}

/// Why `now` does not match `golden` for `key`, if it does not.
fn mismatch(key: &str, golden: &Value, now: &Value) -> Option<String> {
    match (golden, now) {
        (Value::Number(a), Value::Number(b)) => {
            let rel = (b - a).abs() / a.abs().max(b.abs()).max(f64::MIN_POSITIVE);
            let bad = if key.ends_with("energy_residual") {
                let ratio = b.abs() / a.abs();
                a != b && !(1.0 / RESIDUAL_FACTOR..=RESIDUAL_FACTOR).contains(&ratio)
            } else {
                rel > RTOL
            };
            bad.then(|| format!("{key}: golden {a:e}, now {b:e}, relative change {rel:.2e}"))
        }
        _ if golden == now => None,
        _ => Some(format!(
            "{key}: golden {}, now {}",
            shown(golden),
            shown(now)
        )),
    }
}

fn shown(v: &Value) -> String {
    match v {
        Value::Number(x) => format!("{x:e}"),
        Value::Integer(n) => n.to_string(),
        Value::Text(s) => format!("{s:?}"),
        Value::Null => "null".into(),
    }
}

#[test]
fn the_code_computes_the_golden_numbers() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/golden.json");
    let now = compute().0;
    if std::env::var_os("UPDATE_GOLDEN").is_some() {
        std::fs::write(path, golden::render(&now)).unwrap();
        eprintln!("wrote {} values to {path}", now.len());
        return;
    }
    let text = std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("{path}: {e}; write it with `{UPDATE_COMMAND}`"));
    let file = golden::parse(&text).unwrap();
    let mut diff = vec![];
    for (key, value) in &now {
        match file.get(key) {
            None => diff.push(format!(
                "{key}: not in the golden file, now {}",
                shown(value)
            )),
            Some(g) => diff.extend(mismatch(key, g, value)),
        }
    }
    for key in file.keys().filter(|k| !now.contains_key(*k)) {
        diff.push(format!("{key}: in the golden file, no longer computed"));
    }
    assert!(
        diff.is_empty(),
        "{} of {} golden values changed (numbers to {RTOL:e} relative, energy residuals \
         within a factor {RESIDUAL_FACTOR}, the rest exactly):\n  {}\n\
         If the change is intended, refresh the file with `{UPDATE_COMMAND}`, review \
         `git diff tests/golden.json`, and regenerate the README's tables with \
         `UPDATE_README=1 cargo test --release --test readme`.",
        diff.len(),
        now.len(),
        diff.join("\n  ")
    );
}

/// The file reads back bit for bit: what `render` writes, `parse` returns.
#[test]
fn the_golden_file_format_round_trips() {
    let mut m = BTreeMap::new();
    for (i, x) in [
        1.1517738120095256,
        6.930974905117182e-8,
        0.1 + 0.2,
        1e-300,
        -2.5e17,
        1000.0,
    ]
    .into_iter()
    .enumerate()
    {
        m.insert(format!("n.{i}"), Value::Number(x));
    }
    m.insert("i".into(), Value::Integer(74));
    m.insert("t".into(), Value::Text("a \"b\"\\ {c: 1.0}, d".into()));
    m.insert("z".into(), Value::Null);
    assert_eq!(golden::parse(&golden::render(&m)).unwrap(), m);
}

/// Hopping numbers of docs/hopping.md, docs/node.md and docs/benchmarks.md.
fn docs_hop_numbers(g: &mut Golden) {
    let paper = ActuatorParams::default();
    let vertical = vertical_leg();
    // Five 3 cm target-height hops at each fidelity, as benches/fidelity.rs runs them.
    for (fidelity, f) in hop_fidelities() {
        let mut p = paper;
        p.fidelity = f;
        let run = simulate_hops(
            &p,
            &vertical,
            Target::Height(0.03),
            5,
            &SimOptions::default(),
        )
        .unwrap();
        let k = format!("hops.{fidelity}.height_30mm");
        g.int(format!("{k}.hop_count"), run.hops.len());
        g.num(format!("{k}.end_time"), run.end_time);
    }
    // The compressible leg with stiff oil, tiny dead volumes and a light foot
    // (tests/hop_fidelity.rs): it tends to the paper-fidelity leg.
    let mut p = paper;
    p.fidelity = hopper_actuator::params::fidelity::FidelityParams::compressible();
    p.fidelity.compressibility.bulk_modulus = 2e10;
    p.fidelity.dead_volume_a = 1e-7;
    p.fidelity.dead_volume_b = 1e-7;
    p.fidelity.line_volume = 0.0;
    let leg = LegParams {
        foot_mass: 0.05,
        ..vertical
    };
    let run = simulate_hops(&p, &leg, Target::MaxEffort, 2, &SimOptions::default()).unwrap();
    g.num(
        "hops.compressible_stiff_oil.max_effort.hop1.apex_height",
        run.hops[0].apex_height,
    );
    // The safe stop in hop 2's flight of a 3-hop 30 mm command: the landing on the
    // closed valve against the hop's own (src/scenario/actuator.rs's test).
    let settings = Settings {
        leg: vertical,
        ..Settings::default()
    };
    let node = SimulatedActuator::default();
    let req = JumpRequest::new(2, 0.03, 3, false, 1000.0).unwrap();
    let full = node.jump(&settings, &req).unwrap();
    g.int("node.height_30mm_3_hops.sample_count", full.trace.len());
    let h = &full.hops[1];
    let t = h.takeoff_time
        + 0.3 * (full.trace[full.samples_of(1).end - 1].sample.time - h.takeoff_time);
    let stopped = node.stop(&settings, &req, &full, t).unwrap();
    for h in &full.hops[..2] {
        g.num(
            format!("stop.height_30mm.hop{}.peak_gas_pressure", h.index),
            h.peak_gas_pressure,
        );
    }
    g.num(
        "stop.height_30mm.stopped_in_hop2_flight.peak_gas_pressure",
        stopped.hops[1].peak_gas_pressure,
    );
}

/// 100-hop runs of the paper-fidelity leg (tests/hop.rs, tests/test_action.py).
fn docs_long_hop_runs(g: &mut Golden) {
    let paper = ActuatorParams::default();
    let vertical = vertical_leg();
    let o = SimOptions::default();
    let run = simulate_hops(&paper, &vertical, Target::MaxEffort, 100, &o).unwrap();
    g.num("hops.paper.max_effort_100_hops.end_time", run.end_time);
    for mm in [20, 30] {
        let h = mm as f64 * 1e-3;
        let run = simulate_hops(&paper, &vertical, Target::Height(h), 100, &o).unwrap();
        let k = format!("hops.paper.height_{mm}mm_100_hops");
        g.int(format!("{k}.hop_count"), run.hops.len());
        let lowest = run
            .hops
            .iter()
            .map(|x| x.apex_height / h)
            .fold(f64::INFINITY, f64::min);
        g.num(format!("{k}.lowest_apex_ratio"), lowest);
        // The first hop that falls short of its target, and how.
        let short = run
            .hops
            .iter()
            .find(|x| x.apex_height < h * (1.0 - 1e-6))
            .unwrap();
        g.int(format!("{k}.first_short_hop.index"), short.index as usize);
        g.num(
            format!("{k}.first_short_hop.takeoff_velocity"),
            short.takeoff_velocity,
        );
        g.num(
            format!("{k}.first_short_hop.apex_height"),
            short.apex_height,
        );
        // How much longer the leg rests after each landing before that.
        let bottoms: Vec<f64> = run.hops[..short.index as usize - 1]
            .iter()
            .map(|x| x.landing_bottom_extension.unwrap())
            .collect();
        g.num(
            format!("{k}.landing_bottom_drift_per_hop"),
            (bottoms[bottoms.len() - 1] - bottoms[0]) / (bottoms.len() - 1) as f64,
        );
    }
}

/// The live run under an external valve (docs/node.md; src/scenario/live_run.rs's tests).
fn docs_live_runs(g: &mut Golden) {
    use hopper_actuator::scenario::live_run::LiveRun;
    let vertical = |compressible: bool| {
        let mut s = Settings::default();
        s.leg.orientation = Orientation::Vertical;
        if compressible {
            s.actuator.fidelity = hopper_actuator::params::fidelity::FidelityParams::compressible();
        }
        s
    };
    // A standing opening of 0.2 after 1 s of the docs' PD at 50 mm.
    let s = vertical(false);
    let mut run = LiveRun::new(&s, 1000.0, &SimOptions::default()).unwrap();
    let mut x = run.sample().sample;
    for _ in 0..1000 {
        let u = (20.0 * (0.05 - x.position) - 0.5 * x.velocity).clamp(-1.0, 1.0);
        x = run.step(u).unwrap().sample.sample;
    }
    let (mut hops, mut at_top, mut last) = (0, None, 0.0);
    for k in 1..=6000 {
        let out = run.step(0.2).unwrap();
        if !out.takeoffs.is_empty() {
            last = k as f64 * 1e-3;
        }
        hops += out.takeoffs.len();
        if at_top.is_none() && out.sample.sample.position >= s.actuator.cylinder.stroke {
            at_top = Some(k as f64 * 1e-3);
        }
    }
    let k = "live.standing_opening_0.2.paper";
    g.num(format!("{k}.top_stop_time"), at_top.unwrap());
    g.int(format!("{k}.hop_count"), hops);
    g.num(format!("{k}.last_takeoff_time"), last);
    // 51 ms fully open, then closed: the bounces until the rest rule holds the leg, and
    // without the rule.
    let pulse = |s: &Settings, secs: f64| {
        let mut run = LiveRun::new(s, 1000.0, &SimOptions::default()).unwrap();
        let mut takeoffs = vec![];
        for k in 0..(secs * 1000.0) as u32 {
            let out = run.step(if k < 51 { 1.0 } else { 0.0 }).unwrap();
            for (r, _) in out.takeoffs {
                takeoffs.push((run.time(), r.hops[0].takeoff_velocity));
            }
        }
        takeoffs
    };
    for (model, compressible) in [("paper", false), ("compressible", true)] {
        let t = pulse(&vertical(compressible), 10.0);
        let k = format!("live.pulse_51ms.{model}");
        g.int(format!("{k}.hop_count"), t.len());
        g.num(format!("{k}.first_takeoff_velocity"), t[0].1);
        g.num(format!("{k}.last_takeoff_velocity"), t[t.len() - 1].1);
        g.num(format!("{k}.last_takeoff_time"), t[t.len() - 1].0);
    }
    let mut s = vertical(false);
    s.leg.rest_velocity = 0.0;
    let t = pulse(&s, 11.0);
    let k = "live.pulse_51ms_without_rest_rule.paper";
    g.int(format!("{k}.hop_count_in_11s"), t.len());
    let last = t[t.len() - 1].0;
    g.num(format!("{k}.last_takeoff_time"), last);
    g.int(
        format!("{k}.hops_in_the_last_second"),
        t.iter().filter(|(time, _)| *time > last - 1.0).count(),
    );
}

/// The recorded hop cycle of docs/recording.md (launch_scripts/record_hops.sh: the node's
/// 5 max-effort hops with compressibility and the spool, 1 kHz).
fn docs_recorded_hops(g: &mut Golden) {
    use hopper_actuator::sim::outcome::Phase;
    let mut s = Settings::default();
    s.leg.orientation = Orientation::Vertical;
    s.actuator.fidelity = hopper_actuator::params::fidelity::FidelityParams::compressible();
    s.actuator.fidelity.spool.enabled = true;
    let req = JumpRequest::new(0, 0.0, 5, false, 1000.0).unwrap();
    let run = SimulatedActuator::default().jump(&s, &req).unwrap();
    let k = "hops.compressible_spool.max_effort";
    for h in &run.hops {
        g.num(
            format!("{k}.hop{}.peak_gas_pressure", h.index),
            h.peak_gas_pressure,
        );
        // Chamber B while the position loop holds the leg in flight.
        let flight: Vec<f64> = run.trace[run.samples_of(h.index as usize - 1)]
            .iter()
            .filter(|x| x.phase == Phase::Flight)
            .map(|x| x.sample.p_b)
            .collect();
        g.num(
            format!("{k}.hop{}.flight_median_chamber_b_pressure", h.index),
            flight[flight.len() / 2],
        );
    }
}
