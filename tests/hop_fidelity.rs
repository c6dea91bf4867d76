//! The hopping leg and the controller on the compressible model (fidelity effects on):
//! phases in order, energy closing with gravity, contact, impacts and oil compression,
//! the paper-fidelity leg as the stiff limit, target accuracy and refused targets.
//!
//! Accuracy bounds sit at about 10x the error the code achieves (the measured figure is
//! in a comment; `common::accuracy` records each and fails one over 100x); the code's own
//! numbers are compared with tests/golden.json.

mod common;

use common::accuracy::{plausible, rel_err, within};
use common::golden;

use hopper_actuator::params::actuator::ActuatorParams;
use hopper_actuator::params::fidelity::FidelityParams;
use hopper_actuator::params::leg::{LegParams, Orientation};
use hopper_actuator::scenario::hop::{check_target, reachable_maximum, simulate_hops};
use hopper_actuator::scenario::jump::simulate;
use hopper_actuator::sim::leg::Target;
use hopper_actuator::sim::options::SimOptions;
use hopper_actuator::sim::outcome::EndReason as TakeoffReason;
use hopper_actuator::sim::outcome::{Phase, Run};

fn vertical() -> LegParams {
    LegParams {
        orientation: Orientation::Vertical,
        ..LegParams::default()
    }
}

fn compressible() -> ActuatorParams {
    ActuatorParams {
        fidelity: FidelityParams::compressible(),
        ..ActuatorParams::default()
    }
}

fn all_effects() -> ActuatorParams {
    let mut p = compressible();
    let f = &mut p.fidelity;
    f.compressibility.air_fraction = 0.005;
    f.spool.enabled = true;
    f.accumulator_throttle.enabled = true;
    f.leakage.enabled = true;
    p
}

fn opts() -> SimOptions {
    SimOptions::default()
}

fn hops(p: &ActuatorParams, leg: &LegParams, target: Target, n: u32, o: &SimOptions) -> Run {
    simulate_hops(p, leg, target, n, o).unwrap()
}

#[test]
fn five_hops_cycle_through_the_phases_and_close_the_energy_balance() {
    // (name, settings, residual bound, foot bound): measured |residual| 6.4e-8
    // (compressible) and 2.4e-7 (all effects, the README's figure) of the supply over the
    // 5 hops; the foot at most 1.3e-13 m and 7.7e-15 m below the ground.
    for (name, p, residual_tol, foot_tol) in [
        ("compressible", compressible(), 5e-7, 1.3e-12),
        ("all_effects", all_effects(), 1e-6, 8e-14),
    ] {
        let run = hops(
            &p,
            &vertical(),
            Target::MaxEffort,
            5,
            &opts().with_rate(2000.0),
        );
        assert_eq!(run.hops.len(), 5, "{name}");
        // The trace runs stance -> flight -> landing, five times, in that order.
        let mut phases = vec![run.trace[0].phase];
        for s in &run.trace {
            if *phases.last().unwrap() != s.phase {
                phases.push(s.phase);
            }
        }
        let cycle = [Phase::Stance, Phase::Flight, Phase::Landing];
        assert_eq!(phases.len(), 15, "{name}: {phases:?}");
        for (k, ph) in phases.iter().enumerate() {
            assert_eq!(*ph, cycle[k % 3], "{name}: {phases:?}");
        }
        // The foot never goes below the ground, and the body stays above its start.
        let below = run
            .trace
            .iter()
            .map(|s| s.sample.position - s.height)
            .fold(0.0, f64::max);
        within(
            &format!("{name}: foot below the ground (m)"),
            below,
            foot_tol,
        );
        let supply = run.energy.supply;
        within(
            &format!("{name}, five hops: energy residual (of the supply)"),
            (run.energy.residual / supply).abs(),
            residual_tol,
        );
        // Plausibility: plastic impacts take a little (measured 0.12 %, 0.11 %); the
        // number itself is pinned below.
        assert!(run.impact_loss > 0.0 && run.impact_loss < 0.01 * supply);
        let key = |what: &str| format!("hops.{name}.max_effort.{what}");
        golden::assert_near(run.impact_loss, &key("impact_loss"));
        golden::assert_near(supply, &key("energy_supply"));
        let m = p.load.mass;
        let g = vertical().gravity;
        for h in &run.hops {
            assert!(h.apex_time > h.takeoff_time);
            let td = h.touchdown_time.unwrap();
            assert!(td > h.apex_time);
            // Plausibility: the air spring catches the body with more than its weight
            // (measured 3.6 .. 4.8 m*g) and stores energy (127 .. 197 J).
            assert!(h.peak_landing_force.unwrap() > 2.0 * m * g);
            assert!(h.landing_energy_recovered.unwrap() > 50.0);
            assert!(h.supply_energy > 0.0);
            // The code's numbers: apexes 45 .. 66 mm (the first hop from rest, later ones
            // from a landing that charged the accumulator), landing force and energy.
            let hop = |what: &str| key(&format!("hop{}.{what}", h.index));
            if h.index == 1 || h.index == 5 {
                golden::assert_near(h.takeoff_velocity, &hop("takeoff_velocity"));
                golden::assert_near(h.apex_height, &hop("apex_height"));
                golden::assert_near(h.supply_energy, &hop("supply_energy"));
                golden::assert_near(h.peak_landing_force.unwrap(), &hop("peak_landing_force"));
                golden::assert_near(
                    h.landing_energy_recovered.unwrap(),
                    &hop("landing_energy_recovered"),
                );
            }
        }
        // Plausibility, the bounce: later pushes cost less supply than the first
        // (measured 0.45, 0.46 of it).
        assert!(run.hops[4].supply_energy < 0.7 * run.hops[0].supply_energy);
    }
}

