//! The physics core against the paper's numbers and against physics.

use hopper_actuator::jump::{simulate, simulate_with_baseline, EndReason, SimOptions, SwitchKind};
use hopper_actuator::model::ServoValve;
use hopper_actuator::optimize::{optimal_precharge, sweep, OptimizeOptions};
use hopper_actuator::ActuatorParams;
use proptest::prelude::*;

fn paper() -> ActuatorParams {
    ActuatorParams::default()
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

#[test]
fn no_accumulator_matches_paper() {
    let s = simulate(&paper().without_accumulator(), &SimOptions::default())
        .unwrap()
        .summary;
    assert!(
        rel(s.takeoff_velocity, 0.887) < 0.003,
        "v = {}",
        s.takeoff_velocity
    );
    assert!(
        rel(s.kinetic_energy, 78.7) < 0.005,
        "E = {}",
        s.kinetic_energy
    );
    assert_eq!(s.end_reason, EndReason::StrokeEnd);
    assert!((s.separation_position - 0.1).abs() < 1e-12);
}

#[test]
fn optimal_accumulator_matches_paper() {
    let r = simulate_with_baseline(&paper(), &SimOptions::default()).unwrap();
    let s = &r.jump.summary;
    assert!(
        (1.66..=1.70).contains(&r.work_amplification),
        "amplification {}",
        r.work_amplification
    );
    // The independent incompressible solution: 132.7 J, 1.152 m/s.
    assert!(
        (s.kinetic_energy - 132.7).abs() < 0.1,
        "E = {}",
        s.kinetic_energy
    );
    assert!(
        (s.takeoff_velocity - 1.152).abs() < 5e-4,
        "v = {}",
        s.takeoff_velocity
    );
    // Separation before the stroke end, once the accumulator is empty.
    assert_eq!(s.end_reason, EndReason::Separation);
    assert!(s.separation_position < 0.1);
    let empty = s.accumulator_empty_time.expect("accumulator empties");
    assert!((empty - s.separation_time).abs() < 1e-12);
    let kinds: Vec<SwitchKind> = s.events.iter().map(|e| e.kind).collect();
    assert_eq!(
        kinds,
        vec![SwitchKind::AccumulatorEmpty, SwitchKind::Separation]
    );
    // It separates because the valve alone cannot feed chamber A at that speed:
    // A_p*v > q_n, so chamber A would cavitate.
    let a_p = std::f64::consts::PI / 4.0 * 0.025f64.powi(2);
    assert!(a_p * s.takeoff_velocity > 5e-4);
}

#[test]
fn optimal_precharge_for_40ml() {
    let o = optimal_precharge(
        &paper(),
        40e-6,
        &SimOptions::default(),
        &OptimizeOptions::default(),
    )
    .unwrap();
    assert!(
        (o.optimal_precharge - 92.3e5).abs() < 0.5e5,
        "P0* = {} bar",
        o.optimal_precharge / 1e5
    );
    assert!((1.66..=1.70).contains(&o.work_amplification));
    // It is a maximum: 1 bar either side gives less.
    for dp in [-1e5, 1e5] {
        let e = simulate(
            &paper().with_accumulator(40e-6, o.optimal_precharge + dp),
            &SimOptions::default(),
        )
        .unwrap()
        .summary
        .kinetic_energy;
        assert!(e < o.kinetic_energy);
    }
}

#[test]
fn fig3_trends() {
    let vols = [10e-6, 20e-6, 40e-6, 80e-6];
    let mut last_p = 0.0;
    let mut last_amp = 1.0;
    let mut gains = vec![];
    for &v in &vols {
        let o = optimal_precharge(
            &paper(),
            v,
            &SimOptions::default(),
            &OptimizeOptions::default(),
        )
        .unwrap();
        // Interior optimum: well inside (1 bar, supply).
        assert!(o.optimal_precharge > 20e5 && o.optimal_precharge < 190e5);
        assert!(
            o.optimal_precharge > last_p,
            "optimal precharge grows with volume"
        );
        assert!(
            o.work_amplification > last_amp,
            "amplification grows with volume"
        );
        gains.push(o.work_amplification - last_amp);
        last_p = o.optimal_precharge;
        last_amp = o.work_amplification;
    }
    // Saturating: each doubling of volume gains less than the one before.
    assert!(
        gains[1] < gains[0] && gains[2] < gains[1] && gains[3] < gains[2],
        "{gains:?}"
    );
    // The sweep grid agrees with single jumps and peaks in the interior for every volume.
    let pres: Vec<f64> = (10..=200).map(|b| b as f64 * 1e5).collect();
    let grid = sweep(&paper(), &vols, &pres, &SimOptions::default()).unwrap();
    assert_eq!(grid.len(), vols.len() * pres.len());
    for &v in &vols {
        let row: Vec<_> = grid.iter().filter(|p| p.volume == v).collect();
        let (k_best, _) = row
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.kinetic_energy.total_cmp(&b.1.kinetic_energy))
            .unwrap();
        assert!(k_best > 0 && k_best < row.len() - 1);
    }
    let p = grid[50];
    let single = simulate(
        &paper().with_accumulator(p.volume, p.precharge),
        &SimOptions::default(),
    )
    .unwrap();
    assert_eq!(single.summary.kinetic_energy, p.kinetic_energy);
}

