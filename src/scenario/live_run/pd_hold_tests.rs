//! The docs' PD controller (launch_scripts/valve_controller.py pd) holding the vertical
//! leg at 50 mm for seconds: its commands fall to ~1e-8 and below as the error vanishes,
//! where the paper leg creeps ([`PaperLeg::creep`]) instead of being stepped at its
//! nanosecond stability limit.

use super::*;
use crate::accuracy::{plausible, within};

fn vertical(fidelity: Option<crate::params::fidelity::FidelityParams>) -> Settings {
    let mut s = Settings::default();
    s.leg.orientation = Orientation::Vertical;
    if let Some(f) = fidelity {
        s.actuator.fidelity = f;
    }
    s
}

/// 3 s of 1 kHz periods of the PD at its default gains: the worst |x - 50 mm| over the
/// last second (m), the most accepted steps in one period, and the run.
fn pd_hold_3_s(s: &Settings) -> (f64, usize, LiveRun) {
    let mut run = LiveRun::new(s, 1000.0, &SimOptions::default()).unwrap();
    let mut x = run.sample().sample;
    let (mut worst, mut most) = (0.0_f64, 0);
    for k in 0..3000 {
        let u = (20.0 * (0.05 - x.position) - 0.5 * x.velocity).clamp(-1.0, 1.0);
        let before = on_engine!(&run.engine, sim => sim.steps());
        x = run.step(u).unwrap().sample.sample;
        most = most.max(on_engine!(&run.engine, sim => sim.steps()) - before);
        if k >= 2000 {
            worst = worst.max((x.position - 0.05).abs());
        }
    }
    (worst, most, run)
}

#[test]
fn a_pd_controller_holds_the_leg_at_50_mm_for_3_s() {
    // Paper leg: the hold converges to the last bits of 50 mm (measured 3.8e-14 m), at
    // most 159 steps a period. Stepped without the creep, a period at t = 1.29 s
    // (u = 1.5e-8) took 250 000 steps of 4 ns, growing as 1/u: the node stood still.
    let (worst, most, run) = pd_hold_3_s(&vertical(None));
    plausible(
        "paper leg, PD for 3 s: |x - 50 mm| over the last 1 s (m)",
        worst,
        0.0,
        1e-9,
    );
    assert!(most < 2000, "paper leg: {most} steps in one period");
    // The creep books its power like the integrated leg: the audit closes (measured
    // 1.9e-13 of the supply).
    let (supply, residual) = run.energy();
    within(
        "paper leg, PD for 3 s: energy residual (of the supply)",
        (residual / supply).abs(),
        2e-12,
    );
    // The compressible leg's oil is a spring under the same gains: it holds in a slow
    // swing about 50 mm (measured 2.3e-4 m), at most 77 RODAS3 steps a period.
    let (worst, most, _) = pd_hold_3_s(&vertical(Some(
        crate::params::fidelity::FidelityParams::compressible(),
    )));
    plausible(
        "compressible, PD for 3 s: |x - 50 mm| over the last 1 s (m)",
        worst,
        0.0,
        1e-3,
    );
    assert!(most < 2000, "compressible: {most} steps in one period");
}
