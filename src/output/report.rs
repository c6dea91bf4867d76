//! The text `hopper_sim` prints for a result, one `\n`-terminated line each (pressures in
//! bar, volumes in mL, lengths in mm for reading; SI otherwise).

use std::fmt::Write;
use std::path::Path;

use super::runs::Command;
use crate::params::actuator::ActuatorParams;
use crate::scenario::optimize::Optimum;
use crate::sim::leg::Target;
use crate::sim::outcome::Run;

/// Where a sampled trace went: its CSV file and sample rate (Hz).
#[derive(Debug, Clone, Copy)]
pub struct TraceFile<'a> {
    pub path: &'a Path,
    pub rate: f64,
}

fn text(f: impl FnOnce(&mut String) -> std::fmt::Result) -> String {
    let mut o = String::new();
    f(&mut o).expect("writing to a String cannot fail");
    o
}

/// `hopper_sim jump`: the paper's jump, its energy balance and peaks.
pub fn jump(r: &Run, trace: Option<TraceFile>) -> String {
    text(|o| {
        let s = r;
        let (h, acc) = (&r.hops[0], &r.accumulator);
        if acc.enabled {
            writeln!(
                o,
                "jump with a {:.1} mL accumulator at {:.2} bar",
                acc.volume * 1e6,
                acc.precharge_pressure / 1e5
            )?;
        } else {
            writeln!(o, "jump without accumulator")?;
        }
        writeln!(o, "  takeoff velocity   {:.4} m/s", h.takeoff_velocity)?;
        writeln!(
            o,
            "  kinetic energy     {:.2} J (work amplification {:.4}; without accumulator {:.2} J)",
            h.kinetic_energy,
            r.work_amplification(0),
            r.baseline_kinetic_energy.unwrap_or(f64::NAN)
        )?;
        writeln!(
            o,
            "  ended by           {} at {:.5} s, x = {:.2} mm",
            h.takeoff_reason.as_str(),
            h.takeoff_time,
            h.takeoff_extension * 1e3
        )?;
        if let Some(t) = s.accumulator_empty_time() {
            writeln!(
                o,
                "  accumulator empty  at {t:.5} s (held at most {:.3} mL of oil)",
                s.peak_oil_volume * 1e6
            )?;
        }
        let e = &s.energy;
        writeln!(o, "  supply energy      {:.2} J = throttling {:.2} + friction {:.2} + tank {:.2} + gas {:.2} + kinetic {:.2} J", e.supply, e.throttling, e.friction, e.tank, e.gas_stored, e.kinetic)?;
        if e.inlet_throttling != 0.0 || e.leakage != 0.0 || e.oil_compression != 0.0 {
            writeln!(
                o,
                "                     + accumulator inlet {:.2} + leakage {:.2} + oil compression {:.2} J",
                e.inlet_throttling, e.leakage, e.oil_compression
            )?;
        }
        writeln!(
            o,
            "  energy residual    {:.2e} J ({:.1e} of supply)",
            e.residual,
            e.residual / e.supply
        )?;
        writeln!(o, "  peak power         {:.1} W", h.peak_power)?;
        writeln!(
            o,
            "  peak pressures     A {:.1} bar, B {:.1} bar, gas {:.1} bar",
            h.peak_chamber_a_pressure / 1e5,
            h.peak_chamber_b_pressure / 1e5,
            h.peak_gas_pressure / 1e5
        )?;
        trace_line(o, r.trace.len(), trace)
    })
}

/// `hopper_sim jump --velocity/--auto-precharge`: the node's JumpResult for the command.
pub fn commanded(c: &Command, run: &Run, trace: Option<TraceFile>) -> String {
    text(|o| {
        let (h, acc) = (&run.hops[0], &run.accumulator);
        match c.velocity {
            Some(v) => writeln!(o, "jump to a takeoff velocity of {v:.4} m/s")?,
            None => writeln!(o, "jump at full effort")?,
        }
        writeln!(
            o,
            "  accumulator        {:.1} mL at {:.2} bar{}",
            acc.volume * 1e6,
            acc.precharge_pressure / 1e5,
            if c.auto_precharge {
                " (auto precharge)"
            } else {
                ""
            }
        )?;
        writeln!(o, "  takeoff velocity   {:.4} m/s", h.takeoff_velocity)?;
        writeln!(
            o,
            "  kinetic energy     {:.2} J (work amplification {:.4})",
            h.kinetic_energy,
            run.work_amplification(0)
        )?;
        writeln!(
            o,
            "  ended by           {} at {:.5} s, x = {:.2} mm",
            h.takeoff_reason.as_str(),
            h.takeoff_time,
            h.takeoff_extension * 1e3
        )?;
        writeln!(
            o,
            "  supply energy      {:.2} J (residual {:.2e} J)",
            h.supply_energy, run.energy.residual
        )?;
        if h.apex_height > 0.0 {
            writeln!(o, "  apex height        {:.2} mm", h.apex_height * 1e3)?;
        }
        trace_line(o, run.trace.len(), trace)
    })
}