#[test]
fn fig4_valve_limit() {
    let opts = SimOptions::default().with_rate(10_000.0);
    let valve = ServoValve::from(&paper().valve);
    let p_s = paper().supply_pressure;
    // Without accumulator: chamber-A flow lies on the valve's limit curve.
    let none = simulate(&paper().without_accumulator(), &opts).unwrap();
    for s in &none.trace {
        let limit = valve.limit_flow(p_s, s.p_a);
        assert!(
            (s.q_a - limit).abs() < 1e-9 * 5e-4 + 1e-9 * limit,
            "t={} q_a={} limit={}",
            s.time,
            s.q_a,
            limit
        );
    }
    // With the accumulator: it exceeds the limit late in the stroke.
    let with = simulate(&paper(), &opts).unwrap();
    let beyond = with
        .trace
        .iter()
        .filter(|s| s.q_a > valve.limit_flow(p_s, s.p_a) * 1.01)
        .count();
    assert!(
        beyond > with.trace.len() / 4,
        "{beyond} of {} samples beyond the limit",
        with.trace.len()
    );
}

#[test]
fn energy_balance_closes() {
    for p in [
        paper(),
        paper().without_accumulator(),
        paper().with_accumulator(10e-6, 50e5),
        paper().with_accumulator(80e-6, 150e5),
        paper().with_accumulator(40e-6, 15e5),
    ] {
        let s = simulate(&p, &SimOptions::default()).unwrap().summary;
        let e = &s.energy;
        assert!(
            e.residual.abs() < 1e-6 * e.supply,
            "residual {} of supply {}",
            e.residual,
            e.supply
        );
        // Every term is a loss or a store, so none is negative.
        for x in [e.throttling, e.friction, e.gas_stored, e.kinetic, e.tank] {
            assert!(x >= -1e-9);
        }
    }
}

#[test]
fn converges_as_tolerance_tightens() {
    let run = |rtol: f64| {
        simulate(
            &paper(),
            &SimOptions {
                rtol,
                ..SimOptions::default()
            },
        )
        .unwrap()
        .summary
    };
    let reference = run(1e-13);
    let mut errs = vec![];
    for rtol in [1e-5, 1e-7, 1e-9, 1e-11] {
        let s = run(rtol);
        errs.push((
            (s.takeoff_velocity - reference.takeoff_velocity).abs(),
            (s.separation_time - reference.separation_time).abs(),
        ));
    }
    for w in errs.windows(2) {
        assert!(w[1].0 <= w[0].0 && w[1].1 <= w[0].1, "{errs:?}");
    }
    // At the default tolerance the event time is good to 1e-9 s.
    let d = run(1e-10);
    assert!((d.separation_time - reference.separation_time).abs() < 1e-9);
    assert!(errs[3].0 < 1e-9);
}

#[test]
fn precharge_at_or_above_supply_is_no_accumulator() {
    let base = simulate(&paper().without_accumulator(), &SimOptions::default())
        .unwrap()
        .summary;
    for p0 in [210e5, 250e5, 210e5 * (1.0 - 1e-9)] {
        let s = simulate(&paper().with_accumulator(40e-6, p0), &SimOptions::default())
            .unwrap()
            .summary;
        assert!(
            rel(s.kinetic_energy, base.kinetic_energy) < 1e-6,
            "P0 = {p0}: {} vs {}",
            s.kinetic_energy,
            base.kinetic_energy
        );
        assert_eq!(s.end_reason, EndReason::StrokeEnd);
        assert!(s.energy.residual.abs() < 1e-6 * s.energy.supply);
    }
}

