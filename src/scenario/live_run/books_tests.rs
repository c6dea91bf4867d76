//! The live run's books and rules that its other tests reach only through the node: each
//! takeoff's share of the supply work, the hop count across re-armed pushes, and the rest
//! rule against a charged accumulator.

use super::*;

fn vertical(fidelity: Option<crate::params::fidelity::FidelityParams>) -> Settings {
    let mut s = Settings::default();
    s.leg.orientation = Orientation::Vertical;
    if let Some(f) = fidelity {
        s.actuator.fidelity = f;
    }
    s
}

/// The takeoffs of 3 s of the jump controller's max-effort hops commanded from outside
/// (open in stance, retract in flight past the landing extension, closed otherwise), and
/// the run's cumulative supply work at each (J), and the control periods of its push.
fn hops_with_supply(s: &Settings) -> Vec<(Hop, f64, usize)> {
    let mut run = LiveRun::new(s, 1000.0, &SimOptions::default()).unwrap();
    let mut hops = Vec::new();
    let mut u = 1.0;
    for _ in 0..3000 {
        let out = run.step(u).unwrap();
        hops.extend(
            out.takeoffs
                .iter()
                .map(|t| (t.0.hops[0], t.0.energy.supply, t.1)),
        );
        let x = &out.sample;
        u = match x.phase {
            Phase::Stance if x.body_velocity >= 0.0 => 1.0,
            Phase::Flight if x.sample.position > s.leg.landing_extension => -1.0,
            _ => 0.0,
        };
    }
    hops
}

#[test]
fn each_takeoff_books_its_own_push_and_the_hops_count_on() {
    // The pushes' shares above the run's spending, relative: the worst takeoff.
    let mut over: f64 = 0.0;
    for f in [
        None,
        Some(crate::params::fidelity::FidelityParams::compressible()),
    ] {
        let compressible = f.is_some();
        let hops = hops_with_supply(&vertical(f));
        assert!(
            hops.len() >= 3,
            "compressible {compressible}: {} hops",
            hops.len()
        );
        let mut shares = 0.0;
        for (k, (h, spent, periods)) in hops.iter().enumerate() {
            // Re-armed pushes count on: 1, 2, 3, ... each after the last takeoff.
            assert_eq!(h.index as usize, k + 1, "compressible {compressible}");
            if k > 0 {
                assert!(h.push_start_time > hops[k - 1].0.takeoff_time, "{h:?}");
            }
            // The push's control periods: from the one it started in to the takeoff's.
            let first = (h.push_start_time * 1e3).floor() as usize;
            let last = (h.takeoff_time * 1e3).ceil() as usize;
            // Hop 1's push starts with period 0; a later one with the period after the one
            // its predecessor's landing ended in, which holds push_start_time.
            assert_eq!(last - first - usize::from(k > 0), *periods, "hop {}", k + 1);
            // A takeoff's supply work is its own push's: positive, and the pushes'
            // shares never add up to more than the run has spent (flights and landings
            // spend the rest).
            assert!(h.supply_energy > 0.0, "{h:?}");
            shares += h.supply_energy;
            over = over.max(shares / spent - 1.0);
        }
    }
    // Measured: never above.
    crate::accuracy::within(
        "the pushes' shares above the supply spent (relative)",
        over,
        2e-15,
    );
}

#[test]
fn a_closed_valve_rests_on_an_empty_accumulator_but_not_on_charged_gas() {
    let s = vertical(None);
    let leg = PaperLeg::new(&s.actuator, &s.leg, 3, 1.0);
    let (mut y, ctx, _) = leg.initial(None);
    y[paper_leg::idx::X] = 0.03;
    y[paper_leg::idx::V] = 0.0;
    assert_eq!(ctx.phase, Phase::Stance);
    // The gas at its precharge volume: a closed valve holds the load where it stands.
    y[paper_leg::idx::GAS] = s.actuator.accumulator.volume;
    assert!(leg.rests(&y, &ctx, 0.0));
    // Compressed to half its volume (2.64 x 92.3 bar on the piston, 12 kN against the
    // body's 2 kN): the gas pushes through the closed valve, so the leg is not at rest.
    y[paper_leg::idx::GAS] = 0.5 * s.actuator.accumulator.volume;
    assert!(!leg.rests(&y, &ctx, 0.0));
    // Moving, or in flight, the rule does not apply.
    y[paper_leg::idx::V] = 0.1;
    assert!(!leg.rests(&y, &ctx, 0.0));
}

#[test]
fn the_run_reports_its_period_steps_and_energy_books() {
    let s = Settings::default();
    let opts = SimOptions::default();
    let whole = crate::scenario::jump::simulate(&s.actuator, &opts).unwrap();
    let mut run = LiveRun::new(&s, 1000.0, &opts).unwrap();
    assert_eq!(run.period(), 1e-3);
    assert_eq!(run.energy(), (0.0, 0.0));
    let mut n = 0;
    while !run.is_over() {
        run.step(1.0).unwrap();
        n += 1;
    }
    assert_eq!(run.steps(), n);
    // The horizontal load has left: the run's supply work is the jump's to the live
    // stepping's accuracy (measured 3.8e-11), and its energy balance closes (4.2e-16).
    let (supply, residual) = run.energy();
    let e = crate::accuracy::rel_err(supply, whole.energy.supply);
    crate::accuracy::within("live supply work against the jump's", e, 4e-10);
    crate::accuracy::within(
        "live energy residual / supply",
        residual.abs() / supply,
        4e-15,
    );
}

