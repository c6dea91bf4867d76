//! What each effect beyond the paper contributes to the 40 mL / 92.3 bar jump (the
//! README's fidelity table):
//!   cargo run --release --no-default-features --example fidelity_table

use hopper_actuator::fidelity::FidelityParams;
use hopper_actuator::jump::{simulate, SimOptions};
use hopper_actuator::ActuatorParams;

fn main() {
    let opts = SimOptions {
        rtol: 1e-8,
        stiff_rtol: 1e-8,
        ..SimOptions::default()
    };
    let paper = ActuatorParams::default();
    println!("40 mL accumulator at 92.3 bar (rtol 1e-8):\n");
    table(&fidelity_rows(&paper), &opts);
    println!("| paper co-simulation (AMESim/ADAMS) | 1.144 | | | 130.9 | ~0.084 | ~0.084 | separation | | |");
    println!("\nWithout accumulator:\n");
    let none: Vec<_> = fidelity_rows(&paper)
        .into_iter()
        .filter(|(name, _)| !name.contains("throttle") && !name.contains("dead volumes 10"))
        .map(|(name, p)| (name, p.without_accumulator()))
        .collect();
    table(&none, &opts);
    println!("| paper co-simulation (AMESim/ADAMS) | 0.887 | | | 78.7 | | | stroke_end | | |");
}

fn table(rows: &[(&str, ActuatorParams)], opts: &SimOptions) {
    println!("| model | takeoff velocity (m/s) | vs paper model (m/s) | vs compressible (m/s) | kinetic energy (J) | separation time (s) | accumulator empty (s) | ended by | energy residual / supply | steps |");
    println!("|---|---|---|---|---|---|---|---|---|---|");
    // Row 0 is the paper model, row 1 compressible oil alone.
    let mut base = vec![];
    for (name, p) in rows {
        let s = simulate(p, opts).expect("jump").summary;
        if base.len() < 2 {
            base.push(s.takeoff_velocity);
        }
        let vs_c = if base.len() < 2 {
            String::new()
        } else {
            format!("{:+.4}", s.takeoff_velocity - base[1])
        };
        println!(
            "| {name} | {:.4} | {:+.4} | {vs_c} | {:.2} | {:.5} | {} | {} | {:.1e} | {} |",
            s.takeoff_velocity,
            s.takeoff_velocity - base[0],
            s.kinetic_energy,
            s.separation_time,
            s.accumulator_empty_time
                .map_or("-".to_string(), |t| format!("{t:.5}")),
            s.end_reason.as_str(),
            s.energy.residual / s.energy.supply,
            s.steps
        );
    }
}

/// The paper model, then each effect on its own on top of compressible oil, then all.
fn fidelity_rows(paper: &ActuatorParams) -> Vec<(&'static str, ActuatorParams)> {
    let with = |f: FidelityParams| {
        let mut p = *paper;
        p.fidelity = f;
        p
    };
    let c = FidelityParams::compressible();
    let mut air = c;
    air.compressibility.air_fraction = 0.005;
    let mut spool = c;
    spool.spool.enabled = true;
    let mut throttle = c;
    throttle.accumulator_throttle.enabled = true;
    let mut leak = c;
    leak.leakage.enabled = true;
    let mut big = c;
    big.dead_volume_a = 10e-6;
    big.dead_volume_b = 10e-6;
    big.line_volume = 5e-6;
    let mut spool100 = spool;
    spool100.spool.natural_frequency = 100.0;
    let mut spool200 = spool;
    spool200.spool.natural_frequency = 200.0;
    let mut all = air;
    all.spool.enabled = true;
    all.accumulator_throttle.enabled = true;
    all.leakage.enabled = true;
    vec![
        ("paper model (incompressible)", *paper),
        (
            "compressible oil 1.4 GPa, dead volumes A 2 + line 1 mL, B 2 mL",
            with(c),
        ),
        ("compressible, dead volumes 10 mL + line 5 mL", with(big)),
        ("compressible + 0.5 % entrained air", with(air)),
        ("compressible + spool 150 Hz, zeta 0.7", with(spool)),
        ("compressible + spool 100 Hz, zeta 0.7", with(spool100)),
        ("compressible + spool 200 Hz, zeta 0.7", with(spool200)),
        (
            "compressible + inlet throttle 30 L/min at 5 bar",
            with(throttle),
        ),
        ("compressible + leakage 1e-13 m^3/(s Pa)", with(leak)),
        (
            "all effects (air 0.5 %, spool 150 Hz, throttle, leakage)",
            with(all),
        ),
    ]
}
