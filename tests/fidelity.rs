//! The effects beyond the paper (compressible oil, spool dynamics, inlet throttle,
//! leakage): off = the paper model bit for bit; on = energy closes, converges, stays
//! stable when stiff, and moves toward the paper's co-simulation.

use hopper_actuator::fidelity::FidelityParams;
use hopper_actuator::jump::{simulate, EndReason, JumpSummary, SimOptions, SwitchKind};
use hopper_actuator::model::ServoValve;
use hopper_actuator::ActuatorParams;

fn paper() -> ActuatorParams {
    ActuatorParams::default()
}

fn with(f: FidelityParams) -> ActuatorParams {
    let mut p = paper();
    p.fidelity = f;
    p
}

/// Every effect on at its physical defaults, with 0.5 % entrained air.
fn all_effects() -> FidelityParams {
    let mut f = FidelityParams::compressible();
    f.compressibility.air_fraction = 0.005;
    f.spool.enabled = true;
    f.accumulator_throttle.enabled = true;
    f.leakage.enabled = true;
    f
}

/// Each effect alone on top of compressible oil, then all of them.
fn effect_cases() -> Vec<(&'static str, FidelityParams)> {
    let c = FidelityParams::compressible();
    let mut air = c;
    air.compressibility.air_fraction = 0.005;
    let mut spool = c;
    spool.spool.enabled = true;
    let mut throttle = c;
    throttle.accumulator_throttle.enabled = true;
    let mut leak = c;
    leak.leakage.enabled = true;
    vec![
        ("compressible", c),
        ("air", air),
        ("spool", spool),
        ("throttle", throttle),
        ("leakage", leak),
        ("all", all_effects()),
    ]
}

fn opts(rtol: f64) -> SimOptions {
    SimOptions {
        rtol,
        stiff_rtol: rtol,
        ..SimOptions::default()
    }
}

fn run(p: &ActuatorParams, rtol: f64) -> JumpSummary {
    simulate(p, &opts(rtol)).unwrap().summary
}

#[test]
fn all_off_is_the_paper_model_bit_for_bit() {
    let reference = run(&paper(), 1e-10);
    // The paper-fidelity numbers.
    assert!((reference.takeoff_velocity - 1.1518).abs() < 1e-4);
    assert!((reference.kinetic_energy - 132.66).abs() < 0.01);
    // Every effect's values changed, every effect off: nothing may change.
    let mut f = FidelityParams::default();
    f.compressibility.bulk_modulus = 0.7e9;
    f.compressibility.air_fraction = 0.02;
    f.dead_volume_a = 30e-6;
    f.dead_volume_b = 30e-6;
    f.line_volume = 10e-6;
    f.spool.natural_frequency = 20.0;
    f.accumulator_throttle.rated_flow = 1e-5;
    f.leakage.coefficient = 1e-10;
    assert!(!f.any_enabled());
    for base in [paper(), paper().without_accumulator()] {
        let mut p = base;
        p.fidelity = f;
        let traced = SimOptions::default().with_rate(2000.0);
        assert_eq!(
            simulate(&p, &traced).unwrap(),
            simulate(&base, &traced).unwrap()
        );
    }
    let none = run(&paper().without_accumulator(), 1e-10);
    assert!((none.takeoff_velocity - 0.8868).abs() < 1e-4);
    assert!((none.kinetic_energy - 78.64).abs() < 0.01);
    // Parameter files written before the fidelity settings existed read as all off.
    let mut json = serde_json::to_value(paper()).unwrap();
    json.as_object_mut().unwrap().remove("fidelity");
    let old: ActuatorParams = serde_json::from_value(json).unwrap();
    assert_eq!(old, paper());
}

#[test]
fn refuses_effects_that_need_compressibility() {
    for name in ["spool", "throttle", "leakage"] {
        let mut f = FidelityParams::default();
        match name {
            "spool" => f.spool.enabled = true,
            "throttle" => f.accumulator_throttle.enabled = true,
            _ => f.leakage.enabled = true,
        }
        let err = simulate(&with(f), &SimOptions::default())
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("needs fidelity.compressibility.enabled"),
            "{name}: {err}"
        );
    }
}

