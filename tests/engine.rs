//! The steppable engine: stepping it in control periods gives the run-to-completion
//! jump, a snapshot continues bit for bit, an external valve command drives it, and the
//! peaks of a result do not depend on the trace's sample rate.

use hopper_actuator::params::actuator::ActuatorParams;
use hopper_actuator::params::leg::{LegParams, Orientation};
use hopper_actuator::params::table::Settings;
use hopper_actuator::scenario::actuator::{Actuator, JumpRequest, SimulatedActuator};
use hopper_actuator::scenario::cases::all_effects;
use hopper_actuator::scenario::jump::simulate;
use hopper_actuator::sim::compressible_leg::{self, CompressibleLeg};
use hopper_actuator::sim::driver::{Simulation, Status};
use hopper_actuator::sim::options::SimOptions;
use hopper_actuator::sim::outcome::{Hop, LegEvent};
use hopper_actuator::sim::paper_leg::{self, PaperLeg};

mod common;
use common::accuracy::{rel_err as rel, within};

fn push_of(reports: &[LegEvent]) -> Hop {
    reports
        .iter()
        .find_map(|r| match r {
            LegEvent::HopDone(h) => Some(*h),
            _ => None,
        })
        .expect("the push ends")
}

/// The stepped push `h` takes off as the whole run's `whole`: the velocity to `dv`
/// relative, the time to `dt` s.
fn same_takeoff(what: &str, h: &Hop, whole: &Hop, dv: f64, dt: f64) {
    within(
        &format!("{what}: takeoff velocity (relative)"),
        rel(h.takeoff_velocity, whole.takeoff_velocity),
        dv,
    );
    within(
        &format!("{what}: takeoff time (s)"),
        (h.takeoff_time - whole.takeoff_time).abs(),
        dt,
    );
}

type PSim = Simulation<PaperLeg, paper_leg::LegStepper, { paper_leg::N }, { paper_leg::K }>;

fn paper_sim(p: &ActuatorParams) -> PSim {
    let o = SimOptions::default();
    let model = PaperLeg::new(p, &LegParams::default(), 1, 1.0);
    let (y, ctx, _) = model.initial(None);
    Simulation::new(model, y, ctx, model.stepper(o.rtol, o.paper_max_step), None)
}

type CSim = Simulation<
    CompressibleLeg,
    compressible_leg::LegStepper,
    { compressible_leg::N },
    { compressible_leg::K },
>;

fn compressible_sim(p: &ActuatorParams, rtol: f64) -> CSim {
    let o = SimOptions::default();
    let model = CompressibleLeg::new(p, &LegParams::default(), 1, 1.0).unwrap();
    let (y, ctx) = model.initial(None);
    Simulation::new(model, y, ctx, model.stepper(rtol, o.max_step), None)
}

fn all_effects_params() -> ActuatorParams {
    ActuatorParams {
        fidelity: all_effects(),
        ..ActuatorParams::default()
    }
}

/// Advances in 1 ms control periods with the valve under external command `u(t)` (the
/// command held over each period) until the run ends; the reports of the whole run.
macro_rules! step_1ms {
    ($sim:expr, $u:expr) => {{
        let sim = &mut $sim;
        let mut reports = Vec::new();
        let mut k = 0u32;
        loop {
            k += 1;
            let t = f64::from(k) * 1e-3;
            let (status, rec) = sim.advance_to(t, Some($u(sim.time()))).unwrap();
            reports.extend(rec.reports);
            if status == Status::Ended {
                break;
            }
            assert_eq!(status, Status::Reached);
            assert_eq!(sim.time(), t, "stopped at {} not {t}", sim.time());
            assert!(k < 10_000, "no end");
        }
        reports
    }};
}