#[test]
fn tiny_volume_tends_to_no_accumulator() {
    let base = simulate(&paper().without_accumulator(), &SimOptions::default())
        .unwrap()
        .summary
        .kinetic_energy;
    let mut last = f64::INFINITY;
    for v in [1e-6, 1e-7, 1e-8, 1e-9] {
        let e = simulate(&paper().with_accumulator(v, 92.3e5), &SimOptions::default())
            .unwrap()
            .summary
            .kinetic_energy;
        let d = (e - base).abs();
        assert!(
            d < last,
            "difference must shrink with volume: {d} at {v} m^3"
        );
        last = d;
    }
    assert!(last / base < 1e-3);
}

#[test]
fn trace_is_uniform_and_consistent() {
    let rate = 5000.0;
    let j = simulate(&paper(), &SimOptions::default().with_rate(rate)).unwrap();
    let n_expected = (j.summary.separation_time * rate).floor() as usize + 1;
    assert_eq!(j.trace.len(), n_expected);
    for (k, s) in j.trace.iter().enumerate() {
        assert!((s.time - k as f64 / rate).abs() < 1e-12);
        assert!(s.p_a <= s.p_supply + 1e-6 && s.p_a >= 0.0);
        assert!((s.q_a - (s.q_valve + s.q_accumulator)).abs() < 1e-15);
        if s.accumulator_holding {
            assert_eq!(s.p_gas, s.p_a);
        }
        assert!(s.gas_volume <= 40e-6 * (1.0 + 1e-12));
    }
}

#[test]
fn invalid_parameters_are_refused() {
    let mut p = paper();
    p.cylinder.rod_diameter = 0.03;
    assert!(simulate(&p, &SimOptions::default())
        .unwrap_err()
        .to_string()
        .contains("rod_diameter"));
    let mut p = paper();
    p.load.mass = f64::NAN;
    assert!(simulate(&p, &SimOptions::default()).is_err());
    let opts = SimOptions {
        valve_opening: 0.0,
        ..SimOptions::default()
    };
    assert!(simulate(&paper(), &opts).is_err());
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Across volumes, precharges and masses: the energy balance closes, the stroke
    /// bounds the travel, the gas never exceeds supply pressure, and the load never
    /// gets more energy than the supply delivered.
    #[test]
    fn balance_and_bounds(vol_ml in 1.0f64..200.0, p0_bar in 2.0f64..209.0, mass in 20.0f64..500.0) {
        let mut p = paper().with_accumulator(vol_ml * 1e-6, p0_bar * 1e5);
        p.load.mass = mass;
        let s = simulate(&p, &SimOptions::default()).unwrap().summary;
        prop_assert!(s.energy.residual.abs() < 1e-6 * s.energy.supply);
        prop_assert!(s.separation_position <= 0.1 + 1e-12);
        prop_assert!(s.takeoff_velocity > 0.0);
        prop_assert!(s.peak_gas_pressure <= p.supply_pressure * (1.0 + 1e-9));
        // Kinetic energy cannot exceed what the supply delivered.
        prop_assert!(s.kinetic_energy < s.energy.supply);
    }
}

#[test]
fn peaks_do_not_depend_on_sampling() {
    // Several tolerances, so several step sequences: a peak close to a step's end must be
    // found whatever steps the integrator happens to take.
    for rtol in [1e-6, 1e-7, 1e-8, 1e-9, 1e-10] {
        let opts = SimOptions {
            rtol,
            ..SimOptions::default()
        };
        let plain = simulate(&paper(), &opts).unwrap().summary;
        for rate in [100.0, 1000.0, 100_000.0] {
            let traced = simulate(&paper(), &opts.with_rate(rate)).unwrap();
            let s = &traced.summary;
            assert_eq!(s.peak_power, plain.peak_power);
            assert_eq!(s.peak_chamber_a_pressure, plain.peak_chamber_a_pressure);
            assert_eq!(s.peak_chamber_b_pressure, plain.peak_chamber_b_pressure);
            // And the sampled trace never exceeds them by more than the dense output's
            // error.
            for x in &traced.trace {
                let at = format!("rtol {rtol}, {rate} Hz, t = {} s", x.time);
                assert!(x.power <= s.peak_power * (1.0 + 1e-6), "power {at}");
                assert!(
                    x.p_a <= s.peak_chamber_a_pressure * (1.0 + 1e-6),
                    "p_a {at}"
                );
                assert!(
                    x.p_b <= s.peak_chamber_b_pressure * (1.0 + 1e-6),
                    "p_b {at}"
                );
            }
        }
    }
}
