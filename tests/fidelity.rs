//! The effects beyond the paper (compressible oil, spool dynamics, inlet throttle,
//! leakage): off = the paper model bit for bit; on = energy closes, converges, stays
//! stable when stiff, and moves toward the paper's co-simulation.
//!
//! Accuracy bounds sit at about 10x the error the code achieves (the measured figure is
//! in a comment; `common::accuracy` records each and fails one over 100x); the code's own
//! numbers are compared with tests/golden.json.

mod common;

use common::accuracy::{close_over, plausible, rel_err, within};
use common::golden;

use hopper_actuator::model::valve::ServoValve;
use hopper_actuator::params::actuator::ActuatorParams;
use hopper_actuator::params::fidelity::FidelityParams;
use hopper_actuator::scenario::jump::simulate;
use hopper_actuator::sim::options::SimOptions;
use hopper_actuator::sim::outcome::Run;
use hopper_actuator::sim::outcome::{EndReason, Sample, SwitchKind};

fn paper() -> ActuatorParams {
    ActuatorParams::default()
}

fn with(f: FidelityParams) -> ActuatorParams {
    let mut p = paper();
    p.fidelity = f;
    p
}

use hopper_actuator::scenario::cases::all_effects;

/// Each effect alone on top of compressible oil, then all of them: the fidelity table's
/// rows (src/golden.rs) but the paper's, the spool's other frequencies and the larger
/// dead volumes.
fn effect_cases() -> Vec<(&'static str, FidelityParams)> {
    hopper_actuator::scenario::cases::fidelity_rows(&paper())
        .into_iter()
        .filter(|r| {
            [
                "compressible",
                "air",
                "spool_150hz",
                "throttle",
                "leakage",
                "all_effects",
            ]
            .contains(&r.key)
        })
        .map(|r| (r.key, r.params.fidelity))
        .collect()
}

fn opts(rtol: f64) -> SimOptions {
    SimOptions {
        rtol,
        stiff_rtol: rtol,
        ..SimOptions::default()
    }
}

fn run(p: &ActuatorParams, rtol: f64) -> Run {
    simulate(p, &opts(rtol)).unwrap()
}

