//! The README's figure of FMPy's run of the FMU beside `hopper_sim`'s: reads the CSV that
//! launch_scripts/plot_fmu.py wrote from `fmpy.simulate_fmu` (columns time, velocity, p_a,
//! p_gas in SI) and draws it over the engine's own 40 mL jump (`hopper_sim jump`'s trace).
//!
//!     cargo run --release -p hopper_actuator_fmu --example fmu_vs_sim -- FMPY.csv OUT.png

use std::path::PathBuf;

use hopper_actuator::output::plot::{line_chart, Series};
use hopper_actuator::params::actuator::ActuatorParams;
use hopper_actuator::scenario::jump::simulate;
use hopper_actuator::sim::options::SimOptions;

fn main() -> Result<(), String> {
    let args: Vec<PathBuf> = std::env::args_os().skip(1).map(PathBuf::from).collect();
    let [csv, out] = args.as_slice() else {
        return Err("usage: fmu_vs_sim FMPY.csv OUT.png".into());
    };
    let text = std::fs::read_to_string(csv).map_err(|e| format!("{}: {e}", csv.display()))?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or("").split(',').collect();
    let col = |name: &str| {
        header
            .iter()
            .position(|h| h.trim() == name)
            .ok_or(format!("no column {name} in {}", csv.display()))
    };
    let (t, v, pa, pg) = (col("time")?, col("velocity")?, col("p_a")?, col("p_gas")?);
    let mut fmu = (Vec::new(), Vec::new(), Vec::new());
    for l in lines {
        let f: Vec<f64> = l
            .split(',')
            .map(|x| x.trim().parse().unwrap_or(f64::NAN))
            .collect();
        // Velocity in m/s, pressures in 100 bar, on one axis.
        fmu.0.push((1e3 * f[t], f[v]));
        fmu.1.push((1e3 * f[t], f[pa] * 1e-7));
        fmu.2.push((1e3 * f[t], f[pg] * 1e-7));
    }
    let t_end = fmu.0.last().map_or(0.0, |p| p.0);
    let jump = simulate(
        &ActuatorParams::default(),
        &SimOptions::default().with_rate(1e4),
    )
    .map_err(|e| e.to_string())?;
    let sim = |f: fn(&hopper_actuator::sim::outcome::Sample) -> f64| -> Vec<(f64, f64)> {
        let mut p: Vec<(f64, f64)> = jump
            .trace
            .iter()
            .map(|s| (1e3 * s.sample.time, f(&s.sample)))
            .collect();
        // After the separation the load keeps its takeoff velocity (the FMU holds it).
        if let Some(&(te, ve)) = p.last() {
            p.push((t_end.max(te), ve));
        }
        p
    };
    let series = vec![
        Series::new("hopper_sim: load velocity (m/s)", sim(|s| s.velocity)),
        Series::new("hopper_sim: p_a (100 bar)", sim(|s| s.p_a * 1e-7)),
        Series::new("hopper_sim: p_gas (100 bar)", sim(|s| s.p_gas * 1e-7)),
        Series::new("FMPy, FMU at 1 ms steps: velocity", fmu.0).dashed(),
        Series::new("FMPy, FMU at 1 ms steps: p_a", fmu.1).dashed(),
        Series::new("FMPy, FMU at 1 ms steps: p_gas", fmu.2).dashed(),
    ];
    line_chart(
        out,
        "40 mL / 92.3 bar jump: HopperActuator.fmu through FMPy vs hopper_sim",
        "time (ms)",
        "velocity (m/s), pressure (100 bar)",
        &series,
    )
}
