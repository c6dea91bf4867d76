//! The jump controller and the vertical hopping leg.

use hopper_actuator::params::actuator::ActuatorParams;
use hopper_actuator::params::leg::{LegParams, Orientation};
use hopper_actuator::scenario::hop::{check_target, reachable_maximum, simulate_hops};
use hopper_actuator::scenario::jump::simulate;
use hopper_actuator::sim::leg::Target;
use hopper_actuator::sim::options::SimOptions;
use hopper_actuator::sim::outcome::EndReason as TakeoffReason;
use hopper_actuator::sim::outcome::Phase;

mod common;
use common::accuracy::{plausible, rel_err, within};
use common::golden;

fn vertical() -> LegParams {
    LegParams {
        orientation: Orientation::Vertical,
        ..LegParams::default()
    }
}

fn opts() -> SimOptions {
    SimOptions::default()
}

#[test]
fn max_effort_horizontal_is_the_paper_jump() {
    for p in [
        ActuatorParams::default(),
        ActuatorParams::default().without_accumulator(),
    ] {
        let hop = simulate_hops(&p, &LegParams::default(), Target::MaxEffort, 1, &opts()).unwrap();
        let jump = simulate(&p, &opts()).unwrap();
        let h = &hop.hops[0];
        // The same push on the same engine, the same steps: the same bits.
        assert_eq!(h.takeoff_velocity, jump.hops[0].takeoff_velocity);
        assert_eq!(h.takeoff_time, jump.hops[0].takeoff_time);
        assert_eq!(h.supply_energy, jump.energy.supply);
    }
}

#[test]
fn target_velocity_to_the_event_tolerance() {
    let p = ActuatorParams::default();
    let (v_max, _) = reachable_maximum(&p, &LegParams::default(), &opts()).unwrap();
    // The reachable maximum is the paper's jump, bit for bit (the same push).
    let paper_jump = simulate(&p, &opts()).unwrap().hops[0].takeoff_velocity;
    assert_eq!(v_max, paper_jump);
    let mut worst: f64 = 0.0;
    for k in 1..=10 {
        let target = v_max * k as f64 / 10.0;
        let run = simulate_hops(
            &p,
            &LegParams::default(),
            Target::Velocity(target),
            1,
            &opts(),
        )
        .unwrap();
        let h = run.hops[0];
        worst = worst.max(rel_err(h.takeoff_velocity, target));
        if k < 10 {
            // Reached by closing the valve, with the accumulator's help still in.
            assert_eq!(h.takeoff_reason, TakeoffReason::ValveCutoff);
        }
    }
    // The cutoff is an exactly located event: worst 2.3e-13 relative.
    within("target velocity, worst of 10 (relative)", worst, 3e-12);
}

#[test]
fn cutoff_keeps_the_amplification() {
    // A target below the valve-alone maximum is reached sooner and with less supply
    // energy with the accumulator than without it.
    let p = ActuatorParams::default();
    let with = simulate_hops(
        &p,
        &LegParams::default(),
        Target::Velocity(0.85),
        1,
        &opts(),
    )
    .unwrap()
    .hops[0];
    let without = simulate_hops(
        &p.without_accumulator(),
        &LegParams::default(),
        Target::Velocity(0.85),
        1,
        &opts(),
    )
    .unwrap()
    .hops[0];
    assert!(with.takeoff_extension < without.takeoff_extension);
    assert!(
        with.gas_energy_at_takeoff > 0.0,
        "the accumulator keeps energy for the landing"
    );
}

#[test]
fn target_height_to_the_event_tolerance() {
    let p = ActuatorParams::default();
    let (_, h_max) = reachable_maximum(&p, &vertical(), &opts()).unwrap();
    assert!(h_max > 0.03 && h_max < 0.07, "h_max {h_max}");
    let (mut apex, mut ballistic): (f64, f64) = (0.0, 0.0);
    for k in 1..=8 {
        let target = h_max * k as f64 / 8.0;
        let run = simulate_hops(&p, &vertical(), Target::Height(target), 1, &opts()).unwrap();
        let h = run.hops[0];
        apex = apex.max((h.apex_height - target).abs());
        // Ballistic flight: apex = v^2 / (2 g).
        let v2g = h.takeoff_velocity.powi(2) / (2.0 * 9.80665);
        ballistic = ballistic.max((h.apex_height - v2g).abs());
    }
    // Worst 1.8e-13 m; v^2/(2 g) to 2.1e-17 m.
    within("target height, worst of 8 (m)", apex, 2e-12);
    within("apex against v^2/(2 g) (m)", ballistic, 1e-15);
}