#[test]
fn energy_balance_closes_with_each_effect() {
    for (name, f) in effect_cases() {
        for p in [with(f), with(f).without_accumulator()] {
            let s = run(&p, 1e-8);
            let e = &s.energy;
            assert!(
                e.residual.abs() < 1e-6 * e.supply,
                "{name}: residual {} of supply {}",
                e.residual,
                e.supply
            );
            for (what, x) in [
                ("throttling", e.throttling),
                ("friction", e.friction),
                ("gas", e.gas_stored),
                ("inlet", e.inlet_throttling),
                ("leakage", e.leakage),
            ] {
                assert!(x >= -1e-9 * e.supply, "{name}: {what} = {x}");
            }
            // An effect that is on takes its share.
            if f.leakage.enabled {
                assert!(e.leakage > 0.0, "{name}: no leakage loss");
            }
            if f.accumulator_throttle.enabled && p.accumulator.enabled {
                assert!(e.inlet_throttling > 0.0, "{name}: no inlet loss");
            } else {
                assert_eq!(e.inlet_throttling, 0.0);
            }
            // The compressibility work is small next to the supply: it is the oil held
            // compressed at separation, less what oil expanding in a larger volume gave
            // back (it may be < 0).
            assert!(
                e.oil_compression != 0.0 && e.oil_compression.abs() < 1e-2 * e.supply,
                "{name}"
            );
        }
    }
}

#[test]
fn converges_as_tolerance_tightens() {
    for f in [FidelityParams::compressible(), all_effects()] {
        let p = with(f);
        let reference = run(&p, 1e-11);
        let mut errs = vec![];
        for rtol in [1e-5, 1e-7, 1e-9] {
            let s = run(&p, rtol);
            errs.push((
                (s.takeoff_velocity - reference.takeoff_velocity).abs(),
                (s.separation_time - reference.separation_time).abs(),
            ));
        }
        println!("|dv|, |dt_sep| at rtol 1e-5, 1e-7, 1e-9: {errs:?}");
        for w in errs.windows(2) {
            assert!(w[1].0 < w[0].0 && w[1].1 < w[0].1, "{errs:?}");
        }
        // Tight runs agree to well below the event tolerance the README promises.
        assert!(errs[2].1 < 1e-9 && errs[2].0 < 1e-7, "{errs:?}");
    }
}

#[test]
fn stiff_oil_and_tiny_dead_volumes_integrate_in_bounded_steps() {
    let mut f = FidelityParams::compressible();
    f.compressibility.bulk_modulus = 1e10;
    f.dead_volume_a = 1e-9;
    f.dead_volume_b = 1e-9;
    f.line_volume = 0.0;
    for p in [with(f), with(f).without_accumulator()] {
        let s = run(&p, 1e-7);
        println!("stiff: {} steps, v = {}", s.steps, s.takeoff_velocity);
        assert!(s.steps < 5_000, "{} steps", s.steps);
        assert!(s.energy.residual.abs() < 1e-6 * s.energy.supply);
        // Nearly incompressible: close to the paper model (which it tends to).
        let incompressible = run(
            &ActuatorParams {
                fidelity: FidelityParams::default(),
                ..p
            },
            1e-10,
        );
        let dv = (s.takeoff_velocity - incompressible.takeoff_velocity).abs();
        assert!(
            dv < 2e-3 * incompressible.takeoff_velocity,
            "{} vs {}",
            s.takeoff_velocity,
            incompressible.takeoff_velocity
        );
        assert_eq!(s.end_reason, incompressible.end_reason);
    }
    // Stiffer still with the spool on: a stiff integrator keeps the step count bounded.
    f.spool.enabled = true;
    let s = run(&with(f), 1e-6);
    assert!(s.steps < 5_000, "{} steps", s.steps);
}

