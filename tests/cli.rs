//! `hopper_sim` as a user runs it. The code's own numbers are compared with
//! tests/golden.json; accuracy bounds sit at about 10x the error the code achieves (the
//! measured figure is in a comment; `common::accuracy` records each and fails one over
//! 100x).

mod common;

use std::process::Command;

use common::accuracy::{close, within};
use common::golden;

fn sim(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_hopper_sim"))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8(out.stdout).unwrap(),
        String::from_utf8(out.stderr).unwrap(),
    )
}

fn json(args: &[&str]) -> serde_json::Value {
    let (code, out, err) = sim(args);
    assert_eq!(code, 0, "{err}");
    serde_json::from_str(&out).unwrap()
}

#[test]
fn jump_json_has_the_documented_fields() {
    let v = json(&["jump", "--json"]);
    for key in [
        "takeoff_velocity",
        "kinetic_energy",
        "separation_time",
        "separation_position",
        "end_reason",
        "supply_energy",
        "energy_residual",
        "peak_power",
        "precharge_pressure",
        "accumulator_volume",
        "work_amplification",
    ] {
        assert!(v.get(key).is_some(), "missing {key}");
    }
    assert_eq!(v["end_reason"], "separation");
    // The paper-fidelity jump, 1.1518 m/s and 132.66 J.
    let num = |v: &serde_json::Value, key: &str| v[key].as_f64().unwrap();
    golden::assert_near(
        num(&v, "takeoff_velocity"),
        "paper.accumulator_40ml.takeoff_velocity",
    );
    golden::assert_near(
        num(&v, "kinetic_energy"),
        "paper.accumulator_40ml.kinetic_energy",
    );
    // Measured: residual 1.6e-12 of the supply.
    within(
        "jump --json: energy residual (of the supply)",
        (num(&v, "energy_residual") / num(&v, "supply_energy")).abs(),
        2e-11,
    );
    assert_eq!(v["precharge_pressure"].as_f64().unwrap(), 92.3e5);
    assert_eq!(v["accumulator_volume"].as_f64().unwrap(), 40e-6);
    let none = json(&["jump", "--no-accumulator", "--json"]);
    assert_eq!(none["end_reason"], "stroke_end");
    assert_eq!(none["work_amplification"].as_f64().unwrap(), 1.0);
}

#[test]
fn units_on_flags() {
    let a = json(&[
        "jump",
        "--precharge",
        "92.3bar",
        "--volume",
        "40mL",
        "--json",
    ]);
    let b = json(&[
        "jump",
        "--precharge",
        "9.23MPa",
        "--volume",
        "0.04L",
        "--json",
    ]);
    let c = json(&[
        "jump",
        "--precharge",
        "9.23e6",
        "--volume",
        "4e-5",
        "--json",
    ]);
    let e = |v: &serde_json::Value| v["kinetic_energy"].as_f64().unwrap();
    // 92.3bar is 92.3*1e5, which differs from 9.23e6 in the last bit only: measured 1.1e-15
    // relative.
    close(
        "kinetic energy, 9.23MPa/0.04L against 92.3bar/40mL",
        e(&b),
        e(&a),
        1e-14,
    );
    close(
        "kinetic energy, 9.23e6/4e-5 against 92.3bar/40mL",
        e(&c),
        e(&a),
        1e-14,
    );
    let other = json(&["jump", "--precharge", "120bar", "--json"]);
    assert!(other["kinetic_energy"].as_f64().unwrap() < a["kinetic_energy"].as_f64().unwrap());
}

#[test]
fn params_file_is_the_default() {
    let file = concat!(env!("CARGO_MANIFEST_DIR"), "/params/default.yaml");
    assert_eq!(
        json(&["jump", "--json"]),
        json(&["jump", "--params-file", file, "--json"])
    );
}