#[test]
fn refused_targets_say_why() {
    let p = ActuatorParams::default();
    let err = check_target(&p, &LegParams::default(), Target::Velocity(5.0), &opts()).unwrap_err();
    assert!(err.contains("reachable maximum 1.15"), "{err}");
    let err = check_target(&p, &vertical(), Target::Height(1.0), &opts()).unwrap_err();
    assert!(err.contains("reachable maximum"), "{err}");
    for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        assert!(check_target(&p, &LegParams::default(), Target::Velocity(bad), &opts()).is_err());
        assert!(check_target(&p, &vertical(), Target::Height(bad), &opts()).is_err());
    }
    let err = check_target(&p, &LegParams::default(), Target::Height(0.02), &opts()).unwrap_err();
    assert!(err.contains("vertical"), "{err}");
    assert!(check_target(&p, &LegParams::default(), Target::Velocity(0.5), &opts()).is_ok());
    assert!(simulate_hops(&p, &LegParams::default(), Target::MaxEffort, 3, &opts()).is_err());
}

#[test]
fn five_hops_energy_and_phases() {
    let p = ActuatorParams::default();
    let run = simulate_hops(
        &p,
        &vertical(),
        Target::MaxEffort,
        5,
        &opts().with_rate(1000.0),
    )
    .unwrap();
    assert_eq!(run.hops.len(), 5);
    let e = &run.energy;
    // Measured 4.6e-11 of the supply over the five hops.
    within(
        "five hops: energy residual (of the supply)",
        (e.residual / e.supply).abs(),
        5e-10,
    );
    // Phases run stance -> flight -> landing -> stance ..., with no other order.
    let mut order = vec![run.trace[0].phase];
    for s in &run.trace {
        if *order.last().unwrap() != s.phase {
            order.push(s.phase);
        }
    }
    assert_eq!(order.len(), 3 * 5);
    for (k, ph) in order.iter().enumerate() {
        assert_eq!(*ph, [Phase::Stance, Phase::Flight, Phase::Landing][k % 3]);
    }
    for h in &run.hops {
        let key = |q: &str| format!("hops.paper.max_effort.hop{}.{q}", h.index);
        golden::assert_near(h.takeoff_velocity, &key("takeoff_velocity"));
        golden::assert_near(h.apex_height, &key("apex_height"));
        golden::assert_near(h.supply_energy, &key("supply_energy"));
        golden::assert_near(h.peak_landing_force.unwrap(), &key("peak_landing_force"));
        golden::assert_near(
            h.landing_energy_recovered.unwrap(),
            &key("landing_energy_recovered"),
        );
        // Plausibility (wide on purpose: the numbers are pinned in tests/golden.json): a
        // few centimetres for a 200 kg body on a 25 mm cylinder.
        assert!(
            h.apex_height > 0.02 && h.apex_height < 0.2,
            "apex {}",
            h.apex_height
        );
        // The air spring takes the landing and gives the energy back in the next push.
        assert!(h.landing_energy_recovered.unwrap() > 0.0);
        assert!(h.peak_landing_force.unwrap() > 200.0 * 9.80665);
        assert!(h.touchdown_velocity.unwrap() < 0.0);
    }
    // The energetic bounce: later hops go higher than the first, for less supply energy.
    assert!(run.hops[4].apex_height > run.hops[0].apex_height);
    assert!(run.hops[4].supply_energy < run.hops[0].supply_energy);
    // Flight samples are ballistic.
    let mut worst: f64 = 0.0;
    for w in run.trace.windows(2) {
        if w[0].phase == Phase::Flight && w[1].phase == Phase::Flight {
            let dv = w[1].body_velocity - w[0].body_velocity;
            worst = worst.max((dv + 9.80665 * (w[1].sample.time - w[0].sample.time)).abs());
        }
    }
    // Rounding only: worst 1.1e-15 m/s.
    within(
        "flight: body velocity change against -g*dt (m/s)",
        worst,
        1e-14,
    );
}

#[test]
fn hops_converge_with_tolerance() {
    let p = ActuatorParams::default();
    let run = |rtol| {
        simulate_hops(
            &p,
            &vertical(),
            Target::MaxEffort,
            3,
            &SimOptions { rtol, ..opts() },
        )
        .unwrap()
    };
    let reference = run(1e-12);
    let mut last = f64::INFINITY;
    for rtol in [1e-6, 1e-8, 1e-10] {
        let r = run(rtol);
        let d = (r.hops[2].apex_height - reference.hops[2].apex_height).abs();
        assert!(
            d <= last,
            "apex error must not grow as rtol tightens: {d} at {rtol}"
        );
        last = d;
    }
    // 2.5e-12 m at rtol 1e-10.
    within("apex of hop 3 at rtol 1e-10 against 1e-12 (m)", last, 3e-11);
}