#[test]
fn stepping_in_1ms_periods_gives_the_run_to_completion_jump() {
    // The paper model: the 40 mL jump and the one without accumulator.
    let mut worst = [0.0f64; 3];
    for p in [
        ActuatorParams::default(),
        ActuatorParams::default().without_accumulator(),
    ] {
        let whole = simulate(&p, &SimOptions::default()).unwrap();
        let mut sim = paper_sim(&p);
        let h = push_of(&step_1ms!(sim, |_| 1.0));
        for (w, e) in worst.iter_mut().zip([
            rel(h.takeoff_velocity, whole.hops[0].takeoff_velocity),
            (h.takeoff_time - whole.hops[0].takeoff_time).abs(),
            rel(h.supply_energy, whole.energy.supply),
        ]) {
            *w = w.max(e);
        }
        assert_eq!(h.takeoff_reason, whole.hops[0].takeoff_reason);
    }
    // Measured: velocity 2.5e-11 relative, takeoff time 2.6e-12 s, supply energy
    // 3.8e-11 relative (that time difference times the supply power).
    within(
        "paper, 1 ms periods: takeoff velocity (relative)",
        worst[0],
        3e-10,
    );
    within("paper, 1 ms periods: takeoff time (s)", worst[1], 3e-11);
    within(
        "paper, 1 ms periods: supply energy (relative)",
        worst[2],
        4e-10,
    );
    // The compressible model with every effect: the periods clip RODAS3's steps, which
    // moves the solution at the level of its tolerance; at stiff_rtol 1e-9 the two agree
    // to 1e-10 (measured 2.6e-11 relative velocity, 6.1e-13 s).
    let p = all_effects_params();
    let opts = SimOptions {
        stiff_rtol: 1e-9,
        ..SimOptions::default()
    };
    let whole = simulate(&p, &opts).unwrap();
    let mut sim = compressible_sim(&p, opts.stiff_rtol);
    let h = push_of(&step_1ms!(sim, |_| 1.0));
    same_takeoff(
        "all effects, 1 ms periods",
        &h,
        &whole.hops[0],
        3e-10,
        6e-12,
    );
    assert_eq!(h.takeoff_reason, whole.hops[0].takeoff_reason);
}

/// The paper jump on DOP853 (the engine's stepper for the paper model) and on the
/// Dormand-Prince 5(4) stepper it replaced, each at its defaults and at rtol 1e-13: two
/// independent methods, the same jump. At the defaults both are within 1e-9 of the
/// tight runs; DOP853 is the closer, in a quarter of the steps.
#[test]
fn dop853_and_dopri5_give_the_same_jump() {
    use hopper_actuator::numerics::dopri5::Dopri5;
    let p = ActuatorParams::default();
    let o = SimOptions::default();
    let run5 = |rtol: f64| {
        let model = PaperLeg::new(&p, &LegParams::default(), 1, 1.0);
        let (y, ctx, _) = model.initial(None);
        let stepper =
            Dopri5::<{ paper_leg::N }, { paper_leg::ND }>::new(model.tolerances(rtol), o.max_step);
        let mut sim = Simulation::new(model, y, ctx, stepper, None);
        let rec = sim.run(1.0).unwrap();
        (push_of(&rec.reports), sim.steps())
    };
    let run8 = |rtol: f64| {
        let model = PaperLeg::new(&p, &LegParams::default(), 1, 1.0);
        let (y, ctx, _) = model.initial(None);
        let mut sim = Simulation::new(model, y, ctx, model.stepper(rtol, o.paper_max_step), None);
        let rec = sim.run(1.0).unwrap();
        (push_of(&rec.reports), sim.steps())
    };
    let (ref5, _) = run5(1e-13);
    let (ref8, _) = run8(1e-13);
    let (d5, n5) = run5(o.rtol);
    let (d8, n8) = run8(o.rtol);
    // The two tight runs agree to about their own tolerance (measured 1.7e-13, 4.9e-14 s).
    within(
        "rtol 1e-13: DOPRI5 against DOP853, takeoff velocity (relative)",
        rel(ref5.takeoff_velocity, ref8.takeoff_velocity),
        1e-12,
    );
    within(
        "rtol 1e-13: DOPRI5 against DOP853, takeoff time (s)",
        (ref5.takeoff_time - ref8.takeoff_time).abs(),
        5e-13,
    );
    // Each within 1e-9 of the tight run (DOPRI5's supply energy is the farthest, 6.9e-10;
    // DOP853's 3.9e-11), DOP853's event time 15x closer (2.6e-12 s against 3.9e-11 s); the
    // velocities 3.8e-12 (DOPRI5) and 2.5e-11 (DOP853) relative.
    for (d, name, [dv, de, dt]) in [
        (&d5, "DOPRI5", [4e-11, 7e-9, 4e-10]),
        (&d8, "DOP853", [3e-10, 4e-10, 3e-11]),
    ] {
        let what = |q: &str| format!("{name} at its default rtol against rtol 1e-13: {q}");
        within(
            &what("takeoff velocity (relative)"),
            rel(d.takeoff_velocity, ref8.takeoff_velocity),
            dv,
        );
        within(
            &what("supply energy (relative)"),
            rel(d.supply_energy, ref8.supply_energy),
            de,
        );
        within(
            &what("takeoff time (s)"),
            (d.takeoff_time - ref8.takeoff_time).abs(),
            dt,
        );
    }
    assert!(4 * n8 <= n5 + 2, "DOP853 {n8} steps, DOPRI5 {n5}");
}

