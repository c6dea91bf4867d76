//! The hybrid model trait: what a model of the actuator (and its leg) tells the one
//! event-driven driver ([`crate::sim::driver::Simulation`]).
//!
//! A model is a set of smooth phases. Its continuous state `y` (fixed size N, the energy
//! integrals included) moves by `rhs`; its discrete state (`Ctx`: phase, accumulator
//! mode, valve command, the controller's flags and the hop's bookkeeping) changes only
//! at events. Each event kind has its own slot in `events`: slot k is `EVENTS[k]` in
//! every phase, and a kind that is not armed in the current phase returns a positive
//! constant, so no integer changes meaning by phase.

use nalgebra::SVector;

use super::SimError;

type V<const N: usize> = SVector<f64, N>;

/// Quantities whose maxima the driver tracks on the dense output (see
/// [`super::peaks`]): the slot of each.
pub mod peak {
    /// Hydraulic power F*v (W).
    pub const POWER: usize = 0;
    /// Chamber A pressure (Pa).
    pub const P_A: usize = 1;
    /// Chamber B pressure (Pa).
    pub const P_B: usize = 2;
    /// Gas pressure (Pa).
    pub const P_GAS: usize = 3;
    /// Oil held by the accumulator (m^3).
    pub const OIL: usize = 4;
    /// Leg force while landing (N).
    pub const LEG_FORCE: usize = 5;
    /// Number of slots.
    pub const COUNT: usize = 6;
}

/// Running maxima, one per [`peak`] slot.
pub type Peaks = [f64; peak::COUNT];

/// What an event does to the run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Transition {
    /// Keep integrating (the stepper restarts: the right-hand side may have changed).
    Continue,
    /// The run is over.
    End,
}

/// A hybrid model of N continuous states with K event kinds.
pub trait HybridModel<const N: usize, const K: usize> {
    /// The discrete state.
    type Ctx: Clone + std::fmt::Debug;
    /// The event kinds.
    type Event: Copy + Eq + std::fmt::Debug;
    /// The algebraic quantities at a state (pressures, flows, forces, powers).
    type Outputs: Copy + Default + std::fmt::Debug;
    /// One trace sample.
    type Sample: Clone + std::fmt::Debug;
    /// What an event reports to the caller (a takeoff, a finished hop, a switch).
    type Report: Clone + std::fmt::Debug;

    /// Slot k of [`HybridModel::events`] is `EVENTS[k]`; when two events fall at the same
    /// time the lower slot is handled first.
    const EVENTS: [Self::Event; K];

    fn outputs(&self, y: &V<N>, ctx: &Self::Ctx) -> Self::Outputs;

    /// [`HybridModel::outputs`] written into `out` (the driver's cache of the last
    /// evaluation): a model with large outputs builds them there instead of copying.
    #[inline]
    fn outputs_into(&self, y: &V<N>, ctx: &Self::Ctx, out: &mut Self::Outputs) {
        *out = self.outputs(y, ctx);
    }

    /// dy/dt at y, with `o = outputs(y, ctx)`.
    fn rhs(&self, y: &V<N>, o: &Self::Outputs, ctx: &Self::Ctx) -> V<N>;

    /// The event functions: each fires when it falls from > 0 to <= 0.
    fn events(&self, y: &V<N>, o: &Self::Outputs, ctx: &Self::Ctx) -> [f64; K];

    /// Acts on `event` located at (t, y): may map y (a reset: an impact, a clamp to the
    /// stop) and change the discrete state; `peaks` are the running maxima, which a new
    /// push or landing may restart. What the caller should hear of goes to `reports`.
    fn on_event(
        &self,
        event: Self::Event,
        t: f64,
        y: &mut V<N>,
        ctx: &mut Self::Ctx,
        peaks: &mut Peaks,
        reports: &mut Vec<Self::Report>,
    ) -> Result<Transition, SimError>;

    /// Called after each accepted step, at its end (cut at the event, if any), to latch
    /// flags that arm events. Returns true when an event function changed.
    fn after_step(&self, _y: &V<N>, _o: &Self::Outputs, _ctx: &mut Self::Ctx) -> bool {
        false
    }

    fn sample(&self, t: f64, y: &V<N>, o: &Self::Outputs, ctx: &Self::Ctx) -> Self::Sample;

    /// The [`peak`] quantities at y; `f64::NEG_INFINITY` for one not tracked in this
    /// phase.
    fn peak_quantities(&self, y: &V<N>, o: &Self::Outputs, ctx: &Self::Ctx) -> Peaks;

    /// The [`peak`] quantities' time derivatives at y moving along `dy` (= dy/dt there),
    /// with `o = outputs(y, ctx)`; 0 for a slot not tracked. With them the driver looks
    /// for a maximum inside a step only where the ends' values and slopes say there is
    /// one ([`super::peaks::interior_maximum`]); `None` (the default, or a phase whose
    /// quantities have no cheap derivative): it probes every step.
    fn peak_rates(
        &self,
        _y: &V<N>,
        _o: &Self::Outputs,
        _dy: &V<N>,
        _ctx: &Self::Ctx,
    ) -> Option<Peaks> {
        None
    }

    /// Whether the model reports any peak (false: the driver searches none).
    const TRACKS_PEAKS: bool = true;

    /// [`HybridModel::peak_quantities`] at y alone, for the driver's probes inside a
    /// step. A model whose peaks need less than all its outputs computes them here, to
    /// the same bits.
    fn peak_quantities_at(&self, y: &V<N>, ctx: &Self::Ctx) -> Peaks {
        self.peak_quantities(y, &self.outputs(y, ctx), ctx)
    }

    /// Puts the valve under external command (`Some(u)`, u in [-1, 1]) or gives it back
    /// to the model's own controller (`None`). Returns true when the right-hand side
    /// changed (the driver then restarts its stepper).
    fn set_valve(&self, y: &V<N>, ctx: &mut Self::Ctx, u: Option<f64>) -> bool;
}

/// A hybrid model whose stiff solver needs the Jacobian's first D columns.
pub trait HybridJacobian<const N: usize, const K: usize, const D: usize>:
    HybridModel<N, K>
{
    /// df/dy at y, with `o = outputs(y, ctx)`.
    fn jacobian(
        &self,
        y: &V<N>,
        o: &Self::Outputs,
        ctx: &Self::Ctx,
    ) -> nalgebra::SMatrix<f64, N, D>;
}
