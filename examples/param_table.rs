//! Prints the README's parameter table from the one table the node, the simulator and the
//! parameter files use (`config::PARAMETERS`), so the README cannot drift from the code:
//! `cargo run --example param_table`. tests/readme.rs checks the README holds it.

fn main() {
    print!("{}", hopper_actuator::params::table::markdown_table());
}