#[test]
fn compressible_model_tends_to_the_paper_model() {
    // Softer oil / larger dead volumes move the result further from the paper's.
    let paper_v = run(&paper(), 1e-10).takeoff_velocity;
    let mut last = 0.0;
    for (beta, vol) in [(1e10, 1e-8), (1.4e9, 1e-6), (0.5e9, 20e-6)] {
        let mut f = FidelityParams::compressible();
        f.compressibility.bulk_modulus = beta;
        f.dead_volume_a = vol;
        f.dead_volume_b = vol;
        f.line_volume = vol;
        let d = (run(&with(f), 1e-8).takeoff_velocity - paper_v).abs();
        assert!(d > last, "{d} at beta {beta} Pa, {vol} m^3");
        last = d;
    }
}

#[test]
fn moves_toward_the_co_simulation() {
    // Paper Sec. III-B: AMESim/ADAMS gave 1.144 m/s and 130.9 J with the accumulator
    // empty and the load separated.
    let paper_s = run(&paper(), 1e-10);
    let s = run(&with(all_effects()), 1e-8);
    println!(
        "all effects: v = {:.4} m/s, E = {:.2} J, separation {:.5} s, empty {:?}",
        s.takeoff_velocity, s.kinetic_energy, s.separation_time, s.accumulator_empty_time
    );
    assert!((s.takeoff_velocity - 1.144).abs() < (paper_s.takeoff_velocity - 1.144).abs());
    assert!((s.kinetic_energy - 130.9).abs() < (paper_s.kinetic_energy - 130.9).abs());
    assert!((s.takeoff_velocity - 1.144).abs() < 0.003 * 1.144);
    assert!((s.kinetic_energy - 130.9).abs() < 0.006 * 130.9);
    assert_eq!(s.end_reason, EndReason::Separation);
    let empty = s.accumulator_empty_time.expect("the accumulator empties");
    assert!(empty <= s.separation_time);
    let kinds: Vec<SwitchKind> = s.events.iter().map(|e| e.kind).collect();
    assert_eq!(kinds.first(), Some(&SwitchKind::AccumulatorCharging));
    assert_eq!(kinds.last(), Some(&SwitchKind::Separation));
    assert!(kinds.contains(&SwitchKind::AccumulatorEmpty));
    // Without accumulator it still runs to the stroke end, close to 0.887 m/s.
    let none = run(&with(all_effects()).without_accumulator(), 1e-8);
    assert_eq!(none.end_reason, EndReason::StrokeEnd);
    assert!(
        (none.takeoff_velocity - 0.887).abs() < 0.01 * 0.887,
        "{}",
        none.takeoff_velocity
    );
}

#[test]
fn compressible_trace_is_consistent() {
    let rate = 20_000.0;
    for (name, f) in effect_cases() {
        let p = with(f);
        let j = simulate(
            &p,
            &SimOptions {
                rtol: 1e-8,
                stiff_rtol: 1e-8,
                ..SimOptions::default()
            }
            .with_rate(rate),
        )
        .unwrap();
        let n_expected = (j.summary.separation_time * rate).floor() as usize + 1;
        assert_eq!(j.trace.len(), n_expected, "{name}");
        let valve = ServoValve::from(&p.valve);
        for s in &j.trace {
            assert!(s.p_a >= 0.0 && s.p_b >= 0.0, "{name}: cavitation floor");
            assert!(
                s.p_a <= s.p_supply * 1.02,
                "{name}: p_a {} at {}",
                s.p_a,
                s.time
            );
            assert!((s.q_a - (s.q_valve + s.q_accumulator)).abs() < 1e-15);
            assert!(s.gas_volume <= 40e-6 * (1.0 + 1e-9), "{name}");
            if s.accumulator_holding && !f.accumulator_throttle.enabled {
                assert_eq!(s.p_gas, s.p_a);
            }
            if !s.accumulator_holding {
                assert_eq!(s.q_accumulator, 0.0);
            }
            // The valve never passes more than its limit at the chamber's pressure.
            assert!(s.q_valve <= valve.limit_flow(s.p_supply, s.p_a) * (1.0 + 1e-6) + 1e-12);
            assert!((0.0..=1.0).contains(&s.valve_opening));
        }
        // The spool opens from 0; without it the valve is open from t = 0.
        let u0 = j.trace[0].valve_opening;
        assert_eq!(u0, if f.spool.enabled { 0.0 } else { 1.0 }, "{name}");
    }
}

