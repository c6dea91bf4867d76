//! Five hops of the vertical leg at max effort, and a 0.05 m target-height hop.
use hopper_actuator::hop::{simulate_hops, LegParams, Orientation, Target};
use hopper_actuator::jump::SimOptions;
use hopper_actuator::ActuatorParams;

fn main() {
    let p = ActuatorParams::default();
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
            "{target:?}: {} hops, end {:.3} s, residual {:.2e} J of {:.1} J",
            run.hops.len(),
            run.end_time,
            run.energy.residual,
            run.energy.supply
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