#[test]
fn without_accumulator_lands_through_the_valve() {
    let p = ActuatorParams::default().without_accumulator();
    let run = simulate_hops(&p, &vertical(), Target::MaxEffort, 2, &opts()).unwrap();
    assert!(!run.hops.is_empty());
    // 1.3e-12 measured.
    within(
        "no accumulator, two hops: energy residual (of the supply)",
        (run.energy.residual / run.energy.supply).abs(),
        1.3e-11,
    );
    assert_eq!(run.hops[0].landing_energy_recovered.unwrap_or(0.0), 0.0);
}

#[test]
fn auto_precharge_for_the_motion() {
    use hopper_actuator::scenario::optimize::{
        optimal_precharge, optimal_precharge_for_motion, OptimizeOptions,
    };
    let p = ActuatorParams::default();
    let oo = OptimizeOptions::default();
    // Max effort, horizontal: the same optimum as the paper's optimiser.
    let m =
        optimal_precharge_for_motion(&p, &LegParams::default(), Target::MaxEffort, &opts(), &oo)
            .unwrap();
    let o = optimal_precharge(&p, p.accumulator.volume, &opts(), &oo).unwrap();
    // The same search on the same objective: the same point.
    assert!(
        m.precharge == o.optimal_precharge,
        "{} vs {}",
        m.precharge,
        o.optimal_precharge
    );
    // A target height: the chosen precharge reaches it for less supply energy than the
    // default precharge does.
    let target = Target::Height(0.03);
    let best = optimal_precharge_for_motion(&p, &vertical(), target, &opts(), &oo).unwrap();
    let at_default = simulate_hops(&p, &vertical(), target, 1, &opts())
        .unwrap()
        .hops[0];
    let at_best = simulate_hops(
        &p.with_accumulator(p.accumulator.volume, best.precharge),
        &vertical(),
        target,
        1,
        &opts(),
    )
    .unwrap()
    .hops[0];
    // 1.7e-14 m measured; the objective is that very run's supply energy.
    within(
        "apex at the motion's best precharge against 30 mm (m)",
        (at_best.apex_height - 0.03).abs(),
        1.7e-13,
    );
    assert!(
        at_best.supply_energy <= at_default.supply_energy,
        "{} > {}",
        at_best.supply_energy,
        at_default.supply_energy
    );
    assert_eq!(at_best.supply_energy, best.objective);
}

#[test]
fn vertical_optimum_beats_its_neighbours() {
    use hopper_actuator::scenario::optimize::{optimal_precharge_for_leg, OptimizeOptions};
    let p = ActuatorParams::default();
    let o = optimal_precharge_for_leg(&p, &vertical(), 40e-6, &opts(), &OptimizeOptions::default())
        .unwrap();
    assert!(o.work_amplification > 1.0);
    for dp in [-2e5, 2e5] {
        let e = simulate_hops(
            &p.with_accumulator(40e-6, o.optimal_precharge + dp),
            &vertical(),
            Target::MaxEffort,
            1,
            &opts(),
        )
        .unwrap()
        .hops[0]
            .kinetic_energy;
        assert!(e <= o.kinetic_energy, "{dp}: {e} > {}", o.kinetic_energy);
    }
}

#[test]
fn tank_pressure_is_booked_in_every_valve_direction() {
    // With a tank pressure, the flight's reversed valve (supply to B, A to tank) returns
    // oil against p_t: the energy balance holds only if the tank and throttling terms of
    // both valve directions are right.
    let p = ActuatorParams {
        tank_pressure: 5e5,
        ..ActuatorParams::default()
    };
    let run = simulate_hops(&p, &vertical(), Target::MaxEffort, 2, &opts()).unwrap();
    assert_eq!(run.hops.len(), 2);
    let e = &run.energy;
    // Measured 5.2e-11 of the supply.
    within(
        "tank pressure, two hops: energy residual (of the supply)",
        (e.residual / e.supply).abs(),
        5e-10,
    );
    // Oil returned to a pressurised tank is work the supply paid for: 29.0 J here.
    assert!(e.tank > 20.0 && e.tank < 40.0, "tank energy {}", e.tank);
}