#[test]
fn a_rest_on_the_top_stop_books_its_impact() {
    // A standing opening of 0.2 from rest: the compressible leg extends to its stroke's
    // end and bounces there on the gas, ever lower, until the rest rule stops the body on
    // the top stop (a plastic impact): the energy balance, impacts included, closes.
    let s = vertical(Some(crate::params::fidelity::FidelityParams::compressible()));
    let mut run = LiveRun::new(&s, 1000.0, &SimOptions::default()).unwrap();
    for _ in 0..6000 {
        run.step(0.2).unwrap();
    }
    let x = run.sample().sample;
    let stroke = s.actuator.cylinder.stroke;
    // On the stop to round-off (measured 8.3e-15 of the stroke).
    crate::accuracy::close_over("on the top stop", x.position, stroke, stroke, 1e-13);
    let (supply, residual) = run.energy();
    // Closes to the compressible model's stiff_rtol (measured 1.1e-7 of the supply).
    crate::accuracy::within("energy residual / supply", residual.abs() / supply, 1.2e-6);
}

#[test]
fn the_foot_retracted_onto_its_bottom_stop_in_flight_keeps_momentum_and_books_the_impact() {
    // The compressible leg pushed until takeoff, then the valve fully reversed through the
    // flight: the foot (it has mass) is pulled up onto the bottom end stop, a plastic
    // impact of foot and body (momentum kept, the loss booked), then lands. The energy
    // balance, impacts included, closes; the stroke stays within its stops.
    let s = vertical(Some(crate::params::fidelity::FidelityParams::compressible()));
    let stroke = s.actuator.cylinder.stroke;
    let mut run = LiveRun::new(&s, 1000.0, &SimOptions::default()).unwrap();
    let (mut flown, mut on_bottom_in_flight) = (false, false);
    let mut indices = Vec::new();
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for _ in 0..1500 {
        let phase = run.sample().phase;
        let out = run
            .step(if phase == Phase::Stance { 1.0 } else { -1.0 })
            .unwrap();
        indices.extend(out.takeoffs.iter().map(|t| t.0.hops[0].index));
        let x = out.sample.sample.position;
        (lo, hi) = (lo.min(x), hi.max(x));
        flown |= out.sample.phase == Phase::Flight;
        // On the stop (to round-off: the locked foot's extension is integrated).
        on_bottom_in_flight |= out.sample.phase == Phase::Flight && x.abs() < 1e-12;
    }
    assert!(
        flown && on_bottom_in_flight,
        "the foot never reached its stop in flight"
    );
    // Each landing on the stop ends its hop; the next push is the next hop.
    let expected: Vec<u32> = (1..=indices.len() as u32).collect();
    assert!(indices.len() >= 3 && indices == expected, "{indices:?}");
    plausible_stroke(lo, hi, stroke);
    let (supply, residual) = run.energy();
    // Each landing on the retracted leg stops the body on its bottom stop (a plastic
    // impact, 256 J from 1.6 m/s); booked, the balance closes to the stiff_rtol
    // (measured 7.8e-9 of the supply; before the impact was booked, 0.137).
    crate::accuracy::within("energy residual / supply", residual.abs() / supply, 8e-8);
}

fn plausible_stroke(lo: f64, hi: f64, stroke: f64) {
    crate::accuracy::plausible("lowest extension (m)", lo, -1e-12, stroke);
    crate::accuracy::plausible("highest extension (m)", hi, 0.0, stroke);
}

#[test]
fn a_push_after_a_rest_is_the_next_hop() {
    // A 51 ms pulse, closed until the bounces end at rest (the rest rule), then the same
    // pulse again: the run re-arms its push from rest, and the new takeoffs count on from
    // the last hop, each with its own push's supply work.
    for f in [
        None,
        Some(crate::params::fidelity::FidelityParams::compressible()),
    ] {
        let s = vertical(f);
        let mut run = LiveRun::new(&s, 1000.0, &SimOptions::default()).unwrap();
        let mut hops: Vec<(Hop, f64)> = Vec::new();
        for k in 0..12_000 {
            let u = if k < 51 || (6000..6051).contains(&k) {
                1.0
            } else {
                0.0
            };
            let out = run.step(u).unwrap();
            hops.extend(
                out.takeoffs
                    .iter()
                    .map(|t| (t.0.hops[0], t.0.energy.supply)),
            );
            if k == 5999 {
                assert!(!hops.is_empty());
                // At rest (the compressible leg: on its oil spring, a slow ripple left).
                let v = run.sample().sample.velocity.abs();
                crate::accuracy::plausible("the speed before the second pulse (m/s)", v, 0.0, 1e-3);
            }
        }
        let before = hops.iter().filter(|(h, _)| h.takeoff_time < 6.0).count();
        assert!(hops.len() > before, "no hop after the second pulse");
        // The pulses' pushes draw on the supply; the bounces on the closed valve do not.
        assert!(hops[0].0.supply_energy > 0.0 && hops[before].0.supply_energy > 0.0);
        let (mut shares, mut over) = (0.0, 0.0f64);
        for (k, (h, spent)) in hops.iter().enumerate() {
            // The paper leg books the bounce that ended at rest as a hop without takeoff
            // (HopDone), so the first takeoff after the rest is the hop after that one;
            // the compressible leg's rest on the oil ends no hop. (The two differ here.)
            let expected = k + 1 + usize::from(k >= before && f.is_none());
            assert_eq!(h.index as usize, expected, "{h:?}");
            assert!(h.supply_energy >= 0.0, "{h:?}");
            shares += h.supply_energy;
            over = over.max(shares / spent - 1.0);
        }
        // As in each_takeoff_books_its_own_push_and_the_hops_count_on: never above.
        crate::accuracy::within("the shares above the supply spent (relative)", over, 2e-15);
    }
}
