//! Five hops of the vertical leg at max effort, and a 0.05 m target-height hop.
//!   cargo run --release --example hops [-- compressible | all]
//! `compressible` switches oil compressibility on, `all` every fidelity effect
//! (0.5 % air, 150 Hz spool, inlet throttle, leakage); the settings are
//! `hopper_actuator::scenario::cases`'s, which tests/golden.json pins.
use hopper_actuator::params::actuator::ActuatorParams;
use hopper_actuator::params::leg::{LegParams, Orientation};
use hopper_actuator::scenario::cases::{hop_fidelities, hop_options};
use hopper_actuator::scenario::hop::simulate_hops;
use hopper_actuator::sim::leg::Target;
use hopper_actuator::sim::options::SimOptions;

fn main() {
    let mut p = ActuatorParams::default();
    let arg = std::env::args().nth(1);
    let fidelity = match arg.as_deref() {
        None => "paper",
        Some("all") => "all_effects",
        Some(other) => other,
    };
    match hop_fidelities().iter().find(|(key, _)| *key == fidelity) {
        Some((_, f)) => p.fidelity = *f,
        None => {
            eprintln!("hops: unknown fidelity '{fidelity}' (paper, compressible or all)");
            std::process::exit(2);
        }
    }
    let leg = LegParams {
        orientation: Orientation::Vertical,
        ..LegParams::default()
    };
    for (target, n) in [(Target::MaxEffort, 5), (Target::Height(0.05), 3)] {
        let run = simulate_hops(&p, &leg, target, n, &hop_options()).unwrap();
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