#[test]
fn all_off_is_the_paper_model_bit_for_bit() {
    // The paper model at rtol 1e-10 (stiff_rtol does not enter it) is the golden
    // paper-fidelity jump (1.1518 m/s, 132.66 J).
    let reference = run(&paper(), 1e-10);
    golden::assert_near(
        reference.hops[0].takeoff_velocity,
        "paper.accumulator_40ml.takeoff_velocity",
    );
    golden::assert_near(
        reference.hops[0].kinetic_energy,
        "paper.accumulator_40ml.kinetic_energy",
    );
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
    // 0.8868 m/s, 78.64 J.
    let none = run(&paper().without_accumulator(), 1e-10);
    golden::assert_near(
        none.hops[0].takeoff_velocity,
        "paper.no_accumulator.takeoff_velocity",
    );
    golden::assert_near(
        none.hops[0].kinetic_energy,
        "paper.no_accumulator.kinetic_energy",
    );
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
    let (mut residual, mut negative, mut compression): (f64, f64, [f64; 2]) =
        (0.0, 0.0, [f64::INFINITY, 0.0]);
    for (name, f) in effect_cases() {
        for p in [with(f), with(f).without_accumulator()] {
            let s = run(&p, 1e-8);
            let e = &s.energy;
            residual = residual.max((e.residual / e.supply).abs());
            for x in [
                e.throttling,
                e.friction,
                e.gas_stored,
                e.inlet_throttling,
                e.leakage,
            ] {
                negative = negative.max(-x / e.supply);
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
            assert!(e.oil_compression != 0.0, "{name}");
            let c = (e.oil_compression / e.supply).abs();
            compression = [compression[0].min(c), compression[1].max(c)];
        }
    }
    // Measured at rtol 1e-8: |residual| <= 3.1e-9 of the supply (the throttle with the
    // accumulator; all effects 2.4e-9; 3.7e-10 without it); no loss term below 0.
    within(
        "energy residual, worst effect (of the supply)",
        residual,
        2e-8,
    );
    within("most negative loss term (of the supply)", negative, 2e-15);
    // Plausibility: the compressibility work is small next to the supply: it is the oil
    // held compressed at separation, less what oil expanding in a larger volume gave back
    // (it may be < 0). Measured 1.5e-5 .. 7.8e-4 of the supply.
    plausible(
        "|oil compression| of the supply, least",
        compression[0],
        0.0,
        3e-3,
    );
    plausible(
        "|oil compression| of the supply, most",
        compression[1],
        0.0,
        3e-3,
    );
}

#[test]
fn converges_as_tolerance_tightens() {
    // |dv| at rtol 1e-5, 1e-7, 1e-9 and |dt_sep| at 1e-9: the worse of the two models.
    let mut worst = [0.0f64; 4];
    for f in [FidelityParams::compressible(), all_effects()] {
        let p = with(f);
        let reference = run(&p, 1e-11);
        let mut errs = vec![];
        for rtol in [1e-5, 1e-7, 1e-9] {
            let s = run(&p, rtol);
            errs.push((
                (s.hops[0].takeoff_velocity - reference.hops[0].takeoff_velocity).abs(),
                (s.hops[0].takeoff_time - reference.hops[0].takeoff_time).abs(),
            ));
        }
        println!("|dv|, |dt_sep| at rtol 1e-5, 1e-7, 1e-9: {errs:?}");
        for w in errs.windows(2) {
            assert!(w[1].0 < w[0].0 && w[1].1 < w[0].1, "{errs:?}");
        }
        for (w, e) in worst
            .iter_mut()
            .zip([errs[0].0, errs[1].0, errs[2].0, errs[2].1])
        {
            *w = w.max(e);
        }
    }
    // Measured (compressible; all effects): |dv| 2.1e-5, 3.5e-5 m/s at 1e-5;
    // 5.4e-8, 2.4e-7 m/s at 1e-7 (the README's "within 2.5e-7 m/s"); 3.0e-10,
    // 3.6e-10 m/s and |dt_sep| 1.9e-11, 4.4e-11 s at 1e-9.
    within(
        "takeoff velocity at rtol 1e-5 against 1e-11 (m/s)",
        worst[0],
        2e-4,
    );
    within(
        "takeoff velocity at rtol 1e-7 against 1e-11 (m/s)",
        worst[1],
        1e-6,
    );
    within(
        "takeoff velocity at rtol 1e-9 against 1e-11 (m/s)",
        worst[2],
        3e-9,
    );
    within(
        "separation time at rtol 1e-9 against 1e-11 (s)",
        worst[3],
        3e-10,
    );
}

#[test]
fn stiff_oil_and_tiny_dead_volumes_integrate_in_bounded_steps() {
    let mut f = FidelityParams::compressible();
    f.compressibility.bulk_modulus = 1e10;
    f.dead_volume_a = 1e-9;
    f.dead_volume_b = 1e-9;
    f.line_volume = 0.0;
    let mut residual: f64 = 0.0;
    for p in [with(f), with(f).without_accumulator()] {
        let s = run(&p, 1e-7);
        println!(
            "stiff: {} steps, v = {}",
            s.steps, s.hops[0].takeoff_velocity
        );
        // Measured: 313 steps (accumulator), 479 (none); residual 7.0e-9, 6.9e-9 of the
        // supply at rtol 1e-7.
        assert!(s.steps < 2_500, "{} steps", s.steps);
        residual = residual.max((s.energy.residual / s.energy.supply).abs());
        // Nearly incompressible: close to the paper model (which it tends to).
        let incompressible = run(
            &ActuatorParams {
                fidelity: FidelityParams::default(),
                ..p
            },
            1e-10,
        );
        // Measured: 3.0e-4 relative with the accumulator (its charging is the stiffest
        // part), 1.5e-7 without.
        let (case, bound) = if p.accumulator.enabled {
            ("with the accumulator", 1e-3)
        } else {
            ("without accumulator", 1e-6)
        };
        within(
            &format!("stiff oil against the paper model, {case}: takeoff velocity (relative)"),
            rel_err(
                s.hops[0].takeoff_velocity,
                incompressible.hops[0].takeoff_velocity,
            ),
            bound,
        );
        assert_eq!(
            s.hops[0].takeoff_reason,
            incompressible.hops[0].takeoff_reason
        );
    }
    within(
        "stiff oil: energy residual, worse of two (of the supply)",
        residual,
        5e-8,
    );
    // Stiffer still with the spool on: a stiff integrator keeps the step count bounded.
    f.spool.enabled = true;
    let s = run(&with(f), 1e-6);
    // Measured 177 steps.
    assert!(s.steps < 1_000, "{} steps", s.steps);
}

#[test]
fn compressible_model_tends_to_the_paper_model() {
    // Softer oil / larger dead volumes move the result further from the paper's.
    let paper_v = run(&paper(), 1e-10).hops[0].takeoff_velocity;
    let mut last = 0.0;
    for (beta, vol) in [(1e10, 1e-8), (1.4e9, 1e-6), (0.5e9, 20e-6)] {
        let mut f = FidelityParams::compressible();
        f.compressibility.bulk_modulus = beta;
        f.dead_volume_a = vol;
        f.dead_volume_b = vol;
        f.line_volume = vol;
        let d = (run(&with(f), 1e-8).hops[0].takeoff_velocity - paper_v).abs();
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
        s.hops[0].takeoff_velocity,
        s.hops[0].kinetic_energy,
        s.hops[0].takeoff_time,
        s.accumulator_empty_time()
    );
    // Closer to it than the paper model: the distances' ratio is below 1.
    let dist = |v: f64, e: f64| ((v - 1.144).abs(), (e - 130.9).abs());
    let (dv, de) = dist(s.hops[0].takeoff_velocity, s.hops[0].kinetic_energy);
    let (pv, pe) = dist(
        paper_s.hops[0].takeoff_velocity,
        paper_s.hops[0].kinetic_energy,
    );
    within(
        "distance to the co-simulation's 1.144 m/s, over the paper model's",
        dv / pv,
        1.0,
    );
    within(
        "distance to the co-simulation's 130.9 J, over the paper model's",
        de / pe,
        1.0,
    );
    // Agreement with the paper's co-simulation: measured 1.14331 m/s (6.9e-4 below
    // 1.144) and 130.717 J (0.18 J below 130.9); the bounds are that difference plus the
    // paper's rounding of its last digit.
    within(
        "distance to the co-simulation's 1.144 m/s (m/s)",
        dv,
        6.9e-4 + 5e-4,
    );
    within(
        "distance to the co-simulation's 130.9 J (J)",
        de,
        0.184 + 0.05,
    );
    // The code's own numbers (the fidelity table's all-effects row, same settings and
    // tolerances).
    golden::assert_near(
        s.hops[0].takeoff_velocity,
        "fidelity_table.accumulator_40ml.all_effects.takeoff_velocity",
    );
    golden::assert_near(
        s.hops[0].kinetic_energy,
        "fidelity_table.accumulator_40ml.all_effects.kinetic_energy",
    );
    assert_eq!(s.hops[0].takeoff_reason, EndReason::Separation);
    let empty = s.accumulator_empty_time().expect("the accumulator empties");
    assert!(empty <= s.hops[0].takeoff_time);
    let kinds: Vec<SwitchKind> = s.events.iter().map(|e| e.kind).collect();
    assert_eq!(kinds.first(), Some(&SwitchKind::AccumulatorCharging));
    assert_eq!(kinds.last(), Some(&SwitchKind::Separation));
    assert!(kinds.contains(&SwitchKind::AccumulatorEmpty));
    // Without accumulator it still runs to the stroke end, close to the paper's 0.887 m/s
    // and 78.7 J: measured 0.88691 m/s (9.1e-5 off) and 78.661 J (0.039 J off), bounded by
    // that plus the paper's rounding.
    let none = run(&with(all_effects()).without_accumulator(), 1e-8);
    assert_eq!(none.hops[0].takeoff_reason, EndReason::StrokeEnd);
    close_over(
        "no accumulator: takeoff velocity against the paper's 0.887 m/s (m/s)",
        none.hops[0].takeoff_velocity,
        0.887,
        1.0,
        9.1e-5 + 5e-4,
    );
    close_over(
        "no accumulator: kinetic energy against the paper's 78.7 J (J)",
        none.hops[0].kinetic_energy,
        78.7,
        1.0,
        0.039 + 0.05,
    );
    golden::assert_near(
        none.hops[0].takeoff_velocity,
        "fidelity_table.no_accumulator.all_effects.takeoff_velocity",
    );
}

/// beta_eff(p) of oil with entrained air at gauge pressure p, the mixture law of the
/// `//!` header of src/model/compressible.rs (written out here, not the model's code).
fn bulk_modulus(f: &FidelityParams, p: f64) -> f64 {
    let c = &f.compressibility;
    if c.air_fraction == 0.0 {
        return c.bulk_modulus;
    }
    let p_abs = p + 101_325.0;
    let r = c.air_fraction / (1.0 - c.air_fraction)
        * (101_325.0 / p_abs).powf(1.0 / c.air_polytropic_index);
    (1.0 + r) / (1.0 / c.bulk_modulus + r / (c.air_polytropic_index * p_abs))
}

#[test]
fn compressible_trace_is_consistent() {
    use std::f64::consts::PI;
    let rate = 20_000.0;
    let dt = 1.0 / rate;
    // The paper's cylinder and valve (Table II), computed here from D = 25 mm,
    // d = 16 mm, q_n = 30 L/min at p_n = 210 bar, rather than taken from the model.
    let (d_piston, d_rod, stroke) = (0.025_f64, 0.016_f64, 0.1);
    let area_a = PI / 4.0 * d_piston * d_piston;
    let area_b = PI / 4.0 * (d_piston * d_piston - d_rod * d_rod);
    let (q_n, p_n) = (30e-3 / 60.0, 210e5_f64);
    let k_v = q_n / p_n.sqrt();
    // The valve edges' laminar region (src/model/compressible.rs: LAMINAR_PRESSURE).
    let p_lam = 1e4_f64;
    let orifice = |u: f64, dp: f64| u * k_v * dp / (dp * dp + p_lam * p_lam).sqrt().sqrt();
    let (mass, friction) = (200.0, 1000.0);
    let (v0, p0, n_gas) = (40e-6_f64, 92.3e5_f64, 1.4);
    let stall = 210e5 * area_a;
    // force, acceleration, q_v, q_b, adiabat, continuity A and B, wiring, valve excess,
    // gas volume: the worst of the cases.
    let mut worst = [0.0f64; 10];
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
        let n_expected = (j.hops[0].takeoff_time * rate).floor() as usize + 1;
        assert_eq!(j.samples().len(), n_expected, "{name}");
        let valve = ServoValve::from(&p.valve);
        let c_leak = if f.leakage.enabled {
            f.leakage.coefficient
        } else {
            0.0
        };
        let (mut e_force, mut e_accel, mut e_qv, mut e_qb, mut e_gas) =
            (0.0_f64, 0.0_f64, 0.0_f64, 0.0_f64, 0.0_f64);
        for s in &j.samples() {
            assert!(s.p_a >= 0.0 && s.p_b >= 0.0, "{name}: cavitation floor");
            assert!(
                s.p_a <= s.p_supply * 1.02,
                "{name}: p_a {} at {}",
                s.p_a,
                s.time
            );
            worst[9] = worst[9].max(s.gas_volume / 40e-6);
            // Invariants that hold by construction of the outputs (q_a is computed as
            // q_v + q_c; without throttle P_gas is p_a while holding; q_c = 0 while empty):
            // kept to pin the trace's sign conventions, they cannot fail on the physics.
            worst[7] = worst[7].max((s.q_a - (s.q_valve + s.q_accumulator)).abs() / q_n);
            if s.accumulator_holding && !f.accumulator_throttle.enabled {
                assert_eq!(s.p_gas, s.p_a);
            }
            if !s.accumulator_holding {
                assert_eq!(s.q_accumulator, 0.0);
                assert_eq!((s.p_gas, s.gas_volume), (p0, v0), "{name}: empty");
            }
            // The valve never passes more than its limit at the chamber's pressure.
            worst[8] = worst[8].max((s.q_valve - valve.limit_flow(s.p_supply, s.p_a)) / q_n);
            assert!((0.0..=1.0).contains(&s.valve_opening));
            // Checks against the equations, with the areas and coefficients from above:
            // eq. 13, F = p_a*A_p - p_b*alpha*A_p; eq. 14, m*a = F - B*v while pushing;
            let force = s.p_a * area_a - s.p_b * area_b;
            e_force = e_force.max((s.force - force).abs() / stall);
            if force - friction * s.velocity > 0.0 {
                let a = (force - friction * s.velocity) / mass;
                e_accel = e_accel.max((s.acceleration - a).abs() / (stall / mass));
            }
            // the valve edges P->A and B->T with the laminar region;
            let u = s.valve_opening;
            e_qv = e_qv.max((s.q_valve - orifice(u, s.p_supply - s.p_a)).abs() / q_n);
            e_qb = e_qb.max((s.q_b - orifice(u, s.p_b - s.p_tank)).abs() / q_n);
            // the gas on its adiabat P_gas*V_gas^n = P0*V0^n (eq. 9).
            if s.accumulator_holding {
                let pv = s.p_gas * s.gas_volume.powf(n_gas);
                e_gas = e_gas.max((pv / (p0 * v0.powf(n_gas)) - 1.0).abs());
            }
        }
        // Continuity of both chambers, integrated over the push: the oil compressed in a
        // chamber is what flowed in less what the piston displaced, with the chamber
        // volumes V_A = V_dA + V_line + A_p*x, V_B = V_dB + alpha*A_p*(L - x) and beta_eff
        // from the mixture law; the accumulator's flow enters as the change of the gas
        // volume (q_c = dV_gas/dt, eq. 10):
        //   int V_A/beta dp_a = int (q_v - q_l - A_p*v) dt + V_gas(t) - V_gas(0)
        //   int V_B/beta dp_b = int (q_l + alpha*A_p*v - q_b) dt
        // (Trapezoids in t for the flows; the compliance by Simpson's rule in
        // s = ln(p + p_atm), in which the air's share, steep at low pressure, is smooth.)
        let v_dead_a = f.dead_volume_a + f.line_volume;
        let compressed = |v: f64, p_from: f64, p_to: f64| {
            let (s0, s1) = ((p_from + 101_325.0).ln(), (p_to + 101_325.0).ln());
            let m = 8;
            let h = (s1 - s0) / m as f64;
            let g = |k: usize| {
                let p_abs = (s0 + k as f64 * h).exp();
                p_abs / bulk_modulus(&f, p_abs - 101_325.0)
            };
            let sum: f64 = (0..=m)
                .map(|k| match k {
                    0 => g(k),
                    k if k == m => g(k),
                    k if k % 2 == 1 => 4.0 * g(k),
                    _ => 2.0 * g(k),
                })
                .sum();
            v * sum * h / 3.0
        };
        let leak = |s: &Sample| c_leak * (s.p_a - s.p_b);
        let net_a = |s: &Sample| s.q_valve - leak(s) - area_a * s.velocity;
        let net_b = |s: &Sample| leak(s) + area_b * s.velocity - s.q_b;
        let (mut lhs_a, mut rhs_a, mut lhs_b, mut rhs_b) = (0.0, 0.0, 0.0, 0.0);
        let (mut e_cont_a, mut e_cont_b) = (0.0_f64, 0.0_f64);
        // From the third sample on: without spool the valve opens at t = 0 and chamber A
        // fills in less than a sample interval, which trapezoids cannot follow.
        let gas0 = j.samples()[2].gas_volume;
        for w in j.samples()[2..].windows(2) {
            let (s0, s1) = (&w[0], &w[1]);
            let x = 0.5 * (s0.position + s1.position);
            lhs_a += compressed(v_dead_a + area_a * x, s0.p_a, s1.p_a);
            rhs_a += 0.5 * dt * (net_a(s0) + net_a(s1));
            lhs_b += compressed(f.dead_volume_b + area_b * (stroke - x), s0.p_b, s1.p_b);
            rhs_b += 0.5 * dt * (net_b(s0) + net_b(s1));
            e_cont_a = e_cont_a.max((lhs_a - rhs_a - (s1.gas_volume - gas0)).abs());
            e_cont_b = e_cont_b.max((lhs_b - rhs_b).abs());
        }
        // Relative to the volume swept at separation (the compressed volumes are 5.9e-4 ..
        // 1.9e-3 (A) and 6.6e-3 .. 1.2e-2 (B) of it).
        let swept = area_a * j.hops[0].takeoff_extension;
        let (e_cont_a, e_cont_b) = (e_cont_a / swept, e_cont_b / swept);
        println!(
            "{name}: force {e_force:.1e}, acceleration {e_accel:.1e}, q_v {e_qv:.1e}, \
             q_b {e_qb:.1e}, adiabat {e_gas:.1e}, continuity A {e_cont_a:.1e} B {e_cont_b:.1e} \
             (compressed A {:.1e} B {:.1e})",
            lhs_a / swept,
            lhs_b / swept
        );
        for (w, e) in worst
            .iter_mut()
            .zip([e_force, e_accel, e_qv, e_qb, e_gas, e_cont_a, e_cont_b])
        {
            *w = w.max(e);
        }
        // The spool opens from 0; without it the valve is open from t = 0.
        let u0 = j.samples()[0].valve_opening;
        assert_eq!(u0, if f.spool.enabled { 0.0 } else { 1.0 }, "{name}");
    }
    // Measured: force, acceleration and flows to 2.2e-16 of their scale, the adiabat to
    // 4.4e-16 (the model evaluates the same equations); continuity to 1.8e-6 (A) and
    // 7.5e-8 (B) of the swept volume; q_a = q_v + q_c exactly, no flow above the limit.
    for (name, w, bound) in [
        ("eq. 13, force (of the stall force)", worst[0], 2e-15),
        ("eq. 14, acceleration (of stall/m)", worst[1], 2e-15),
        ("valve edge P->A (of q_n)", worst[2], 2e-15),
        ("valve edge B->T (of q_n)", worst[3], 2e-15),
        ("gas on its adiabat (relative)", worst[4], 4e-15),
        (
            "continuity of chamber A (of the swept volume)",
            worst[5],
            1e-5,
        ),
        (
            "continuity of chamber B (of the swept volume)",
            worst[6],
            5e-7,
        ),
        ("q_a = q_valve + q_accumulator (of q_n)", worst[7], 2e-15),
        ("valve flow above its limit (of q_n)", worst[8], 2e-15),
    ] {
        within(&format!("compressible trace: {name}"), w, bound);
    }
    plausible("gas volume, largest (of V0)", worst[9], 0.0, 1.0 + 1e-9);
}