/// 100 target-height hops: each push adds oil that the held leg keeps, so the leg creeps
/// out hop by hop until, near hop 31 (30 mm), it takes off longer than its landing
/// extension and the controller reverses the valve to retract it. A charged accumulator
/// then still out-feeds the reversed valve: the leg keeps pushing on the ground until
/// its push is spent, and only then does the body leave. This run used to end with "the
/// integrator could not make progress" at t = 6.06 s (30 mm; 11.77 s at 20 mm): the
/// foot went into the ground at the cutoff and the landing that followed never ended.
#[test]
fn a_hundred_target_hops_keep_the_foot_above_the_ground() {
    let p = ActuatorParams::default();
    let o = opts().with_rate(10_000.0);
    // Above the cutoff velocity, above the target, the first 30 hops off the target, the
    // foot below the ground, the energy residual: the worse of the two heights.
    let mut worst = [0.0f64; 5];
    for h in [0.02, 0.03] {
        let run = simulate_hops(&p, &vertical(), Target::Height(h), 100, &o).unwrap();
        assert_eq!(run.hops.len(), 100);
        let v_cut = (2.0 * vertical().gravity * h).sqrt();
        let (mut lowest, mut faster, mut higher) = (f64::INFINITY, 0.0f64, 0.0f64);
        for hop in &run.hops {
            // At most the cutoff velocity: pushing on with the valve reversed slows the
            // body (0.7466 m/s in hop 31 at 30 mm against 0.7671), it never adds speed.
            faster = faster.max(hop.takeoff_velocity / v_cut - 1.0);
            higher = higher.max(hop.apex_height / h - 1.0);
            lowest = lowest.min(hop.apex_height / h);
        }
        // The shortfall of those hops (measured: 0.897 of the target at 20 mm, 0.947 at
        // 30 mm); the first 30 reach it.
        assert!(lowest > 0.85, "{lowest}");
        let first = run.hops[..30]
            .iter()
            .map(|x| rel_err(x.apex_height, h))
            .fold(0.0, f64::max);
        let stroke = p.cylinder.stroke;
        let mut below: f64 = 0.0;
        for s in &run.trace {
            assert!(s.sample.position <= stroke, "{s:?}");
            if s.phase == Phase::Flight {
                below = below.max(s.sample.position - s.height);
            }
        }
        let residual = (run.energy.residual / run.energy.supply).abs();
        for (w, e) in worst
            .iter_mut()
            .zip([faster, higher, first, below, residual])
        {
            *w = w.max(e);
        }
    }
    // Measured: 5.3e-12 above the cutoff, 1.1e-11 above the target and off it in the
    // first 30 hops, the foot never below the ground, residual 8.5e-10 of the supply.
    for (q, w, bound) in [
        (
            "takeoff velocity above the cutoff (relative)",
            worst[0],
            5e-11,
        ),
        ("apex above the target (relative)", worst[1], 1e-10),
        (
            "first 30 apexes against the target (relative)",
            worst[2],
            1e-10,
        ),
        ("foot below the ground in flight (m)", worst[3], 2e-15),
        ("energy residual (of the supply)", worst[4], 1e-8),
    ] {
        within(&format!("100 target-height hops: {q}"), w, bound);
    }
}

/// The stroke's ends are hard stops in flight too. With a 250 kg body and 60 mL at
/// 110 bar, hop 2 ends at the stroke end with the gas still at ~135 bar, above
/// alpha*p_s = 124 bar: in flight it out-pushes the reversed valve, and the massless
/// piston rests on its outer stop while chamber A drains to tank (it once went on to
/// 101.24 mm of the 100 mm stroke, p_b to 217.7 bar, above the supply).
#[test]
fn the_piston_rests_on_the_stroke_end_in_flight() {
    let mut p = ActuatorParams::default();
    p.load.mass = 250.0;
    p.accumulator.volume = 60e-6;
    p.accumulator.precharge_pressure = 110e5;
    let o = SimOptions {
        sample_rate: Some(10_000.0),
        ..opts()
    };
    let run = simulate_hops(&p, &vertical(), Target::MaxEffort, 2, &o).unwrap();
    assert_eq!(run.hops[1].takeoff_reason, TakeoffReason::StrokeEnd);
    let flight: Vec<_> = run
        .trace
        .iter()
        .filter(|s| s.phase == Phase::Flight && s.sample.time > run.hops[1].takeoff_time)
        .collect();
    // On the stop for a while (the reference: 8.6 ms), then retracting.
    let held = flight
        .iter()
        .filter(|s| s.sample.position == p.cylinder.stroke)
        .count();
    assert!(held >= 50, "{held} samples on the stop");
    let x_max = run
        .trace
        .iter()
        .map(|s| s.sample.position)
        .fold(0.0, f64::max);
    let pb_max = run.trace.iter().map(|s| s.sample.p_b).fold(0.0, f64::max);
    assert!(x_max <= p.cylinder.stroke, "{x_max}");
    plausible(
        "p_b, highest (of the supply)",
        pb_max / p.supply_pressure,
        0.0,
        1.0 + 1e-12,
    );
    // The energy audit closes across the stop (the valve's flow out of chamber A is
    // throttling, not friction: the piston does not move): measured -1.3e-7 J of 1333 J.
    within(
        "on the stroke end in flight: energy residual (of the supply)",
        (run.energy.residual / run.energy.supply).abs(),
        1e-9,
    );
}
