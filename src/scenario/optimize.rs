//! Optimal precharge (bounded 1-D maximisation of the load's kinetic energy) and the
//! volume x precharge sweep of the paper's Fig. 3.

use rayon::prelude::*;
use serde::Serialize;

use crate::numerics::search::scan_golden_max;
use crate::params::actuator::ActuatorParams;
use crate::params::table::{spec, ParamSpec};
use crate::scenario::build::Build;
use crate::scenario::hop::baseline_kinetic_energy;
use crate::scenario::jump::run;
use crate::sim::options::SimOptions;
use crate::sim::outcome::EndReason;
use crate::sim::SimError;

/// Precharge search settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OptimizeOptions {
    /// Lowest precharge tried (Pa).
    pub min_precharge: f64,
    /// Highest precharge tried (Pa); capped just below the supply pressure.
    pub max_precharge: f64,
    /// Points of the coarse scan that brackets the optimum.
    pub scan_points: usize,
    /// Width of the final bracket (Pa).
    pub tolerance: f64,
}

impl Default for OptimizeOptions {
    fn default() -> Self {
        OptimizeOptions {
            min_precharge: 1e5,
            max_precharge: f64::INFINITY,
            scan_points: 32,
            tolerance: 1e3, // 0.01 bar
        }
    }
}

/// The best precharge for one accumulator volume.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Optimum {
    /// m^3
    pub volume: f64,
    /// Pa
    pub optimal_precharge: f64,
    /// J at the optimum
    pub kinetic_energy: f64,
    /// m/s at the optimum
    pub takeoff_velocity: f64,
    /// J without accumulator
    pub baseline_kinetic_energy: f64,
    pub work_amplification: f64,
    /// Jumps simulated to find it.
    pub evaluations: usize,
}

fn kinetic_energy(b: &Build, volume: f64, p0: f64) -> Result<(f64, f64), SimError> {
    let s = run(&b.with_params(&b.params().with_accumulator(volume, p0))?)?;
    Ok((s.hops[0].kinetic_energy, s.hops[0].takeoff_velocity))
}

/// Finds the precharge in [min, max] that maximises the load's kinetic energy for an
/// accumulator of `volume` (m^3): a coarse scan brackets the best point (the function has
/// a second, low-pressure hump, so a scan first), then golden-section search narrows the
/// bracket to `tolerance`.
pub fn optimal_precharge(
    base: &ActuatorParams,
    volume: f64,
    sim: &SimOptions,
    opts: &OptimizeOptions,
) -> Result<Optimum, SimError> {
    volume_spec().check(volume)?;
    // Only the takeoff is read: no trace, no peaks.
    let b = Build::actuator_only(base, sim)?.takeoff_only();
    let lo = opts.min_precharge.max(1.0);
    // At or above supply the accumulator never takes oil: no point searching there.
    let hi = opts.max_precharge.min(base.supply_pressure * (1.0 - 1e-9));
    let ordered = matches!(lo.partial_cmp(&hi), Some(std::cmp::Ordering::Less));
    if !ordered || opts.scan_points < 3 || opts.tolerance.is_nan() || opts.tolerance <= 0.0 {
        return Err(SimError::scenario(format!(
            "precharge search needs min < max (< supply), >= 3 scan points and tolerance > 0; got [{lo}, {hi}] Pa"
        )));
    }
    let (p_opt, _, mut evaluations) = scan_golden_max(
        |p| kinetic_energy(&b, volume, p).map(|(e, _)| e),
        lo,
        hi,
        opts.scan_points,
        opts.tolerance,
    )?;
    let (e_opt, v_opt) = kinetic_energy(&b, volume, p_opt)?;
    let baseline = baseline_kinetic_energy(&b)?;
    evaluations += 2;
    Ok(Optimum {
        volume,
        optimal_precharge: p_opt,
        kinetic_energy: e_opt,
        takeoff_velocity: v_opt,
        baseline_kinetic_energy: baseline,
        work_amplification: e_opt / baseline,
        evaluations,
    })
}

/// The table's entry of the accumulator volume (its range).
fn volume_spec() -> &'static ParamSpec {
    spec("accumulator.volume").expect("accumulator.volume is in the table")
}

/// One point of the Fig. 3 grid.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SweepPoint {
    /// m^3
    pub volume: f64,
    /// Pa
    pub precharge: f64,
    /// J
    pub kinetic_energy: f64,
    /// m/s
    pub takeoff_velocity: f64,
    pub work_amplification: f64,
    pub end_reason: EndReason,
    /// s
    pub separation_time: f64,
}