#[test]
fn robust_across_sizes_precharges_and_masses() {
    // Every effect on, with more air and a strong throttle and leak than the defaults.
    let mut f = all_effects();
    f.compressibility.air_fraction = 0.01;
    f.accumulator_throttle.rated_flow = 1e-5;
    f.leakage.coefficient = 1e-11;
    let mut residual: f64 = 0.0;
    for vol in [1e-6, 40e-6, 200e-6] {
        for p0 in [2e5, 92.3e5, 209e5] {
            for mass in [20.0, 500.0] {
                let mut p = paper().with_accumulator(vol, p0);
                p.load.mass = mass;
                p.fidelity = f;
                let s = run(&p, 1e-8);
                let e = &s.energy;
                residual = residual.max((e.residual / e.supply).abs());
                assert!(s.steps < 10_000, "{} steps", s.steps);
                assert!(s.hops[0].takeoff_extension <= 0.1 && s.hops[0].takeoff_velocity > 0.0);
                assert!(s.hops[0].kinetic_energy < e.supply);
            }
        }
    }
    // Measured: |residual| <= 2.2e-9 of the supply, <= 1791 steps.
    within(
        "energy residual, worst of 18 (of the supply)",
        residual,
        2e-8,
    );
}

#[test]
fn optimal_precharge_barely_moves_with_compressibility_and_spool() {
    use hopper_actuator::scenario::optimize::{optimal_precharge, OptimizeOptions};
    let mut f = FidelityParams::compressible();
    f.spool.enabled = true;
    let o = optimal_precharge(&with(f), 40e-6, &opts(1e-7), &OptimizeOptions::default()).unwrap();
    println!(
        "compressible + spool: optimum {:.2} bar, {:.2} J, amplification {:.4}",
        o.optimal_precharge / 1e5,
        o.kinetic_energy,
        o.work_amplification
    );
    // Against the paper model's optimum (92.39 bar, amplification 1.6869): measured
    // 0.81 bar lower and 0.013 lower.
    let paper_p0 = golden::value("optimize.volume_40ml.optimal_precharge");
    let paper_wa = golden::value("optimize.volume_40ml.work_amplification");
    close_over(
        "optimum against the paper model's (bar)",
        o.optimal_precharge,
        paper_p0,
        1e5,
        1.5,
    );
    close_over(
        "amplification at the optimum against the paper model's",
        o.work_amplification,
        paper_wa,
        1.0,
        0.025,
    );
    // The code's own optimum at this fidelity, pinned.
    golden::assert_near(
        o.optimal_precharge,
        "optimize.compressible_spool_40ml.optimal_precharge",
    );
    golden::assert_near(
        o.kinetic_energy,
        "optimize.compressible_spool_40ml.kinetic_energy",
    );
    golden::assert_near(
        o.work_amplification,
        "optimize.compressible_spool_40ml.work_amplification",
    );
}

