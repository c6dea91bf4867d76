//! What each effect beyond the paper contributes to the 40 mL / 92.3 bar jump (the
//! README's fidelity table; the rows' settings are `hopper_actuator::scenario::cases`'s, which
//! tests/golden.json pins):
//!   cargo run --release --no-default-features --example fidelity_table

use hopper_actuator::params::actuator::ActuatorParams;
use hopper_actuator::scenario::cases::{
    fidelity_rows, fidelity_rows_without_accumulator, fidelity_table_options, FidelityRow,
};
use hopper_actuator::scenario::jump::simulate;
use hopper_actuator::sim::options::SimOptions;

fn main() {
    let opts = fidelity_table_options();
    let paper = ActuatorParams::default();
    println!("40 mL accumulator at 92.3 bar (rtol 1e-8):\n");
    table(&fidelity_rows(&paper), &opts);
    println!("| paper co-simulation (AMESim/ADAMS) | 1.144 | | | 130.9 | ~0.084 | ~0.084 | separation | | |");
    println!("\nWithout accumulator:\n");
    table(&fidelity_rows_without_accumulator(&paper), &opts);
    println!("| paper co-simulation (AMESim/ADAMS) | 0.887 | | | 78.7 | | | stroke_end | | |");
}

fn table(rows: &[FidelityRow], opts: &SimOptions) {
    println!("| model | takeoff velocity (m/s) | vs paper model (m/s) | vs compressible (m/s) | kinetic energy (J) | separation time (s) | accumulator empty (s) | ended by | energy residual / supply | steps |");
    println!("|---|---|---|---|---|---|---|---|---|---|");
    // Row 0 is the paper model, row 1 compressible oil alone.
    let mut base = vec![];
    for row in rows {
        let s = simulate(&row.params, opts).expect("jump");
        if base.len() < 2 {
            base.push(s.hops[0].takeoff_velocity);
        }
        let vs_c = if base.len() < 2 {
            String::new()
        } else {
            format!("{:+.4}", s.hops[0].takeoff_velocity - base[1])
        };
        println!(
            "| {} | {:.4} | {:+.4} | {vs_c} | {:.2} | {:.5} | {} | {} | {:.1e} | {} |",
            row.label,
            s.hops[0].takeoff_velocity,
            s.hops[0].takeoff_velocity - base[0],
            s.hops[0].kinetic_energy,
            s.hops[0].takeoff_time,
            s.accumulator_empty_time()
                .map_or("-".to_string(), |t| format!("{t:.5}")),
            s.hops[0].takeoff_reason.as_str(),
            s.energy.residual / s.energy.supply,
            s.steps
        );
    }
}