/// Kinetic energy over a volume x precharge grid (Fig. 3), in parallel across cores.
/// Rows come out volume-major, in the order given.
pub fn sweep(
    base: &ActuatorParams,
    volumes: &[f64],
    precharges: &[f64],
    sim: &SimOptions,
) -> Result<Vec<SweepPoint>, SimError> {
    // Only the takeoff is read: no trace, no peaks.
    let b = Build::actuator_only(base, sim)?.takeoff_only();
    let baseline = baseline_kinetic_energy(&b)?;
    let grid: Vec<(f64, f64)> = volumes
        .iter()
        .flat_map(|&v| precharges.iter().map(move |&p| (v, p)))
        .collect();
    grid.par_iter()
        .with_min_len(16)
        .map(|&(volume, precharge)| {
            let s = run(&b.with_params(&base.with_accumulator(volume, precharge))?)?;
            Ok(SweepPoint {
                volume,
                precharge,
                kinetic_energy: s.hops[0].kinetic_energy,
                takeoff_velocity: s.hops[0].takeoff_velocity,
                work_amplification: s.hops[0].kinetic_energy / baseline,
                end_reason: s.hops[0].takeoff_reason,
                separation_time: s.hops[0].takeoff_time,
            })
        })
        .collect()
}

/// What the best precharge is for a commanded motion.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MotionOptimum {
    /// Pa
    pub precharge: f64,
    /// Max effort: the largest takeoff kinetic energy (J). Target modes: the supply energy
    /// (J) of the cheapest precharge that still reaches the target.
    pub objective: f64,
    pub evaluations: usize,
}

/// The precharge for a commanded motion of the leg: for max effort the one that gives the
/// most takeoff energy; for a target velocity or height the one that reaches it with the
/// least supply energy (precharges that cannot reach it are skipped). Same scan + golden
/// section as [`optimal_precharge`], over one hop.
pub fn optimal_precharge_for_motion(
    base: &ActuatorParams,
    leg: &crate::params::leg::LegParams,
    target: crate::sim::leg::Target,
    sim: &SimOptions,
    opts: &OptimizeOptions,
) -> Result<MotionOptimum, SimError> {
    use crate::scenario::hop::simulate_hops;
    use crate::sim::leg::Target;
    // Only takeoffs, apexes and energies are read: no trace, no peaks.
    let sim = *Build::new(base, leg, sim)?.takeoff_only().opts();
    let volume = base.accumulator.volume;
    // Score to maximise; unreachable targets score -inf.
    let score = |p0: f64| -> Result<f64, SimError> {
        let run = match simulate_hops(&base.with_accumulator(volume, p0), leg, target, 1, &sim) {
            Ok(r) => r,
            // Too low a precharge to lift the body at all: not a candidate.
            Err(SimError::NoMotion(_)) => return Ok(f64::NEG_INFINITY),
            Err(e) => return Err(e),
        };
        let h = &run.hops[0];
        Ok(match target {
            Target::MaxEffort => h.kinetic_energy,
            Target::Velocity(v) if h.takeoff_velocity < v * (1.0 - 1e-9) => f64::NEG_INFINITY,
            Target::Height(z) if h.apex_height < z * (1.0 - 1e-9) => f64::NEG_INFINITY,
            _ => -h.supply_energy,
        })
    };
    let lo = opts.min_precharge.max(1.0);
    let hi = opts.max_precharge.min(base.supply_pressure * (1.0 - 1e-9));
    let (p, s, evaluations) = scan_golden_max(score, lo, hi, opts.scan_points, opts.tolerance)?;
    if s == f64::NEG_INFINITY {
        return Err(SimError::scenario(
            "no precharge reaches the target with these settings",
        ));
    }
    Ok(MotionOptimum {
        precharge: p,
        objective: match target {
            Target::MaxEffort => s,
            _ => -s,
        },
        evaluations,
    })
}

/// [`optimal_precharge`] for the leg as mounted: horizontal is the paper's optimum;
/// vertical maximises the first hop's takeoff energy against gravity.
pub fn optimal_precharge_for_leg(
    base: &ActuatorParams,
    leg: &crate::params::leg::LegParams,
    volume: f64,
    sim: &SimOptions,
    opts: &OptimizeOptions,
) -> Result<Optimum, SimError> {
    use crate::params::leg::Orientation;
    use crate::scenario::hop::simulate_hops;
    use crate::sim::leg::Target;
    if leg.orientation == Orientation::Horizontal {
        return optimal_precharge(base, volume, sim, opts);
    }
    // Only takeoffs, apexes and energies are read: no trace, no peaks.
    let b = Build::new(base, leg, sim)?.takeoff_only();
    let sim = *b.opts();
    let with_volume = base.with_accumulator(volume, base.accumulator.precharge_pressure);
    let best = optimal_precharge_for_motion(&with_volume, leg, Target::MaxEffort, &sim, opts)?;
    let hop =
        |p: &ActuatorParams| simulate_hops(p, leg, Target::MaxEffort, 1, &sim).map(|r| r.hops[0]);
    let at_best = hop(&base.with_accumulator(volume, best.precharge))?;
    let baseline = baseline_kinetic_energy(&b)?;
    Ok(Optimum {
        volume,
        optimal_precharge: best.precharge,
        kinetic_energy: at_best.kinetic_energy,
        takeoff_velocity: at_best.takeoff_velocity,
        baseline_kinetic_energy: baseline,
        work_amplification: at_best.kinetic_energy / baseline,
        evaluations: best.evaluations + 2,
    })
}
