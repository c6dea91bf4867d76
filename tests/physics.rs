//! The physics core against the paper's numbers and against physics.

use hopper_actuator::model::valve::ServoValve;
use hopper_actuator::params::actuator::ActuatorParams;
use hopper_actuator::scenario::jump::{simulate, simulate_with_baseline};
use hopper_actuator::scenario::optimize::{optimal_precharge, sweep, OptimizeOptions};
use hopper_actuator::sim::options::SimOptions;
use hopper_actuator::sim::outcome::{EndReason, SwitchKind};
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};

mod common;
use common::accuracy::{close, close_over, plausible, within};
use common::golden;

fn paper() -> ActuatorParams {
    ActuatorParams::default()
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

#[test]
fn no_accumulator_matches_paper() {
    let s = simulate(&paper().without_accumulator(), &SimOptions::default()).unwrap();
    // Agreement with the paper (Sec. III-B), not our accuracy (the closed-form test below
    // is that): 0.887 m/s to its last digit (+-0.0005; we are 1.9e-4 away). Its 78.7 J is
    // 0.5*m*0.887^2, so it carries the velocity's rounding twice: +-1.1e-3 relative (we
    // are 7.3e-4 away). The bounds are the paper's rounding, not 10x our distance.
    close_over(
        "takeoff velocity against the paper's 0.887 m/s (m/s; its last digit)",
        s.hops[0].takeoff_velocity,
        0.887,
        1.0,
        0.0005,
    );
    close(
        "kinetic energy against the paper's 78.7 J (its velocity's rounding, twice)",
        s.hops[0].kinetic_energy,
        78.7,
        2.0 * 0.0005 / 0.887,
    );
    assert_eq!(s.hops[0].takeoff_reason, EndReason::StrokeEnd);
    close(
        "takeoff extension at the stroke end",
        s.hops[0].takeoff_extension,
        0.1,
        2e-15,
    );
    for (x, q) in [
        (s.hops[0].takeoff_velocity, "takeoff_velocity"),
        (s.hops[0].kinetic_energy, "kinetic_energy"),
        (s.hops[0].takeoff_time, "separation_time"),
        (s.energy.supply, "supply_energy"),
    ] {
        golden::assert_near(x, &format!("paper.no_accumulator.{q}"));
    }
}

#[test]
fn optimal_accumulator_matches_paper() {
    let r = simulate_with_baseline(&paper(), &SimOptions::default()).unwrap();
    let s = &r;
    // Agreement with the paper, not our accuracy: its "about 1.66" (co-simulation
    // 130.9 J / 78.7 J = 1.663) against our 1.6869 from eq. 1-14. The numbers themselves are
    // checked against the scipy solution in tests/reference/ (to 1e-9) and pinned in
    // tests/golden.json.
    close_over(
        "work amplification against the paper's about 1.66",
        r.work_amplification(0),
        1.66,
        1.0,
        0.03,
    );
    // Separation before the stroke end, once the accumulator is empty.
    assert_eq!(s.hops[0].takeoff_reason, EndReason::Separation);
    assert!(s.hops[0].takeoff_extension < 0.1);
    let empty = s.accumulator_empty_time().expect("accumulator empties");
    // The accumulator empties and the load separates at the same located event.
    assert_eq!(empty, s.hops[0].takeoff_time);
    let kinds: Vec<SwitchKind> = s.events.iter().map(|e| e.kind).collect();
    assert_eq!(
        kinds,
        vec![SwitchKind::AccumulatorEmpty, SwitchKind::Separation]
    );
    for (x, q) in [
        (s.hops[0].takeoff_velocity, "takeoff_velocity"),
        (s.hops[0].kinetic_energy, "kinetic_energy"),
        (s.hops[0].takeoff_time, "separation_time"),
        (s.hops[0].takeoff_extension, "separation_position"),
        (s.energy.supply, "supply_energy"),
        (s.hops[0].peak_gas_pressure, "peak_gas_pressure"),
        (r.work_amplification(0), "work_amplification"),
    ] {
        golden::assert_near(x, &format!("paper.accumulator_40ml.{q}"));
    }
    // It separates because the valve alone cannot feed chamber A at that speed:
    // A_p*v > q_n, so chamber A would cavitate.
    let a_p = std::f64::consts::PI / 4.0 * 0.025f64.powi(2);
    plausible(
        "A_p*v at separation over the valve's q_n (above 1)",
        a_p * s.hops[0].takeoff_velocity / 5e-4,
        1.0,
        f64::INFINITY,
    );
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
    // Agreement with the paper's 92.3 bar: we find 92.39 bar (the optimiser's bracket is
    // 0.01 bar; the paper gives one decimal). The curve is flat there (1 bar either side
    // costs ~0.02 J), so 0.1 bar is a fair reading of "the same optimum".
    close_over(
        "optimal precharge against the paper's 92.3 bar (bar)",
        o.optimal_precharge,
        92.3e5,
        1e5,
        0.15,
    );
    // The optimiser's jump is the plain jump at its precharge.
    let at = simulate_with_baseline(
        &paper().with_accumulator(40e-6, o.optimal_precharge),
        &SimOptions::default(),
    )
    .unwrap();
    assert_eq!(at.hops[0].kinetic_energy, o.kinetic_energy);
    assert_eq!(at.work_amplification(0), o.work_amplification);
    // It is a maximum: 1 bar either side gives less.
    for dp in [-1e5, 1e5] {
        let e = simulate(
            &paper().with_accumulator(40e-6, o.optimal_precharge + dp),
            &SimOptions::default(),
        )
        .unwrap()
        .hops[0]
            .kinetic_energy;
        assert!(e < o.kinetic_energy);
    }
}

#[test]
fn fig3_trends() {
    // The volumes as `--volume 80mL` reads them (80*1e-6 is not the literal 80e-6): the
    // optimum moves by 5e-15 for a volume one ulp away.
    let vols = [10.0, 20.0, 40.0, 80.0].map(|ml: f64| ml * 1e-6);
    let mut last_p = 0.0;
    let mut last_amp = 1.0;
    let mut gains = vec![];
    let mut optima = vec![];
    for &v in &vols {
        let o = optimal_precharge(
            &paper(),
            v,
            &SimOptions::default(),
            &OptimizeOptions::default(),
        )
        .unwrap();
        // Plausibility (wide on purpose): an interior optimum, well inside (1 bar, supply).
        assert!(o.optimal_precharge > 20e5 && o.optimal_precharge < 190e5);
        optima.push(o.optimal_precharge);
        let case = format!("optimize.volume_{}ml", (v * 1e6).round());
        golden::assert_near(o.optimal_precharge, &format!("{case}.optimal_precharge"));
        golden::assert_near(o.work_amplification, &format!("{case}.work_amplification"));
        golden::assert_near(o.kinetic_energy, &format!("{case}.kinetic_energy"));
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
    // Grid points are the jumps at their own (volume, precharge): a wrong mapping from the
    // grid index to the settings would show here.
    for k in [0, 50, 191 + 77, grid.len() - 1] {
        let p = grid[k];
        assert_eq!(p.volume, vols[k / pres.len()]);
        assert_eq!(p.precharge, pres[k % pres.len()]);
        let single = simulate(
            &paper().with_accumulator(p.volume, p.precharge),
            &SimOptions::default(),
        )
        .unwrap();
        assert_eq!(single.hops[0].kinetic_energy, p.kinetic_energy);
    }
    // Each row's best grid point is within one grid step (1 bar) of the optimiser's optimum.
    let mut worst: f64 = 0.0;
    for (&v, opt) in vols.iter().zip(&optima) {
        let best = grid
            .iter()
            .filter(|p| p.volume == v)
            .max_by(|a, b| a.kinetic_energy.total_cmp(&b.kinetic_energy))
            .unwrap();
        worst = worst.max((best.precharge - opt).abs() / 1e5);
    }
    within(
        "best grid point against the optimiser's optimum (grid steps of 1 bar)",
        worst,
        1.0,
    );
}

#[test]
fn fig4_valve_limit() {
    let opts = SimOptions::default().with_rate(10_000.0);
    let valve = ServoValve::from(&paper().valve);
    let p_s = paper().supply_pressure;
    // Without accumulator: chamber-A flow lies on the valve's limit curve. An invariant,
    // true by construction (p_a is obtained by inverting the valve law, so it holds for
    // any velocity); the closed-form test below checks the motion itself.
    let none = simulate(&paper().without_accumulator(), &opts).unwrap();
    let worst = none
        .samples()
        .iter()
        .map(|s| {
            let limit = valve.limit_flow(p_s, s.p_a);
            (s.q_a - limit).abs() / (5e-4 + limit)
        })
        .fold(0.0, f64::max);
    within(
        "chamber-A flow on the valve's limit curve, no accumulator (of q_n + limit)",
        worst,
        5e-14,
    );
    // With the accumulator it exceeds the limit for the last ~60 % of the push (the
    // README's figure): from the time the gas starts giving oil back to the separation.
    let with = simulate(&paper(), &opts).unwrap();
    let beyond = with
        .samples()
        .iter()
        .filter(|s| s.q_a > valve.limit_flow(p_s, s.p_a) * 1.01)
        .count();
    let fraction = beyond as f64 / with.samples().len() as f64;
    // 0.5771 at 10 kHz: the README says 58 %.
    assert!(
        (0.572..0.582).contains(&fraction),
        "{fraction} of the samples beyond the limit"
    );
    // Before that, the gas takes oil (q_c < 0) and chamber A gets less than the valve's
    // limit; the limit is crossed once, where the accumulator turns from taking to giving.
    let first = with
        .samples()
        .iter()
        .position(|s| s.q_a > valve.limit_flow(p_s, s.p_a))
        .unwrap();
    let shortfall = with.samples()[first..]
        .iter()
        .map(|s| 1.0 - s.q_a / valve.limit_flow(p_s, s.p_a))
        .fold(0.0, f64::max);
    within(
        "chamber-A flow below the limit after the crossing (relative)",
        shortfall,
        2e-15,
    );
    assert!(with.samples()[..first]
        .iter()
        .all(|s| s.q_accumulator <= 0.0));
}

#[test]
fn energy_balance_closes() {
    let (mut residual, mut negative): (f64, f64) = (0.0, 0.0);
    for p in [
        paper(),
        paper().without_accumulator(),
        paper().with_accumulator(10e-6, 50e5),
        paper().with_accumulator(80e-6, 150e5),
        paper().with_accumulator(40e-6, 15e5),
    ] {
        let s = simulate(&p, &SimOptions::default()).unwrap();
        let e = &s.energy;
        residual = residual.max((e.residual / e.supply).abs());
        // Every term is a loss or a store, so none is negative.
        for x in [e.throttling, e.friction, e.gas_stored, e.kinetic, e.tank] {
            negative = negative.max(-x / e.supply);
        }
    }
    // Worst of these five: 1.7e-11 of the supply work; no term below 0.
    within(
        "energy residual, worst of five (of the supply)",
        residual,
        2e-10,
    );
    within(
        "most negative loss or store term (of the supply)",
        negative,
        2e-15,
    );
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
    };
    let reference = run(1e-13);
    let mut errs = vec![];
    for rtol in [1e-5, 1e-7, 1e-9, 1e-11] {
        let s = run(rtol);
        errs.push((
            (s.hops[0].takeoff_velocity - reference.hops[0].takeoff_velocity).abs(),
            (s.hops[0].takeoff_time - reference.hops[0].takeoff_time).abs(),
        ));
    }
    for w in errs.windows(2) {
        assert!(w[1].0 <= w[0].0 && w[1].1 <= w[0].1, "{errs:?}");
    }
    // At the default tolerance the event time is good to 1e-9 s.
    let d = run(1e-10);
    // Measured: 2.6e-12 s at the default rtol 1e-10; 6.3e-12 m/s at rtol 1e-11.
    close_over(
        "takeoff time at the default rtol against rtol 1e-13 (s)",
        d.hops[0].takeoff_time,
        reference.hops[0].takeoff_time,
        1.0,
        3e-11,
    );
    within(
        "takeoff velocity at rtol 1e-11 against rtol 1e-13 (m/s)",
        errs[3].0,
        2e-11,
    );
}

#[test]
fn precharge_at_or_above_supply_is_no_accumulator() {
    let base = simulate(&paper().without_accumulator(), &SimOptions::default()).unwrap();
    let (mut d_ke, mut residual): (f64, f64) = (0.0, 0.0);
    for p0 in [210e5, 250e5, 210e5 * (1.0 - 1e-9)] {
        let s = simulate(&paper().with_accumulator(40e-6, p0), &SimOptions::default()).unwrap();
        d_ke = d_ke.max(rel(s.hops[0].kinetic_energy, base.hops[0].kinetic_energy));
        assert_eq!(s.hops[0].takeoff_reason, EndReason::StrokeEnd);
        residual = residual.max((s.energy.residual / s.energy.supply).abs());
    }
    // 4.2e-12: the idle accumulator changes only the step sequence (its volume enters
    // the absolute tolerances); residual 7.1e-13 of the supply.
    within(
        "kinetic energy with an idle accumulator against none (relative)",
        d_ke,
        4e-11,
    );
    within(
        "energy residual, idle accumulator (of the supply)",
        residual,
        7e-12,
    );
}

#[test]
fn tiny_volume_tends_to_no_accumulator() {
    let base = simulate(&paper().without_accumulator(), &SimOptions::default())
        .unwrap()
        .hops[0]
        .kinetic_energy;
    let mut last = f64::INFINITY;
    let mut diffs = vec![];
    for v in [1e-6, 1e-7, 1e-8, 1e-9] {
        let e = simulate(&paper().with_accumulator(v, 92.3e5), &SimOptions::default())
            .unwrap()
            .hops[0]
            .kinetic_energy;
        let d = (e - base).abs();
        assert!(
            d < last,
            "difference must shrink with volume: {d} at {v} m^3"
        );
        last = d;
        diffs.push(d);
    }
    // First order in V0 once the accumulator is small: each tenth of the volume leaves a
    // tenth of the difference (measured ratios 0.098 and 0.110), and at 1 nL it is
    // 7.8e-10 of the energy.
    for w in diffs[1..].windows(2) {
        assert!((0.08..0.13).contains(&(w[1] / w[0])), "{diffs:?}");
    }
    within(
        "kinetic energy at 1 nL against no accumulator (relative)",
        last / base,
        8e-9,
    );
}

#[test]
fn trace_is_uniform_and_consistent() {
    let rate = 5000.0;
    let j = simulate(&paper(), &SimOptions::default().with_rate(rate)).unwrap();
    let n_expected = (j.hops[0].takeoff_time * rate).floor() as usize + 1;
    assert_eq!(j.samples().len(), n_expected);
    // The paper's equations written out here, apart from the model code: a sample whose
    // fields disagree with them shows a wrong component (area, alpha, orifice law, gas law).
    let a_p = std::f64::consts::PI / 4.0 * 0.025f64.powi(2);
    let alpha = (0.025f64.powi(2) - 0.016f64.powi(2)) / 0.025f64.powi(2);
    let (q_n, p_n, p_s, m, b) = (30e-3 / 60.0, 210e5, 210e5, 200.0, 1000.0);
    let (v0, p0, n) = (40e-6, 92.3e5, 1.4);
    let mut worst = [0.0f64; 7];
    let (mut grid, mut wiring, mut p_a_max, mut p_a_min, mut gas_max) =
        (0.0f64, 0.0f64, 0.0f64, f64::INFINITY, 0.0f64);
    for (k, s) in j.samples().iter().enumerate() {
        grid = grid.max((s.time - k as f64 / rate).abs() * rate);
        p_a_max = p_a_max.max(s.p_a - s.p_supply);
        p_a_min = p_a_min.min(s.p_a);
        // Invariants that hold by construction of the model (eq. 7; chamber A is the gas
        // while the accumulator holds oil): kept to guard the sample's wiring.
        wiring = wiring.max((s.q_a - (s.q_valve + s.q_accumulator)).abs() / q_n);
        if s.accumulator_holding {
            assert_eq!(s.p_gas, s.p_a);
        }
        gas_max = gas_max.max(s.gas_volume / 40e-6);
        let v = s.velocity;
        let errs = [
            // eq. 8 and 6
            (s.q_a - a_p * v).abs() / q_n,
            (s.q_b - alpha * a_p * v).abs() / q_n,
            // eq. 4 (the valve's edge P->A) and eq. 5 (B->T), fully open
            (s.q_valve - q_n * ((p_s - s.p_a) / p_n).sqrt()).abs() / q_n,
            (s.p_b - (s.q_b / q_n).powi(2) * p_n).abs() / p_s,
            // eq. 13 and 14
            (s.force - (s.p_a * a_p - s.p_b * alpha * a_p)).abs() / (p_s * a_p),
            (s.acceleration - (s.force - b * v) / m).abs() / (p_s * a_p / m),
            // eq. 9: the gas on its adiabat
            (s.p_gas - p0 * (v0 / s.gas_volume).powf(n)).abs() / p_s,
        ];
        for (w, e) in worst.iter_mut().zip(errs) {
            *w = w.max(e);
        }
    }
    // Measured 6.9e-14 of an interval; q_a = q_v + q_c to 5.4e-17 of q_n.
    within("sample times on the grid (sample intervals)", grid, 7e-13);
    plausible(
        "p_a above the supply, highest (Pa)",
        p_a_max,
        f64::NEG_INFINITY,
        1e-6,
    );
    plausible("p_a, lowest (Pa)", p_a_min, 0.0, f64::INFINITY);
    within("q_a = q_valve + q_accumulator (of q_n)", wiring, 2e-15);
    plausible("gas volume, largest (of V0)", gas_max, 0.0, 1.0 + 1e-12);
    // Measured: 0 for q_a, q_b and p_b; 2.2e-16, 8.8e-17 and 6.9e-17 for the valve edge,
    // the force and the acceleration; 8.0e-16 for the adiabat: rounding only.
    let names = [
        ("eq. 8, q_a (of q_n)", 2e-15),
        ("eq. 6, q_b (of q_n)", 2e-15),
        ("eq. 4, valve edge P->A (of q_n)", 2e-15),
        ("eq. 5, p_b (of p_s)", 2e-15),
        ("eq. 13, force (of p_s*A_p)", 2e-15),
        ("eq. 14, acceleration (of p_s*A_p/m)", 2e-15),
        ("eq. 9, gas on its adiabat (of p_s)", 8e-15),
    ];
    for ((name, bound), w) in names.iter().zip(worst) {
        within(name, w, *bound);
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

/// Across volumes, precharges and masses (64 cases drawn by proptest, from a fixed seed so
/// that the worst case, which the bounds are set from, is the same in every run): the
/// energy balance closes, the stroke bounds the travel, the gas never exceeds supply
/// pressure, and the load never gets more energy than the supply delivered.
#[test]
fn balance_and_bounds() {
    let mut runner = TestRunner::new_with_rng(
        Config::with_cases(64),
        TestRng::deterministic_rng(RngAlgorithm::ChaCha),
    );
    // (residual, extension over the stroke, peak gas pressure over the supply, kinetic
    // over supply energy): the worst of the cases.
    let worst = std::cell::Cell::new([0.0f64; 4]);
    runner
        .run(
            &(1.0f64..200.0, 2.0f64..209.0, 20.0f64..500.0),
            |(vol_ml, p0_bar, mass)| {
                let mut p = paper().with_accumulator(vol_ml * 1e-6, p0_bar * 1e5);
                p.load.mass = mass;
                let s = simulate(&p, &SimOptions::default()).unwrap();
                proptest::prop_assert!(s.hops[0].takeoff_velocity > 0.0);
                let w = worst.get();
                worst.set([
                    w[0].max((s.energy.residual / s.energy.supply).abs()),
                    w[1].max(s.hops[0].takeoff_extension / 0.1),
                    w[2].max(s.hops[0].peak_gas_pressure / p.supply_pressure),
                    w[3].max(s.hops[0].kinetic_energy / s.energy.supply),
                ]);
                Ok(())
            },
        )
        .unwrap();
    let [residual, extension, gas, kinetic] = worst.get();
    // Worst over the 64 cases: 3.5e-10.
    within(
        "energy residual, worst of 64 cases (of the supply)",
        residual,
        5e-9,
    );
    plausible(
        "takeoff extension, largest (of the stroke)",
        extension,
        0.0,
        1.0 + 1e-11,
    );
    plausible(
        "peak gas pressure, largest (of the supply)",
        gas,
        0.0,
        1.0 + 1e-9,
    );
    // Kinetic energy cannot exceed what the supply delivered.
    plausible("kinetic over supply energy, largest", kinetic, 0.0, 1.0);
}

#[test]
fn peaks_do_not_depend_on_sampling() {
    // Several tolerances, so several step sequences: a peak close to a step's end must be
    // found whatever steps the integrator happens to take.
    let mut excess = [0.0f64; 3];
    for rtol in [1e-6, 1e-7, 1e-8, 1e-9, 1e-10] {
        let opts = SimOptions {
            rtol,
            ..SimOptions::default()
        };
        let plain = simulate(&paper(), &opts).unwrap();
        for rate in [100.0, 1000.0, 100_000.0] {
            let traced = simulate(&paper(), &opts.with_rate(rate)).unwrap();
            let s = &traced;
            assert_eq!(s.hops[0].peak_power, plain.hops[0].peak_power);
            assert_eq!(
                s.hops[0].peak_chamber_a_pressure,
                plain.hops[0].peak_chamber_a_pressure
            );
            assert_eq!(
                s.hops[0].peak_chamber_b_pressure,
                plain.hops[0].peak_chamber_b_pressure
            );
            // And the sampled trace never exceeds them: the samples and the peak search
            // read the same dense output (measured: no sample above its peak).
            for x in &traced.samples() {
                let h = &s.hops[0];
                for (w, (a, peak)) in excess.iter_mut().zip([
                    (x.power, h.peak_power),
                    (x.p_a, h.peak_chamber_a_pressure),
                    (x.p_b, h.peak_chamber_b_pressure),
                ]) {
                    *w = w.max(a / peak - 1.0);
                }
            }
        }
    }
    for (name, w) in [
        "sampled power above the peak (relative)",
        "sampled p_a above its peak (relative)",
        "sampled p_b above its peak (relative)",
    ]
    .iter()
    .zip(excess)
    {
        within(name, w, 2e-15);
    }
}

/// The no-accumulator jump in closed form, from the paper's equations alone. With the
/// valve fully open and no accumulator, eq. 4-6, 8 and 13 give the force as a function of
/// the velocity only: p_a = p_s - (A_p*v/q_n)^2*p_n, p_b = p_t + (alpha*A_p*v/q_n)^2*p_n, so
///   F(v) = c - k*v^2,  c = A_p*(p_s - alpha*p_t),  k = p_n*A_p^3*(1 + alpha^3)/q_n^2,
/// and eq. 14 is the Riccati equation m*dv/dt = c - B*v - k*v^2 = -k*(v - v1)*(v - v2),
/// with roots v1 > 0 > v2. Then w = (v - v1)/(v - v2) = (v1/v2)*exp(-lambda*t),
/// lambda = k*(v1 - v2)/m, and x(t) = v1*t + (m/k)*ln((1 - w)/(1 - v1/v2)). The stroke end
/// T solves x(T) = L (Newton). Energies: supply p_s*A_p*L and tank p_t*alpha*A_p*L exactly
/// (all of q_a comes from the supply, all of q_b goes to the tank), friction B*int v^2 dt
/// and valve throttling k*int v^3 dt (Gauss-Legendre on the closed-form v).
struct ClosedForm {
    v1: f64,
    v2: f64,
    lambda: f64,
    m: f64,
    k: f64,
}

impl ClosedForm {
    fn new(p: &ActuatorParams) -> Self {
        let d2 = p.cylinder.piston_diameter.powi(2);
        let a_p = std::f64::consts::PI / 4.0 * d2;
        let alpha = (d2 - p.cylinder.rod_diameter.powi(2)) / d2;
        let (q_n, p_n) = (p.valve.rated_flow, p.valve.rated_pressure_drop);
        let c = a_p * (p.supply_pressure - alpha * p.tank_pressure);
        let k = p_n * a_p.powi(3) * (1.0 + alpha.powi(3)) / (q_n * q_n);
        let b = p.load.viscous_friction;
        let disc = (b * b + 4.0 * k * c).sqrt();
        let (v1, v2) = ((-b + disc) / (2.0 * k), (-b - disc) / (2.0 * k));
        let m = p.load.mass;
        ClosedForm {
            v1,
            v2,
            lambda: k * (v1 - v2) / m,
            m,
            k,
        }
    }
    fn w(&self, t: f64) -> f64 {
        self.v1 / self.v2 * (-self.lambda * t).exp()
    }
    fn v(&self, t: f64) -> f64 {
        let w = self.w(t);
        (self.v1 - self.v2 * w) / (1.0 - w)
    }
    fn x(&self, t: f64) -> f64 {
        self.v1 * t + self.m / self.k * ((1.0 - self.w(t)) / (1.0 - self.v1 / self.v2)).ln()
    }
    /// x(T) = L by Newton's method (x is increasing and convex).
    fn stroke_end_time(&self, stroke: f64) -> f64 {
        let mut t = stroke / self.v1;
        for _ in 0..100 {
            let dt = (self.x(t) - stroke) / self.v(t);
            t -= dt;
            if dt.abs() < 1e-17 {
                break;
            }
        }
        t
    }
    /// integral of v^n over [0, T]: 5-point Gauss-Legendre on 400 panels.
    fn integral_of_v_pow(&self, n: i32, t_end: f64) -> f64 {
        let nodes = [
            (0.0, 128.0 / 225.0),
            (-0.538_469_310_105_683_1, 0.478_628_670_499_366_5),
            (0.538_469_310_105_683_1, 0.478_628_670_499_366_5),
            (-0.906_179_845_938_664, 0.236_926_885_056_189_1),
            (0.906_179_845_938_664, 0.236_926_885_056_189_1),
        ];
        let panels = 400;
        let h = t_end / panels as f64;
        let mut s = 0.0;
        for i in 0..panels {
            let mid = (i as f64 + 0.5) * h;
            for (xi, wi) in nodes {
                s += wi * 0.5 * h * self.v(mid + 0.5 * h * xi).powi(n);
            }
        }
        s
    }
}

#[test]
fn no_accumulator_jump_equals_its_closed_form() {
    let mut cases = vec![paper().without_accumulator()];
    for (mass, supply, friction, tank) in [
        (100.0, 210e5, 1000.0, 0.0),
        (400.0, 210e5, 1000.0, 0.0),
        (200.0, 160e5, 1000.0, 0.0),
        (200.0, 210e5, 3000.0, 0.0),
        (200.0, 210e5, 1000.0, 5e5),
    ] {
        let mut p = paper().without_accumulator();
        p.load.mass = mass;
        p.supply_pressure = supply;
        p.load.viscous_friction = friction;
        p.tank_pressure = tank;
        cases.push(p);
    }
    let mut worst = [0.0f64; 6];
    for p in &cases {
        let cf = ClosedForm::new(p);
        let stroke = p.cylinder.stroke;
        let t_end = cf.stroke_end_time(stroke);
        let v_end = cf.v(t_end);
        let s = simulate(p, &SimOptions::default()).unwrap();
        assert_eq!(s.hops[0].takeoff_reason, EndReason::StrokeEnd);
        let a_p = std::f64::consts::PI / 4.0 * p.cylinder.piston_diameter.powi(2);
        let alpha = 1.0 - (p.cylinder.rod_diameter / p.cylinder.piston_diameter).powi(2);
        let errs = [
            rel(s.hops[0].takeoff_velocity, v_end),
            (s.hops[0].takeoff_time - t_end).abs(),
            rel(s.energy.supply, p.supply_pressure * a_p * stroke),
            (s.energy.tank - p.tank_pressure * alpha * a_p * stroke).abs() / s.energy.supply,
            rel(
                s.energy.friction,
                p.load.viscous_friction * cf.integral_of_v_pow(2, t_end),
            ),
            rel(s.energy.throttling, cf.k * cf.integral_of_v_pow(3, t_end)),
        ];
        for (w, e) in worst.iter_mut().zip(errs) {
            *w = w.max(e);
        }
    }
    // Measured worst over the cases: 9.1e-11, 1.7e-12 s, 6.6e-13, 3.4e-18, 1.5e-11,
    // 3.9e-11 (on DOP853 at its default rtol).
    let bounds = [
        ("takeoff velocity (relative)", 7e-10),
        ("takeoff time (s)", 1.3e-11),
        ("supply energy (relative)", 7e-12),
        ("tank energy (of the supply)", 1e-15),
        ("friction energy (relative)", 1.4e-10),
        ("throttling energy (relative)", 1.7e-10),
    ];
    for ((name, b), w) in bounds.iter().zip(worst) {
        within(&format!("closed form: {name}"), w, *b);
    }
}

#[test]
fn peak_oil_volume_is_the_gas_compressed_to_its_peak_pressure() {
    // The accumulator holds the most oil when its gas is most compressed: on the adiabat
    // (eq. 9) that is V0 - V0*(P0/P_peak)^(1/n), from the two peaks found independently.
    let (mut from_peak, mut above, mut below) = (0.0f64, 0.0f64, 0.0f64);
    for (vol, p0, n) in [
        (40e-6, 92.3e5, 1.4),
        (10e-6, 50e5, 1.4),
        (80e-6, 120e5, 1.0),
    ] {
        let mut p = paper().with_accumulator(vol, p0);
        p.accumulator.polytropic_index = n;
        let j = simulate(&p, &SimOptions::default().with_rate(100_000.0)).unwrap();
        let s = &j;
        let from_pressure = vol - vol * (p0 / s.hops[0].peak_gas_pressure).powf(1.0 / n);
        from_peak = from_peak.max((s.peak_oil_volume - from_pressure).abs() / vol);
        let traced = j
            .samples()
            .iter()
            .map(|x| vol - x.gas_volume)
            .fold(0.0, f64::max);
        above = above.max(traced / s.peak_oil_volume - 1.0);
        below = below.max(1.0 - traced / s.peak_oil_volume);
    }
    // Rounding only: the oil is V0 - V_gas, so its error is a few ulp of V0, not of itself
    // (measured 4.2e-16 of V0 at most).
    within(
        "peak oil volume against the gas at its peak pressure (of V0)",
        from_peak,
        4e-15,
    );
    // And the trace never holds more (measured: never), and at 100 kHz comes within 2e-8
    // of it.
    within("traced oil volume above the peak (relative)", above, 2e-15);
    within(
        "traced oil volume below the peak at 100 kHz (relative)",
        below,
        2e-7,
    );
    // Without accumulator it holds nothing.
    let none = simulate(&paper().without_accumulator(), &SimOptions::default()).unwrap();
    assert_eq!(none.peak_oil_volume, 0.0);
}
