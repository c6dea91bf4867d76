//! Five hops of the vertical leg at max effort, and a 0.05 m target-height hop.
//!   cargo run --release --example hops [-- compressible | all]
//! `compressible` switches oil compressibility on, `all` every fidelity effect
//! (0.5 % air, 150 Hz spool, inlet throttle, leakage).
use hopper_actuator::fidelity::FidelityParams;
use hopper_actuator::hop::{simulate_hops, LegParams, Orientation, Target};
use hopper_actuator::jump::SimOptions;
use hopper_actuator::ActuatorParams;

fn main() {
    let mut p = ActuatorParams::default();
    match std::env::args().nth(1).as_deref() {
        None | Some("paper") => {}
        Some("compressible") => p.fidelity = FidelityParams::compressible(),
        Some("all") => {
            let f = &mut p.fidelity;
            *f = FidelityParams::compressible();
            f.compressibility.air_fraction = 0.005;
            f.spool.enabled = true;
            f.accumulator_throttle.enabled = true;
            f.leakage.enabled = true;
        }
        Some(other) => {
            eprintln!("hops: unknown fidelity '{other}' (paper, compressible or all)");
            std::process::exit(2);
        }
    }
    let leg = LegParams {
        orientation: Orientation::Vertical,
        ..LegParams::default()
    };
    for (target, n) in [(Target::MaxEffort, 5), (Target::Height(0.05), 3)] {
        let run = simulate_hops(
            &p,
            &leg,
            target,
            n,
            &SimOptions::default().with_rate(1000.0),
        )
        .unwrap();
        println!(
            "{target:?}: {} hops, end {:.3} s, residual {:.2e} J of {:.1} J, impacts {:.2} J",
            run.hops.len(),
            run.end_time,
            run.energy.residual,
            run.energy.supply,
            run.impact_loss
        );
        for h in &run.hops {
            println!(
                "  hop {}: takeoff {:.4} m/s ({}) at x={:.4}, apex {:.4} m, supply {:.1} J, landing peak {:.0} N, recovered {:.2} J, bottom x={:.4}",
                h.index, h.takeoff_velocity, h.takeoff_reason.as_str(), h.takeoff_extension, h.apex_height, h.supply_energy,
                h.peak_landing_force.unwrap_or(0.0), h.landing_energy_recovered.unwrap_or(0.0), h.landing_bottom_extension.unwrap_or(-1.0)
            );
        }
    }
    let h = simulate_hops(
        &p,
        &LegParams::default(),
        Target::Velocity(1.0),
        1,
        &SimOptions::default(),
    )
    .unwrap();
    println!("horizontal 1.0 m/s: {:?}", h.hops[0].takeoff_velocity);
}
