//! The leg's command targets and its safe stop's run to rest. What a run produces (the
//! run record: its hops, trace, energy audit and events) is in [`super::outcome`].

use super::hybrid::Peaks;
use super::outcome::HopSample;

/// What the command asks for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Target {
    /// The paper's jump: valve open until the load leaves.
    MaxEffort,
    /// Takeoff velocity (m/s).
    Velocity(f64),
    /// Apex height above the takeoff point (m), vertical leg only.
    Height(f64),
}

/// The safe stop `stop` applied to `sim` now, then the run to its end (one cutoff,
/// flight and landing at most: within `opts.max_time`), and the state it ends in (at
/// rest) added to the trace after the last grid sample.
pub(crate) fn finish_stop<M, S, const N: usize, const K: usize>(
    sim: &mut super::driver::Simulation<M, S, N, K>,
    rec: &mut super::driver::Record<M, N, K>,
    opts: &super::options::SimOptions,
    stop: impl FnOnce(
        &M,
        f64,
        &mut nalgebra::SVector<f64, N>,
        &mut M::Ctx,
        &Peaks,
        &mut Vec<M::Report>,
    ) -> super::hybrid::Transition,
) -> Result<(), super::SimError>
where
    M: super::hybrid::HybridModel<N, K, Sample = HopSample> + Clone,
    S: crate::numerics::stepper::StepControl<N>
        + for<'a> crate::numerics::stepper::Stepper<N, super::driver::Frozen<'a, M, N, K>>,
{
    let t_end = sim.time() + opts.max_time;
    let status = sim.intervene(rec, stop);
    if status != super::driver::Status::Ended
        && sim.advance(t_end, rec, |_| false)? != super::driver::Status::Ended
    {
        return Err(super::SimError::Timeout(t_end));
    }
    if opts.sample_rate.is_some()
        && rec
            .samples
            .last()
            .is_some_and(|s| s.sample.time < sim.time())
    {
        rec.samples.push(sim.sample_now());
    }
    Ok(())
}
