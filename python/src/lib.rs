//! `hopper_actuator._native`: the physics core of hopper_actuator for Python (PyO3).
//!
//! Thin: every run is the Rust code path of the matching `hopper_sim` command or of the
//! engine, with the GIL released; the binding converts arguments and results only. The
//! Python package `hopper_actuator` (python/hopper_actuator/) re-exports what is here.

mod convert;
mod env;
mod params;
mod runs;
mod simulation;

use pyo3::prelude::*;

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<params::Params>()?;
    m.add_class::<runs::JumpResult>()?;
    m.add_class::<runs::HopsResult>()?;
    m.add_class::<simulation::Simulation>()?;
    m.add_class::<simulation::Snapshot>()?;
    m.add_class::<env::EnvCore>()?;
    m.add_function(wrap_pyfunction!(runs::jump, m)?)?;
    m.add_function(wrap_pyfunction!(runs::hops, m)?)?;
    m.add_function(wrap_pyfunction!(runs::optimize_precharge, m)?)?;
    m.add_function(wrap_pyfunction!(runs::sweep_grid, m)?)?;
    m.add_function(wrap_pyfunction!(runs::_time_rust_jump, m)?)?;
    m.add("PHASES", convert::PHASES.to_vec())?;
    let (volumes, precharges) = runs::sweep_defaults();
    m.add("SWEEP_VOLUMES", volumes)?;
    m.add("SWEEP_PRECHARGES", precharges)?;
    m.add(
        "END_REASONS",
        vec!["separation", "stroke_end", "valve_cutoff"],
    )?;
    Ok(())
}