#[test]
fn a_snapshot_continues_bit_for_bit() {
    let p = ActuatorParams::default();
    let mut sim = paper_sim(&p);
    sim.advance_to(0.031, None).unwrap();
    let snap = sim.snapshot();
    let a = sim.run(1.0).unwrap();
    let (ya, ta) = (*sim.state(), sim.time());
    // Something else happens to the simulation in between, then the snapshot comes back.
    sim.restore(&snap);
    let b = sim.run(1.0).unwrap();
    assert_eq!(a.reports, b.reports);
    assert_eq!((ya, ta), (*sim.state(), sim.time()));
    assert_eq!(a.events, b.events);

    let p = all_effects_params();
    let mut sim = compressible_sim(&p, 1e-7);
    sim.advance_to(0.02, None).unwrap();
    let snap = sim.snapshot();
    let a = sim.run(1.0).unwrap();
    let ya = *sim.state();
    let mut other = snap.snapshot();
    let b = other.run(1.0).unwrap();
    assert_eq!(a.reports, b.reports);
    assert_eq!(ya, *other.state());
}

#[test]
fn an_external_valve_command_drives_the_push() {
    // The same opening from outside, one command per 1 ms, is the jump with that opening.
    let p = ActuatorParams::default();
    let opts = SimOptions {
        valve_opening: 0.7,
        ..SimOptions::default()
    };
    let whole = simulate(&p, &opts).unwrap();
    let mut sim = paper_sim(&p);
    let h = push_of(&step_1ms!(sim, |_| 0.7));
    // Measured 4.9e-11 relative velocity, 2.7e-12 s.
    same_takeoff("opening 0.7 from outside", &h, &whole.hops[0], 5e-10, 3e-11);
    assert!(
        whole.hops[0].takeoff_velocity
            < 0.95 * simulate(&p, &SimOptions::default()).unwrap().hops[0].takeoff_velocity
    );

    // A controller that throttles the valve to 0.3 at 30 ms: the energy balance holds
    // across the switch, and the load leaves later than 30 ms and slower than with the
    // valve left open.
    let step_down = |t: f64| if t < 0.03 - 1e-12 { 1.0 } else { 0.3 };
    for p in [ActuatorParams::default(), all_effects_params()] {
        let compressible = p.fidelity.any_enabled();
        let open = simulate(&p, &SimOptions::default()).unwrap();
        let (h, e) = if compressible {
            let mut sim = compressible_sim(&p, 1e-7);
            let h = push_of(&step_1ms!(sim, step_down));
            (h, sim.model().energy(sim.state(), sim.ctx()).0)
        } else {
            let mut sim = paper_sim(&p);
            let h = push_of(&step_1ms!(sim, step_down));
            (h, sim.model().energy(sim.state(), sim.ctx()).0)
        };
        // Measured 2.5e-15 (paper) and 9.3e-9 (compressible, stiff_rtol 1e-7) of the supply.
        let (name, bound) = if compressible {
            ("all effects", 1e-7)
        } else {
            ("paper", 3e-14)
        };
        within(
            &format!("{name}, valve throttled at 30 ms: energy residual (of the supply)"),
            (e.residual / e.supply).abs(),
            bound,
        );
        assert!(h.takeoff_time > 0.03, "{}", h.takeoff_time);
        assert!(h.takeoff_velocity < open.hops[0].takeoff_velocity);
    }
}

