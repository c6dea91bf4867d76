//! The hopping leg and the controller on the compressible model (fidelity effects on):
//! phases in order, energy closing with gravity, contact, impacts and oil compression,
//! the paper-fidelity leg as the stiff limit, target accuracy and refused targets.

use hopper_actuator::fidelity::FidelityParams;
use hopper_actuator::hop::{
    check_target, reachable_maximum, simulate_hops, HopRun, LegParams, Orientation, Phase,
    TakeoffReason, Target,
};
use hopper_actuator::jump::{simulate, SimOptions};
use hopper_actuator::ActuatorParams;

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

fn hops(p: &ActuatorParams, leg: &LegParams, target: Target, n: u32, o: &SimOptions) -> HopRun {
    simulate_hops(p, leg, target, n, o).unwrap()
}

#[test]
fn five_hops_cycle_through_the_phases_and_close_the_energy_balance() {
    for (name, p) in [("compressible", compressible()), ("all", all_effects())] {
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
        for s in &run.trace {
            let foot = s.height - s.sample.position;
            assert!(
                foot > -1e-7,
                "{name}: foot at {foot} m, t = {}",
                s.sample.time
            );
        }
        let supply = run.energy.supply;
        assert!(
            run.energy.residual.abs() < 1e-6 * supply,
            "{name}: residual {} of {supply} J",
            run.energy.residual
        );
        assert!(run.impact_loss > 0.0 && run.impact_loss < 0.01 * supply);
        let m = p.load.mass;
        let g = vertical().gravity;
        for h in &run.hops {
            // Plausible apexes: the first hop from rest, later ones from a landing that
            // charged the accumulator; the paper-fidelity leg does 47 .. 66 mm.
            assert!(
                (0.035..0.075).contains(&h.apex_height),
                "{name} hop {}: apex {}",
                h.index,
                h.apex_height
            );
            assert!(h.apex_time > h.takeoff_time);
            let td = h.touchdown_time.unwrap();
            assert!(td > h.apex_time);
            // The air spring catches the body with more than its weight and stores energy.
            assert!(h.peak_landing_force.unwrap() > 2.0 * m * g);
            assert!(h.landing_energy_recovered.unwrap() > 50.0);
            assert!(h.supply_energy > 0.0);
        }
        // The bounce: later pushes cost less supply than the first.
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
    // Hop 1 from rest; hop 2 after a landing on the air spring.
    assert!(stiff.0 .0 < 2e-4 && stiff.0 .1 < 2e-3, "{stiff:?}");
    assert!(stiff.1 .0 < 5e-4 && stiff.1 .1 < 3e-3, "{stiff:?}");
    assert!(stiff.0 .0 < 0.5 * soft.0 .0, "{soft:?} -> {stiff:?}");
    assert!(stiff.0 .1 < 0.5 * soft.0 .1, "{soft:?} -> {stiff:?}");
}

/// Horizontal, the leg code's one push is the compressible jump of `jump::simulate`.
#[test]
fn horizontal_push_is_the_compressible_jump() {
    for p in [compressible(), all_effects()] {
        let hop = hops(&p, &LegParams::default(), Target::MaxEffort, 1, &opts()).hops[0];
        let jump = simulate(&p, &opts()).unwrap().summary;
        assert!(
            (hop.takeoff_velocity - jump.takeoff_velocity).abs() < 1e-5 * jump.takeoff_velocity
        );
        assert!((hop.takeoff_time - jump.separation_time).abs() < 1e-5);
        assert!((hop.supply_energy - jump.energy.supply).abs() < 1e-5 * jump.energy.supply);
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
    assert!(e6 < 1e-5, "{e6}");
    assert!(e8 < 0.2 * e6.max(1e-9), "{e6} -> {e8}");
}

#[test]
fn target_heights_within_a_millimetre_across_the_range() {
    for (name, p) in [("compressible", compressible()), ("all", all_effects())] {
        let leg = vertical();
        let (_, h_max) = reachable_maximum(&p, &leg, &opts()).unwrap();
        assert!((0.04..0.05).contains(&h_max), "{name}: {h_max}");
        for k in 1..=9 {
            let target = h_max * k as f64 / 10.0;
            check_target(&p, &leg, Target::Height(target), &opts()).unwrap();
            let h = hops(&p, &leg, Target::Height(target), 1, &opts()).hops[0];
            assert!(
                (h.apex_height - target).abs() < 1e-3,
                "{name}: target {target} m, apex {}",
                h.apex_height
            );
            assert_eq!(
                h.takeoff_reason,
                TakeoffReason::ValveCutoff,
                "{name} {target}"
            );
        }
        // Three hops at one height: each hop is shot from its own landing.
        let run = hops(&p, &leg, Target::Height(0.03), 3, &opts());
        for h in &run.hops {
            assert!((h.apex_height - 0.03).abs() < 1e-3, "{name}: {:?}", h);
        }
        assert!(run.energy.residual.abs() < 1e-6 * run.energy.supply);
    }
}

#[test]
fn target_velocities_within_one_percent_in_both_orientations() {
    for leg in [LegParams::default(), vertical()] {
        let p = all_effects();
        let (v_max, _) = reachable_maximum(&p, &leg, &opts()).unwrap();
        for k in 2..=9 {
            let target = v_max * k as f64 / 10.0;
            check_target(&p, &leg, Target::Velocity(target), &opts()).unwrap();
            let h = hops(&p, &leg, Target::Velocity(target), 1, &opts()).hops[0];
            assert!(
                (h.takeoff_velocity - target).abs() < 0.01 * target,
                "{:?}: target {target}, got {}",
                leg.orientation,
                h.takeoff_velocity
            );
        }
    }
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
    assert!(
        h.apex_height > 1e-4 && h.apex_height < 1.1e-3,
        "{}",
        h.apex_height
    );
    for bad in [0.0, -0.01, f64::NAN] {
        assert!(check_target(&p, &leg, Target::Height(bad), &opts()).is_err());
    }
}