/// Stiff oil, tiny dead volumes and a light foot: the compressible leg tends to the
/// paper-fidelity (incompressible, massless) one, and gets closer as the oil stiffens.
#[test]
fn compressible_leg_tends_to_the_paper_leg() {
    let paper = hops(
        &ActuatorParams::default(),
        &vertical(),
        Target::MaxEffort,
        2,
        &opts(),
    );
    let gap = |bulk: f64, dead: f64, foot: f64| {
        let mut p = compressible();
        p.fidelity.compressibility.bulk_modulus = bulk;
        p.fidelity.dead_volume_a = dead;
        p.fidelity.dead_volume_b = dead;
        p.fidelity.line_volume = 0.0;
        let leg = LegParams {
            foot_mass: foot,
            ..vertical()
        };
        let run = hops(&p, &leg, Target::MaxEffort, 2, &opts());
        let d = |k: usize| {
            let (a, b) = (&run.hops[k], &paper.hops[k]);
            (
                (a.apex_height - b.apex_height).abs(),
                (a.takeoff_velocity - b.takeoff_velocity).abs() / b.takeoff_velocity,
            )
        };
        (d(0), d(1))
    };
    let soft = gap(1.4e9, 2e-6, 0.5);
    let stiff = gap(2e10, 1e-7, 0.05);
    // Hop 1 from rest; hop 2 after a landing on the air spring. Measured (stiff): apex
    // 8.3e-5 m and velocity 6.1e-4 relative off the paper leg's on hop 1, 1.1e-4 m and
    // 1.0e-3 on hop 2.
    for (q, w, bound) in [
        ("hop 1 apex (m)", stiff.0 .0, 8e-4),
        ("hop 1 takeoff velocity (relative)", stiff.0 .1, 6e-3),
        ("hop 2 apex (m)", stiff.1 .0, 1.1e-3),
        ("hop 2 takeoff velocity (relative)", stiff.1 .1, 1e-2),
    ] {
        within(
            &format!("stiff compressible leg against the paper leg: {q}"),
            w,
            bound,
        );
    }
    // Measured: the stiff gap is 0.07 and 0.06 of the soft one.
    assert!(stiff.0 .0 < 0.25 * soft.0 .0, "{soft:?} -> {stiff:?}");
    assert!(stiff.0 .1 < 0.25 * soft.0 .1, "{soft:?} -> {stiff:?}");
}

/// Horizontal, the leg code's one push is the compressible jump of `jump::simulate`.
#[test]
fn horizontal_push_is_the_compressible_jump() {
    for p in [compressible(), all_effects()] {
        let hop = hops(&p, &LegParams::default(), Target::MaxEffort, 1, &opts()).hops[0];
        let jump = simulate(&p, &opts()).unwrap();
        // The same push on the same engine, the same steps: the same bits.
        assert_eq!(hop.takeoff_velocity, jump.hops[0].takeoff_velocity);
        assert_eq!(hop.takeoff_time, jump.hops[0].takeoff_time);
        assert_eq!(hop.supply_energy, jump.energy.supply);
    }
}

#[test]
fn apex_converges_as_the_tolerance_tightens() {
    let p = all_effects();
    let apex = |rtol: f64| {
        let o = SimOptions {
            stiff_rtol: rtol,
            ..opts()
        };
        hops(&p, &vertical(), Target::MaxEffort, 3, &o).hops[2].apex_height
    };
    let reference = apex(1e-10);
    let e6 = (apex(1e-6) - reference).abs();
    let e8 = (apex(1e-8) - reference).abs();
    // Measured: 4.1e-7 m at 1e-6, 2.6e-9 m at 1e-8.
    within(
        "apex of hop 3 at stiff_rtol 1e-6 against 1e-10 (m)",
        e6,
        3e-6,
    );
    within(
        "apex of hop 3 at stiff_rtol 1e-8 against 1e-10 (m)",
        e8,
        2e-8,
    );
    assert!(e8 < 0.05 * e6, "{e6} -> {e8}");
}