#[test]
fn target_mode_peaks_do_not_depend_on_the_sample_rate() {
    let act = SimulatedActuator::default();
    for fidelity in [false, true] {
        let mut s = Settings::default();
        s.leg.orientation = Orientation::Vertical;
        if fidelity {
            s.actuator.fidelity = all_effects();
        }
        let run = |rate: f64| {
            act.jump(&s, &JumpRequest::new(2, 0.03, 2, false, rate).unwrap())
                .unwrap()
                .hops
        };
        let (slow, fast) = (run(100.0), run(10_000.0));
        assert_eq!(slow.len(), 2);
        for (a, b) in slow.iter().zip(&fast) {
            // Found on the dense output: the sample grid does not enter at all.
            assert_eq!(a.peak_power, b.peak_power);
            assert_eq!(a.peak_chamber_a_pressure, b.peak_chamber_a_pressure);
            assert_eq!(a.peak_chamber_b_pressure, b.peak_chamber_b_pressure);
            assert_eq!(a.peak_gas_pressure, b.peak_gas_pressure);
            assert_eq!(
                a.peak_landing_force.unwrap_or(0.0),
                b.peak_landing_force.unwrap_or(0.0)
            );
            assert!(
                a.peak_chamber_a_pressure > 5e6,
                "{}",
                a.peak_chamber_a_pressure
            );
        }
    }
}

#[test]
fn stepped_compressible_jump_converges_to_the_whole_one() {
    // Measured velocity differences 7.8e-8, 2.6e-11, 8.0e-14 at stiff_rtol 1e-7, 1e-9,
    // 1e-11.
    let p = all_effects_params();
    let mut last = f64::INFINITY;
    for (rtol, bound) in [(1e-7, 8e-7), (1e-9, 3e-10), (1e-11, 8e-13)] {
        let opts = SimOptions {
            stiff_rtol: rtol,
            ..SimOptions::default()
        };
        let whole = simulate(&p, &opts).unwrap();
        let mut sim = compressible_sim(&p, rtol);
        let h = push_of(&step_1ms!(sim, |_| 1.0));
        let d = rel(h.takeoff_velocity, whole.hops[0].takeoff_velocity);
        within(
            &format!("stepped against whole at stiff_rtol {rtol:e}: velocity (relative)"),
            d,
            bound,
        );
        assert!(d < 0.1 * last, "{d} at {rtol} (before {last})");
        last = d;
    }
}

/// `SimOptions::peaks = false` (the sweep's and the optimiser's runs) changes nothing but
/// the peaks: the takeoff, the energy audit and the step count are the same bits on both
/// models, and the peaks stay at their values at t = 0.
#[test]
fn a_run_without_peaks_has_the_same_takeoff() {
    for p in [ActuatorParams::default(), all_effects_params()] {
        let with = simulate(&p, &SimOptions::default()).unwrap();
        let opts = SimOptions {
            peaks: false,
            ..SimOptions::default()
        };
        let without = simulate(&p, &opts).unwrap();
        let (a, b) = (with.hops[0], without.hops[0]);
        assert_eq!(a.takeoff_time.to_bits(), b.takeoff_time.to_bits());
        assert_eq!(a.takeoff_velocity.to_bits(), b.takeoff_velocity.to_bits());
        assert_eq!(a.supply_energy.to_bits(), b.supply_energy.to_bits());
        assert_eq!(with.energy, without.energy);
        assert_eq!(with.steps, without.steps);
        // The peak power is reached during the push; without the search it stays at its
        // value at rest (0 W: the load is still).
        assert!(a.peak_power > 1e3, "{}", a.peak_power);
        assert_eq!(b.peak_power, 0.0);
        assert!(b.peak_chamber_a_pressure < a.peak_chamber_a_pressure);
    }
}

/// The same for hop sequences, with the target-height controller's trial pushes, on both
/// models: every hop's takeoff, apex and supply energy are the same bits without peaks.
#[test]
fn hops_without_peaks_have_the_same_takeoffs() {
    use hopper_actuator::scenario::hop::simulate_hops;
    use hopper_actuator::sim::leg::Target;
    let leg = LegParams {
        orientation: Orientation::Vertical,
        ..LegParams::default()
    };
    for p in [ActuatorParams::default(), all_effects_params()] {
        for target in [Target::MaxEffort, Target::Height(0.03)] {
            let with = simulate_hops(&p, &leg, target, 3, &SimOptions::default()).unwrap();
            let opts = SimOptions {
                peaks: false,
                ..SimOptions::default()
            };
            let without = simulate_hops(&p, &leg, target, 3, &opts).unwrap();
            assert_eq!(with.hops.len(), without.hops.len());
            for (a, b) in with.hops.iter().zip(&without.hops) {
                for (x, y) in [
                    (a.takeoff_time, b.takeoff_time),
                    (a.takeoff_velocity, b.takeoff_velocity),
                    (a.apex_height, b.apex_height),
                    (a.supply_energy, b.supply_energy),
                ] {
                    assert_eq!(x.to_bits(), y.to_bits(), "{target:?}: {x} vs {y}");
                }
                assert!(a.peak_power > b.peak_power, "{target:?}");
            }
        }
    }
}