/// `  trace  N samples at R Hz -> FILE` under a jump's lines.
fn trace_line(o: &mut String, samples: usize, trace: Option<TraceFile>) -> std::fmt::Result {
    match trace {
        Some(t) => writeln!(
            o,
            "  trace              {} samples at {} Hz -> {}",
            samples,
            t.rate,
            t.path.display()
        ),
        None => Ok(()),
    }
}

/// `hopper_sim hop`: a heading, a table row per hop and the run's energy.
/// `params` is the actuator it ran with, `auto_precharge` whether its precharge was picked.
pub fn hops(
    target: Target,
    (params, auto_precharge): (&ActuatorParams, bool),
    run: &Run,
    trace: Option<TraceFile>,
) -> String {
    text(|o| {
        writeln!(
            o,
            "{} hop(s) of the vertical leg, {}, {}{}",
            run.hops.len(),
            match target {
                Target::MaxEffort => "max effort".to_string(),
                Target::Velocity(v) => format!("takeoff velocity {v:.4} m/s"),
                Target::Height(h) => format!("apex height {:.1} mm", h * 1e3),
            },
            if crate::scenario::build::LegModel::of(params)
                == crate::scenario::build::LegModel::Compressible
            {
                "compressible model"
            } else {
                "paper fidelity"
            },
            if auto_precharge {
                format!(
                    ", precharge {:.2} bar",
                    params.accumulator.precharge_pressure / 1e5
                )
            } else {
                String::new()
            }
        )?;
        writeln!(
            o,
            "  hop  takeoff m/s  ended by      apex mm  supply J  landing peak N  back into gas J"
        )?;
        for h in &run.hops {
            writeln!(
                o,
                "  {:>3}  {:>11.4}  {:<12}  {:>7.2}  {:>8.1}  {:>14.0}  {:>15.2}",
                h.index,
                h.takeoff_velocity,
                h.takeoff_reason.as_str(),
                h.apex_height * 1e3,
                h.supply_energy,
                h.peak_landing_force.unwrap_or(0.0),
                h.landing_energy_recovered.unwrap_or(0.0)
            )?;
        }
        let e = &run.energy;
        writeln!(
            o,
            "  energy: supply {:.1} J, residual {:.2e} J; {:.3} s simulated",
            e.supply, e.residual, run.end_time
        )?;
        if let Some(t) = trace {
            writeln!(
                o,
                "  trace: {} samples at {} Hz -> {}",
                run.trace.len(),
                t.rate,
                t.path.display()
            )?;
        }
        Ok(())
    })
}

/// `hopper_sim optimize`: the optimal precharge for the optimum's volume.
pub fn optimum(o: &Optimum) -> String {
    text(|s| {
        writeln!(
            s,
            "optimal precharge for {:.1} mL: {:.2} bar",
            o.volume * 1e6,
            o.optimal_precharge / 1e5
        )?;
        writeln!(
            s,
            "  kinetic energy     {:.2} J ({:.4} m/s)",
            o.kinetic_energy, o.takeoff_velocity
        )?;
        writeln!(
            s,
            "  work amplification {:.4} (without accumulator {:.2} J)",
            o.work_amplification, o.baseline_kinetic_energy
        )?;
        writeln!(s, "  jumps simulated    {}", o.evaluations)
    })
}

/// `hopper_sim sweep --csv`: what went into the file.
pub fn sweep(points: usize, volumes: usize, precharges: usize, path: &Path) -> String {
    format!(
        "{points} points ({volumes} volumes x {precharges} precharges) -> {}\n",
        path.display()
    )
}