#[test]
fn optimize_and_sweep() {
    let o = json(&["optimize", "--volume", "40mL", "--json"]);
    // 92.39 bar (the paper's 92.3 bar).
    golden::assert_near(
        o["optimal_precharge"].as_f64().unwrap(),
        "optimize.volume_40ml.optimal_precharge",
    );
    golden::assert_near(
        o["work_amplification"].as_f64().unwrap(),
        "optimize.volume_40ml.work_amplification",
    );
    let csv = std::env::temp_dir().join(format!("hopper_sweep_{}.csv", std::process::id()));
    let (code, _, err) = sim(&[
        "sweep",
        "--volumes",
        "10mL,40mL",
        "--precharge",
        "10bar:200bar:10bar",
        "--csv",
        csv.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let text = std::fs::read_to_string(&csv).unwrap();
    assert_eq!(text.lines().count(), 1 + 2 * 20);
    assert!(text.starts_with("volume_m3,precharge_Pa,kinetic_energy_J"));
    std::fs::remove_file(csv).ok();
}

#[test]
fn bad_input_is_one_line_and_non_zero() {
    for args in [
        vec!["jump", "--precharge", "92.3furlong"],
        vec!["jump", "--precharge", "NaN"],
        vec!["jump", "--mass", "-200"],
        vec!["jump", "--precharge", "300bar"],
        vec!["jump", "--params-file", "/nonexistent.yaml"],
        vec!["sweep", "--volumes", "10mL,abc"],
        vec!["jump", "--rate", "10kbar", "--csv", "/tmp/x.csv"],
        vec!["optimize", "--volume", "-1mL"],
    ] {
        let (code, out, err) = sim(&args);
        assert_ne!(code, 0, "{args:?} should fail");
        assert!(out.is_empty(), "{args:?} printed {out}");
        assert_eq!(
            err.trim().lines().count(),
            1,
            "{args:?}: one line expected, got {err}"
        );
        assert!(err.starts_with("hopper_sim: "), "{err}");
        assert!(!err.contains("panicked"));
    }
}

#[test]
fn plot_draws_the_paper_figures_and_the_hop_cycle() {
    let out = std::env::temp_dir().join(format!("hopper_cli_plot_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let (code, stdout, err) = sim(&["plot", "--out", out.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    let names: Vec<String> = stdout
        .lines()
        .map(|l| {
            let p = std::path::Path::new(l);
            assert!(std::fs::read(p).unwrap().starts_with(b"\x89PNG"), "{l}");
            p.file_name().unwrap().to_string_lossy().into_owned()
        })
        .collect();
    assert_eq!(
        names,
        [
            "fig3_energy_vs_precharge.png",
            "fig4_flow_vs_pressure.png",
            "fig6_load_velocity.png",
            "fig7_flows.png",
            "fig8_power.png",
            "hop_cycle.png"
        ]
    );
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn hop_runs_the_vertical_leg_to_a_target_at_either_fidelity() {
    // (extra arguments, apex bound, residual bound): measured |apex - target| 3.2e-13 m
    // and residual 7.5e-11 of the supply at paper fidelity; 1.3e-6 m and 8.1e-8 with
    // compressible oil and the spool.
    for (extra, apex_tol, residual_tol) in [
        (vec![], 3e-12, 8e-10),
        (
            vec![
                "-p",
                "fidelity.compressibility.enabled:=true",
                "-p",
                "fidelity.spool.enabled:=true",
            ],
            1e-5,
            5e-7,
        ),
    ] {
        let mut args = vec!["hop", "--hops", "3", "--height", "30mm", "--json"];
        args.extend(&extra);
        let v = json(&args);
        let hops = v["hops"].as_array().unwrap();
        assert_eq!(hops.len(), 3, "{v}");
        let mut worst: f64 = 0.0;
        for h in hops {
            worst = worst.max((h["apex_height"].as_f64().unwrap() - 0.03).abs());
            assert_eq!(h["takeoff_reason"], "valve_cutoff");
        }
        let fidelity = if extra.is_empty() {
            "paper"
        } else {
            "compressible"
        };
        assert_eq!(v["fidelity"], fidelity);
        within(
            &format!("hop --json, {fidelity}: |apex - 30 mm| (m)"),
            worst,
            apex_tol,
        );
        let e = &v["energy"];
        let (residual, supply) = (
            e["residual"].as_f64().unwrap(),
            e["supply"].as_f64().unwrap(),
        );
        within(
            &format!("hop --json, {fidelity}: energy residual (of the supply)"),
            (residual / supply).abs(),
            residual_tol,
        );
    }
    // The trace has the leg's columns, and every phase.
    let csv = std::env::temp_dir().join(format!("hopper_cli_hop_{}.csv", std::process::id()));
    let (code, _, err) = sim(&["hop", "--hops", "2", "--csv", csv.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    let text = std::fs::read_to_string(&csv).unwrap();
    let header = text.lines().next().unwrap();
    assert!(
        header.ends_with(",phase,height_m,body_velocity_m_per_s"),
        "{header}"
    );
    for phase in [",stance,", ",flight,", ",landing,"] {
        assert!(text.contains(phase), "no {phase} rows");
    }
    std::fs::remove_file(&csv).unwrap();
    // Out of reach and bad overrides: one line saying why.
    let (code, _, err) = sim(&["hop", "--height", "0.5"]);
    assert_eq!(code, 1);
    assert!(
        err.contains("reachable maximum") && err.lines().count() == 1,
        "{err}"
    );
    let (code, _, err) = sim(&["hop", "-p", "no.such:=1"]);
    assert_eq!(code, 2);
    assert!(err.contains("'no.such' is not a parameter"), "{err}");
    let (code, _, err) = sim(&["jump", "-p", "load.mass:=-3"]);
    assert_eq!(code, 1);
    assert!(err.contains("load.mass"), "{err}");
}

#[test]
fn param_overrides_switch_the_fidelity_of_a_jump() {
    let paper = json(&["jump", "--json"]);
    let comp = json(&[
        "jump",
        "--json",
        "-p",
        "fidelity.compressibility.enabled:=true",
    ]);
    let (vp, vc) = (
        paper["takeoff_velocity"].as_f64().unwrap(),
        comp["takeoff_velocity"].as_f64().unwrap(),
    );
    // 1.1518 m/s and 1.1544 m/s.
    golden::assert_near(vp, "paper.accumulator_40ml.takeoff_velocity");
    golden::assert_near(vc, "compressible.accumulator_40ml.takeoff_velocity");
}

#[test]
fn jump_to_a_target_velocity_and_with_auto_precharge_as_the_node_does() {
    // Targets below and above the no-accumulator maximum (0.887 m/s), up to the amplified one.
    let max = json(&["jump", "--json"])["takeoff_velocity"]
        .as_f64()
        .unwrap();
    let (mut dv, mut residual): (f64, f64) = (0.0, 0.0);
    for v in [0.5, 0.9, 1.0, 1.1] {
        assert!(v < max);
        let arg = v.to_string();
        let r = json(&["jump", "--velocity", &arg, "--json"]);
        let got = r["takeoff_velocity"].as_f64().unwrap();
        dv = dv.max(common::accuracy::rel_err(got, v));
        assert_eq!(r["end_reason"], "valve_cutoff");
        assert_eq!(r["mode"], 1);
        let supply = r["supply_energy"].as_f64().unwrap();
        residual = residual.max((r["energy_residual"].as_f64().unwrap() / supply).abs());
        if v == 1.0 {
            // 372.3 J.
            golden::assert_near(supply, "target.velocity_1ms.supply_energy");
        }
        // A slower push costs less supply energy than the full one.
        assert!(supply < json(&["jump", "--json"])["supply_energy"].as_f64().unwrap());
    }
    // Measured: <= 9.0e-14 relative; the energy balance of the cut-off push <= 3.1e-11 of
    // the supply.
    within(
        "jump --velocity: takeoff velocity against the target",
        dv,
        9e-13,
    );
    within(
        "jump --velocity: energy residual (of the supply)",
        residual,
        3e-10,
    );
    // Auto precharge at full effort picks the optimiser's precharge and its jump.
    let opt = json(&["optimize", "--json"]);
    let auto = json(&["jump", "--auto-precharge", "--json"]);
    let (p_opt, p_auto) = (
        opt["optimal_precharge"].as_f64().unwrap(),
        auto["precharge_pressure"].as_f64().unwrap(),
    );
    // Measured: the same precharge and energy, bit for bit.
    close(
        "auto precharge against the optimiser's",
        p_auto,
        p_opt,
        2e-15,
    );
    let (e_opt, e_auto) = (
        opt["kinetic_energy"].as_f64().unwrap(),
        auto["kinetic_energy"].as_f64().unwrap(),
    );
    close(
        "auto precharge's kinetic energy against the optimiser's",
        e_auto,
        e_opt,
        2e-15,
    );
    golden::assert_near(p_auto, "target.auto_precharge.precharge_pressure");
    golden::assert_near(e_auto, "target.auto_precharge.kinetic_energy");
    // Out of reach, or not a velocity: the node's reasons, one line.
    let (code, _, err) = sim(&["jump", "--velocity", "1.3"]);
    assert_eq!(code, 1);
    assert!(err.contains("reachable maximum 1.15"), "{err}");
    let (code, _, err) = sim(&["jump", "--velocity", "-1"]);
    assert_eq!(code, 1);
    assert!(err.contains("target must be > 0 m/s"), "{err}");
    // Without the accumulator the reach is the valve's alone.
    let r = json(&["jump", "--velocity", "0.8", "--no-accumulator", "--json"]);
    // Measured: 7.1e-14 relative.
    close(
        "jump --velocity 0.8 --no-accumulator: takeoff velocity",
        r["takeoff_velocity"].as_f64().unwrap(),
        0.8,
        7e-13,
    );
    assert_eq!(r["accumulator_enabled"], false);
    let (code, _, err) = sim(&["jump", "--velocity", "1.0", "--no-accumulator"]);
    assert_eq!(code, 1);
    assert!(err.contains("reachable maximum 0.88"), "{err}");
    let (code, _, err) = sim(&["jump", "--auto-precharge", "--no-accumulator"]);
    assert_eq!(code, 2, "{err}");
}

#[test]
fn a_partly_open_valve_is_a_valve_of_that_much_less_rated_flow() {
    // Eq. 1-5: the opening u multiplies the rated flow q_n on both metering edges, so a
    // push at --opening 0.5 is the push of a valve rated 0.5*q_n (15 L/min). At rtol 1e-12
    // the two agree to 6.5e-13 .. 1.4e-12 (the step control's scales differ).
    let q_n = 30e-3 / 60.0;
    let tight = ["--rtol", "1e-12", "--json"];
    let half = json(&[&["jump", "--opening", "0.5"][..], &tight].concat());
    let flow = format!("valve.rated_flow:={}", 0.5 * q_n);
    let rated = json(&[&["jump", "-p", &flow][..], &tight].concat());
    for key in [
        "takeoff_velocity",
        "separation_time",
        "supply_energy",
        "work_amplification",
    ] {
        let (a, b) = (half[key].as_f64().unwrap(), rated[key].as_f64().unwrap());
        common::accuracy::close(key, a, b, 1e-11);
    }
    // Metering less flow, the load leaves slower than with the valve fully open.
    let full = json(&["jump", "--rtol", "1e-12", "--json"]);
    assert!(half["takeoff_velocity"].as_f64() < full["takeoff_velocity"].as_f64());
    let (code, _, err) = sim(&["jump", "--opening", "0"]);
    assert_eq!(code, 1);
    assert!(
        err.contains("valve opening must be in (0, 1], got 0"),
        "{err}"
    );
}