/// The peak rates only spare probes: every scenario's reports (peaks, takeoffs, hops)
/// and final peaks are the same bits with the rate gate as with a probe in every step,
/// on both models, horizontal and vertical, with every effect alone and together, with
/// a cutoff, part and reversed openings, and precharges from empty-early to never-empty.
#[test]
fn the_peak_rate_gate_finds_the_peaks_a_probe_in_every_step_finds() {
    let vertical = LegParams {
        orientation: Orientation::Vertical,
        ..LegParams::default()
    };
    let horizontal = LegParams::default();
    let mut paper_cases = vec![];
    for (vol, pre) in [
        (40e-6, 92.3e5),
        (10e-6, 30e5),
        (80e-6, 150e5),
        (20e-6, 200e5),
    ] {
        let mut p = ActuatorParams::default();
        p.accumulator.volume = vol;
        p.accumulator.precharge_pressure = pre;
        paper_cases.push((p, horizontal, 1, 1.0, None));
    }
    let d = ActuatorParams::default();
    paper_cases.push((d.without_accumulator(), horizontal, 1, 1.0, None));
    paper_cases.push((d, horizontal, 1, 0.5, None));
    paper_cases.push((d, horizontal, 1, 1.0, Some(0.8)));
    paper_cases.push((d, vertical, 3, 1.0, None));
    paper_cases.push((d, vertical, 2, 1.0, Some(0.9)));
    paper_cases.push((d.without_accumulator(), vertical, 2, 1.0, None));
    for (p, leg, hops, u, v_cut) in paper_cases {
        let model = PaperLeg::new(&p, &leg, hops, u);
        let (y, ctx, _) = model.initial(v_cut);
        let o = SimOptions::default();
        let run = |gate: bool| {
            let mut sim = Simulation::new(model, y, ctx.clone(), model.stepper(o.rtol, 1e-3), None);
            if !gate {
                sim.probe_every_step();
            }
            let rec = sim.run(10.0).unwrap();
            format!("{:?} {:?}", rec.reports, sim.peaks())
        };
        assert_eq!(run(true), run(false), "paper {leg:?} {hops} {u} {v_cut:?}");
    }
    let mut effects = vec![ActuatorParams {
        fidelity: hopper_actuator::params::fidelity::FidelityParams::compressible(),
        ..ActuatorParams::default()
    }];
    let all = all_effects_params();
    effects.push(all);
    let heat_and_seal = |mut p: ActuatorParams| {
        p.accumulator.thermal_time_constant = 0.5;
        p.cylinder.coulomb_friction = 200.0;
        p.cylinder.stribeck_friction = 100.0;
        p
    };
    for k in 0..6 {
        let mut p = effects[0];
        let f = &mut p.fidelity;
        match k {
            0 => f.spool = all.fidelity.spool,
            1 => f.accumulator_throttle = all.fidelity.accumulator_throttle,
            2 => f.leakage = all.fidelity.leakage,
            3 => f.compressibility = all.fidelity.compressibility,
            4 => p.accumulator.thermal_time_constant = 0.5,
            _ => {
                p.cylinder.coulomb_friction = 200.0;
                p.cylinder.stribeck_friction = 100.0;
            }
        }
        effects.push(p);
    }
    effects.push(heat_and_seal(all));
    effects.push(all.without_accumulator());
    for (i, p) in effects.iter().enumerate() {
        for (leg, hops, v_cut) in [
            (horizontal, 1, None),
            (horizontal, 1, Some(0.7)),
            (vertical, 2, None),
        ] {
            let model = CompressibleLeg::new(p, &leg, hops, 1.0).unwrap();
            let (y, ctx) = model.initial(v_cut);
            let o = SimOptions::default();
            let run = |gate: bool| {
                let stepper = model.stepper(o.stiff_rtol, o.max_step);
                let mut sim = Simulation::new(model, y, ctx.clone(), stepper, None);
                if !gate {
                    sim.probe_every_step();
                }
                let rec = sim.run(10.0).unwrap();
                format!("{:?} {:?}", rec.reports, sim.peaks())
            };
            assert_eq!(
                run(true),
                run(false),
                "compressible case {i} {leg:?} {v_cut:?}"
            );
        }
    }
}