/// MODE_TARGET_VELOCITY with compressible oil and spool dynamics: closing the valve no
/// longer stops the load at once, so the controller shoots for the cutoff velocity.
#[test]
fn target_velocity_with_compressibility_and_spool() {
    use hopper_actuator::params::table::Settings;
    use hopper_actuator::scenario::actuator::{Actuator, JumpRequest, SimulatedActuator};
    let mut s = Settings::default();
    s.actuator.fidelity = FidelityParams::compressible();
    s.actuator.fidelity.spool.enabled = true;
    let act = SimulatedActuator::default();
    let max = act
        .jump(&s, &JumpRequest::new(0, 0.0, 1, false, 1000.0).unwrap())
        .unwrap()
        .hops[0]
        .takeoff_velocity;
    let (mut dv, mut residual): (f64, f64) = (0.0, 0.0);
    for k in [2, 5, 8, 10] {
        let target = max * k as f64 / 10.0 * 0.999;
        let run = act
            .jump(&s, &JumpRequest::new(1, target, 1, false, 1000.0).unwrap())
            .unwrap();
        let h = &run.hops[0];
        dv = dv.max(rel_err(h.takeoff_velocity, target));
        residual = residual.max((run.energy.residual / h.supply_energy).abs());
    }
    // Measured: 3.8e-5 relative at the largest target, 2.5e-5 at half of it, 7e-7 at the
    // others (the README promises 1e-4); residual <= 1.3e-8 of the supply.
    within("target velocity, worst of 4 (relative)", dv, 2e-4);
    within(
        "target velocity: energy residual, worst of 4 (of the supply)",
        residual,
        1e-7,
    );
    let err = act
        .jump(
            &s,
            &JumpRequest::new(1, max * 1.1, 1, false, 1000.0).unwrap(),
        )
        .unwrap_err();
    assert!(err.to_string().contains("reachable maximum"), "{err}");
    // Heights and hops run at this fidelity too (tests/hop_fidelity.rs checks them).
    s.leg.orientation = hopper_actuator::params::leg::Orientation::Vertical;
    let run = act
        .jump(&s, &JumpRequest::new(2, 0.02, 3, false, 1000.0).unwrap())
        .unwrap();
    assert_eq!(run.hops.len(), 3);
    // Measured: within 2.2e-6 m of the target (the README promises 0.02 mm).
    let worst = run
        .hops
        .iter()
        .map(|h| (h.apex_height - 0.02).abs())
        .fold(0.0, f64::max);
    within("20 mm target height, worst of 3 hops (m)", worst, 2e-5);
}
