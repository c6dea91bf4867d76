//! The seal friction and gas heat exchange components on the default 40 mL / 92.3 bar
//! jump (compressible model, otherwise default settings): takeoff velocity, kinetic
//! energy, work amplification and the energy each books.
//! `cargo run --release --example components_table`

use hopper_actuator::params::actuator::ActuatorParams;
use hopper_actuator::params::fidelity::FidelityParams;
use hopper_actuator::scenario::jump::simulate_with_baseline;
use hopper_actuator::sim::options::SimOptions;

fn main() {
    let opts = SimOptions {
        rtol: 1e-8,
        stiff_rtol: 1e-8,
        ..SimOptions::default()
    };
    let base = ActuatorParams {
        fidelity: FidelityParams::compressible(),
        ..ActuatorParams::default()
    };
    let mut cases: Vec<(String, ActuatorParams)> = vec![("compressible".into(), base)];
    for tau in [0.5, 2.0, 10.0] {
        let mut p = base;
        p.accumulator.thermal_time_constant = tau;
        cases.push((format!("heat tau = {tau} s"), p));
    }
    let mut iso = base;
    iso.accumulator.polytropic_index = 1.0;
    cases.push(("isothermal polytrope n = 1".into(), iso));
    for (fc, fst) in [(50.0, 0.0), (50.0, 25.0), (200.0, 0.0), (200.0, 100.0)] {
        let mut p = base;
        p.cylinder.coulomb_friction = fc;
        p.cylinder.stribeck_friction = fst;
        cases.push((format!("seal F_c = {fc} N, F_st = {fst} N"), p));
    }
    println!(
        "{:<34} {:>9} {:>9} {:>7} {:>9} {:>9} {:>9} {:>10} {:>9}",
        "case",
        "v (m/s)",
        "KE (J)",
        "amp",
        "seal (J)",
        "heat (J)",
        "gas (J)",
        "x_sep (mm)",
        "resid/sup"
    );
    for (name, p) in cases {
        let r = simulate_with_baseline(&p, &opts).unwrap();
        let s = &r;
        println!(
            "{:<34} {:>9.5} {:>9.3} {:>7.4} {:>9.3} {:>9.3} {:>9.3} {:>10.3} {:>9.1e}",
            name,
            s.hops[0].takeoff_velocity,
            s.hops[0].kinetic_energy,
            r.work_amplification(0),
            s.energy.seal_friction,
            s.energy.gas_heat,
            s.energy.gas_stored,
            s.hops[0].takeoff_extension * 1e3,
            s.energy.residual / s.energy.supply
        );
    }
}