#[test]
fn robust_across_sizes_precharges_and_masses() {
    // Every effect on, with more air and a strong throttle and leak than the defaults.
    let mut f = all_effects();
    f.compressibility.air_fraction = 0.01;
    f.accumulator_throttle.rated_flow = 1e-5;
    f.leakage.coefficient = 1e-11;
    for vol in [1e-6, 40e-6, 200e-6] {
        for p0 in [2e5, 92.3e5, 209e5] {
            for mass in [20.0, 500.0] {
                let mut p = paper().with_accumulator(vol, p0);
                p.load.mass = mass;
                p.fidelity = f;
                let s = run(&p, 1e-8);
                let e = &s.energy;
                assert!(
                    e.residual.abs() < 1e-6 * e.supply,
                    "{vol} m^3, {p0} Pa, {mass} kg: residual {} of {}",
                    e.residual,
                    e.supply
                );
                assert!(s.steps < 20_000, "{} steps", s.steps);
                assert!(s.separation_position <= 0.1 && s.takeoff_velocity > 0.0);
                assert!(s.kinetic_energy < e.supply);
            }
        }
    }
}

#[test]
fn optimal_precharge_barely_moves_with_compressibility_and_spool() {
    use hopper_actuator::optimize::{optimal_precharge, OptimizeOptions};
    let mut f = FidelityParams::compressible();
    f.spool.enabled = true;
    let o = optimal_precharge(&with(f), 40e-6, &opts(1e-7), &OptimizeOptions::default()).unwrap();
    println!(
        "compressible + spool: optimum {:.2} bar, {:.2} J, amplification {:.4}",
        o.optimal_precharge / 1e5,
        o.kinetic_energy,
        o.work_amplification
    );
    assert!(
        (o.optimal_precharge - 92.3e5).abs() < 5e5,
        "{} bar",
        o.optimal_precharge / 1e5
    );
    assert!(
        (1.6..=1.72).contains(&o.work_amplification),
        "{}",
        o.work_amplification
    );
}

/// MODE_TARGET_VELOCITY with compressible oil and spool dynamics: closing the valve no
/// longer stops the load at once, so the controller shoots for the cutoff velocity.
#[test]
fn target_velocity_with_compressibility_and_spool() {
    use hopper_actuator::actuator::{Actuator, JumpRequest, SimulatedActuator};
    use hopper_actuator::config::Settings;
    let mut s = Settings::default();
    s.actuator.fidelity = FidelityParams::compressible();
    s.actuator.fidelity.spool.enabled = true;
    let act = SimulatedActuator::default();
    let max = act
        .jump(&s, &JumpRequest::new(0, 0.0, 1, false, 1000.0).unwrap())
        .unwrap()
        .hops[0]
        .takeoff_velocity;
    for k in [2, 5, 8, 10] {
        let target = max * k as f64 / 10.0 * 0.999;
        let run = act
            .jump(&s, &JumpRequest::new(1, target, 1, false, 1000.0).unwrap())
            .unwrap();
        let h = &run.hops[0];
        assert!(
            (h.takeoff_velocity - target).abs() < 0.01 * target,
            "target {target}: got {}",
            h.takeoff_velocity
        );
        assert!(h.energy_residual.abs() < 1e-6 * h.supply_energy);
    }
    let err = act
        .jump(
            &s,
            &JumpRequest::new(1, max * 1.1, 1, false, 1000.0).unwrap(),
        )
        .unwrap_err();
    assert!(err.contains("reachable maximum"), "{err}");
    // Heights and hops run at this fidelity too (tests/hop_fidelity.rs checks them).
    s.leg.orientation = hopper_actuator::hop::Orientation::Vertical;
    let run = act
        .jump(&s, &JumpRequest::new(2, 0.02, 3, false, 1000.0).unwrap())
        .unwrap();
    assert_eq!(run.hops.len(), 3);
    for h in &run.hops {
        assert!((h.apex_height - 0.02).abs() < 1e-3, "{}", h.apex_height);
    }
}