#[test]
fn target_heights_within_0_02_mm_across_the_range() {
    // |apex - target| (m), of the target, over three hops at 30 mm, the residual there.
    let mut worst = [0.0f64; 4];
    for (name, p) in [
        ("compressible", compressible()),
        ("all_effects", all_effects()),
    ] {
        let leg = vertical();
        let (v_max, h_max) = reachable_maximum(&p, &leg, &opts()).unwrap();
        // The reach is the first max-effort hop from rest (46.2 mm, 45.4 mm).
        let key = |what: &str| format!("hops.{name}.max_effort.hop1.{what}");
        golden::assert_near(h_max, &key("apex_height"));
        golden::assert_near(v_max, &key("takeoff_velocity"));
        for k in 1..=9 {
            let target = h_max * k as f64 / 10.0;
            check_target(&p, &leg, Target::Height(target), &opts()).unwrap();
            let h = hops(&p, &leg, Target::Height(target), 1, &opts()).hops[0];
            let d = (h.apex_height - target).abs();
            worst[0] = worst[0].max(d);
            worst[1] = worst[1].max(d / target);
            assert_eq!(
                h.takeoff_reason,
                TakeoffReason::ValveCutoff,
                "{name} {target}"
            );
        }
        // Three hops at one height: each hop is shot from its own landing.
        let run = hops(&p, &leg, Target::Height(0.03), 3, &opts());
        for h in &run.hops {
            worst[2] = worst[2].max((h.apex_height - 0.03).abs());
        }
        worst[3] = worst[3].max((run.energy.residual / run.energy.supply).abs());
    }
    // Measured: |apex - target| <= 4.6e-6 m (the README promises 0.02 mm), at most 3.2e-4
    // of the target (5.5e-7 m, 1.2e-4 at the smallest, 4.6 mm); the three hops at 30 mm
    // within 1.2e-6 m; residual 6.8e-8, 2.6e-7 of the supply.
    within("target heights, worst of 18 (m)", worst[0], 2e-5);
    within(
        "target heights, worst of 18 (of the target)",
        worst[1],
        2e-3,
    );
    within("three hops to 30 mm, worst (m)", worst[2], 1e-5);
    within(
        "three hops to 30 mm: energy residual (of the supply)",
        worst[3],
        1e-6,
    );
}

#[test]
fn target_velocities_within_2e_4_in_both_orientations() {
    let mut worst: f64 = 0.0;
    for leg in [LegParams::default(), vertical()] {
        let p = all_effects();
        let (v_max, _) = reachable_maximum(&p, &leg, &opts()).unwrap();
        for k in 2..=9 {
            let target = v_max * k as f64 / 10.0;
            check_target(&p, &leg, Target::Velocity(target), &opts()).unwrap();
            let h = hops(&p, &leg, Target::Velocity(target), 1, &opts()).hops[0];
            worst = worst.max(rel_err(h.takeoff_velocity, target));
        }
    }
    // Measured: <= 4.2e-5 relative horizontal, 2.1e-5 vertical (the README promises 1e-4).
    within("target velocities, worst of 16 (relative)", worst, 2e-4);
}

#[test]
fn refuses_targets_out_of_reach_with_the_limits_in_the_reason() {
    let p = all_effects();
    let leg = vertical();
    let (v_max, h_max) = reachable_maximum(&p, &leg, &opts()).unwrap();
    let err = check_target(&p, &leg, Target::Height(h_max + 0.01), &opts()).unwrap_err();
    assert!(
        err.contains("reachable maximum") && err.contains(&format!("{h_max:.4}")),
        "{err}"
    );
    let err = check_target(&p, &leg, Target::Velocity(1.1 * v_max), &opts()).unwrap_err();
    assert!(err.contains("reachable maximum"), "{err}");
    // The spool's lag makes a smallest push: far below it is refused, and says it; a
    // height below the smallest hop but within the 1 mm spec gets that hop.
    let err = check_target(&p, &leg, Target::Velocity(1e-3), &opts()).unwrap_err();
    assert!(err.contains("smallest push"), "{err}");
    check_target(&p, &leg, Target::Height(1e-4), &opts()).unwrap();
    let h = hops(&p, &leg, Target::Height(1e-4), 1, &opts()).hops[0];
    plausible(
        "apex for a 0.1 mm target: the smallest hop, within the 1 mm spec (m)",
        h.apex_height,
        1e-4,
        1.1e-3,
    );
    for bad in [0.0, -0.01, f64::NAN] {
        assert!(check_target(&p, &leg, Target::Height(bad), &opts()).is_err());
    }
}
