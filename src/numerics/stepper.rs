//! What the event-driven driver ([`crate::sim`]) needs from a one-step method, so the
//! paper model (DOP853) and the compressible model (RODAS3) run in the same loop:
//! - [`Ode`]: an autonomous right-hand side dy/dt = f(y) (the hybrid model with its
//!   discrete state frozen for the step), and [`Jacobian`] for the methods that need
//!   df/dy;
//! - [`Stepper`]: one accepted step no further than a given time, restarted after a
//!   discontinuity;
//! - [`DenseStep`]: the accepted step with its continuous extension, on which events
//!   are located, samples are taken and peaks are searched.

use nalgebra::{SMatrix, SVector};

type V<const N: usize> = SVector<f64, N>;

/// The integrator could not make progress.
#[derive(Debug, Clone, PartialEq)]
pub struct StepFailure {
    pub t: f64,
    pub h: f64,
}

/// An autonomous right-hand side.
pub trait Ode<const N: usize> {
    fn rhs(&self, y: &V<N>) -> V<N>;

    /// f at a state a step ends on (or starts from, after a restart): the same value as
    /// [`Ode::rhs`]; an implementation may keep what it computed there for the caller
    /// (the driver's outputs cache), which the inner stages need not pay for.
    #[inline]
    fn rhs_end(&self, y: &V<N>) -> V<N> {
        self.rhs(y)
    }
}

/// The right-hand side as the steppers call it: [`StageFn::stage`] at inner stages and
/// trial points, [`StageFn::end`] at the state a step ends on (and at the start after a
/// restart). A closure `FnMut(t, &y) -> f` is both.
pub trait StageFn<const N: usize> {
    fn stage(&mut self, t: f64, y: &V<N>) -> V<N>;
    #[inline]
    fn end(&mut self, t: f64, y: &V<N>) -> V<N> {
        self.stage(t, y)
    }
}

impl<const N: usize, F: FnMut(f64, &V<N>) -> V<N>> StageFn<N> for F {
    #[inline]
    fn stage(&mut self, t: f64, y: &V<N>) -> V<N> {
        self(t, y)
    }
}

/// An [`Ode`] as the steppers' [`StageFn`].
pub(crate) struct Stages<'a, P: ?Sized>(pub(crate) &'a P);

impl<const N: usize, P: Ode<N> + ?Sized> StageFn<N> for Stages<'_, P> {
    #[inline]
    fn stage(&mut self, _t: f64, y: &V<N>) -> V<N> {
        self.0.rhs(y)
    }
    #[inline]
    fn end(&mut self, _t: f64, y: &V<N>) -> V<N> {
        self.0.rhs_end(y)
    }
}

/// The Jacobian's first `D` columns (the dynamic states; the energy integrals after
/// them feed nothing back).
pub trait Jacobian<const N: usize, const D: usize>: Ode<N> {
    /// df/dy at y, f0 = f(y).
    fn jacobian(&self, y: &V<N>, f0: &V<N>) -> SMatrix<f64, N, D>;
}

/// An accepted step and its dense output on [t0, t1].
pub trait DenseStep<const N: usize>: Clone {
    fn t0(&self) -> f64;
    fn t1(&self) -> f64;
    fn y0(&self) -> &V<N>;
    fn y1(&self) -> &V<N>;
    /// dy/dt at the step's start and end: the dense output's own slopes there (both
    /// methods' interpolants match f at their ends).
    fn f0(&self) -> &V<N>;
    fn f1(&self) -> &V<N>;
    /// State at t in [t0, t1].
    fn eval(&self, t: f64) -> V<N>;
    /// The state at `t`, exactly y1 at or past the step's end.
    fn truncated_state(&self, t: f64) -> V<N> {
        if t >= self.t1() {
            *self.y1()
        } else {
            self.eval(t)
        }
    }
}

/// A one-step method with step-size control, on problems of type `P`.
pub trait Stepper<const N: usize, P: ?Sized>: StepControl<N> {
    /// One accepted step from (t, y), no further than `t_end`.
    fn step(&mut self, p: &P, t: f64, y: &V<N>, t_end: f64) -> Result<Self::Step, StepFailure>;

    /// Makes `step`'s dense output before [`DenseStep::eval`] is called on it, for a
    /// method whose continuous extension costs evaluations of its own (DOP853); the
    /// others have theirs with every step, and do nothing here.
    #[inline]
    fn make_dense(&mut self, _p: &P, _step: &Self::Step) {}
}

/// What a stepper is apart from the problem it steps.
pub trait StepControl<const N: usize>: Clone {
    type Step: DenseStep<N>;
    /// Whether a step's dense output costs evaluations of its own and is made only on
    /// demand ([`Stepper::make_dense`]); the driver then tracks which steps need it.
    const LAZY_DENSE: bool = false;
    /// Forget what carries over from the last step (after any discontinuity).
    fn reset(&mut self);
    /// Steps accepted so far.
    fn accepted(&self) -> usize;
    /// The step size the next call starts from.
    fn next_step_size(&self) -> f64;
}
