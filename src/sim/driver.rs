//! The one event-driven driver: steps any [`HybridModel`] with any [`Stepper`], locates
//! its events on the dense output (to [`EVENT_TIME_TOL`]), samples it on a uniform grid,
//! tracks its peaks on the interpolant, and can be advanced by any interval, snapshot and
//! restored.

use std::cell::RefCell;

use nalgebra::SVector;

use super::hybrid::{HybridJacobian, HybridModel, Peaks, Transition};
use super::{peaks, SimError, EVENT_TIME_TOL};
use crate::numerics::control::SampleGrid;
use crate::numerics::events::{crossing_possible, earliest_crossing};
use crate::numerics::stepper::{DenseStep, Jacobian, Ode, StepControl, Stepper};

type V<const N: usize> = SVector<f64, N>;

/// Most events between two reports before the run is declared chattering.
pub const MAX_EVENTS: usize = 10_000;

/// The state and outputs of the last right-hand side evaluation: both steppers end a step
/// with f(y1), so the step's events, peaks and the next step's Jacobian reuse its outputs.
/// A `RefCell`, not a `Cell`: the outputs are written and compared in place (a `Cell`
/// copies the whole pair out and in at every evaluation).
/// The state starts as NaN, which equals no state.
type LastOutputs<O, const N: usize> = RefCell<(V<N>, O)>;

/// Whether two states are the same bits: the cache's key. Branch-free (the bits' XORs
/// ORed together, which vectorizes): an array's `==` stops at the first difference,
/// one compare and two branches per component (~4x the cost at N = 19), and nalgebra's
/// walks an iterator. Stricter than `==` only for -0 against +0 (a miss: the outputs
/// are computed again, to the same values). The cache's NaN start is never compared:
/// every step evaluates f before it reads the cache.
#[inline]
fn same_bits<const N: usize>(a: &V<N>, b: &V<N>) -> bool {
    let (a, b) = (&a.data.0[0], &b.data.0[0]);
    let mut acc = 0u64;
    for i in 0..N {
        acc |= a[i].to_bits() ^ b[i].to_bits();
    }
    acc == 0
}

/// A model with its discrete state frozen for one step: the stepper's ODE.
pub struct Frozen<'a, M: HybridModel<N, K>, const N: usize, const K: usize> {
    pub model: &'a M,
    pub ctx: &'a M::Ctx,
    last: &'a LastOutputs<M::Outputs, N>,
}

impl<M: HybridModel<N, K>, const N: usize, const K: usize> Ode<N> for Frozen<'_, M, N, K> {
    /// An inner stage: its outputs stay local (nothing reads them again).
    #[inline]
    fn rhs(&self, y: &V<N>) -> V<N> {
        let o = self.model.outputs(y, self.ctx);
        self.model.rhs(y, &o, self.ctx)
    }

    /// A step's end (or start): its outputs go to the cache, for the step's events,
    /// peaks and latches and the next step's Jacobian.
    #[inline]
    fn rhs_end(&self, y: &V<N>) -> V<N> {
        // The outputs are computed straight into the cache (a local and a move into the
        // cell copied them twice; see `HybridModel::outputs_into`).
        let mut last = self.last.borrow_mut();
        self.model.outputs_into(y, self.ctx, &mut last.1);
        last.0 = *y;
        self.model.rhs(y, &last.1, self.ctx)
    }
}

impl<M: HybridJacobian<N, K, D>, const N: usize, const K: usize, const D: usize> Jacobian<N, D>
    for Frozen<'_, M, N, K>
{
    #[inline]
    fn jacobian(&self, y: &V<N>, _f0: &V<N>) -> nalgebra::SMatrix<f64, N, D> {
        // The cached outputs by reference (no copy of them).
        let last = self.last.borrow();
        if same_bits(&last.0, y) {
            return self.model.jacobian(y, &last.1, self.ctx);
        }
        drop(last);
        self.model
            .jacobian(y, &self.model.outputs(y, self.ctx), self.ctx)
    }
}

/// A step end's event functions, peak quantities and the quantities' rates (if known).
type EndValues<const K: usize> = ([f64; K], Peaks, Option<Peaks>);

/// A located event.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EventAt<E> {
    /// s
    pub time: f64,
    pub event: E,
}

/// What happened in an interval: appended to by [`Simulation::advance`].
#[derive(Debug, Clone)]
pub struct Record<M: HybridModel<N, K>, const N: usize, const K: usize> {
    pub samples: Vec<M::Sample>,
    pub events: Vec<EventAt<M::Event>>,
    pub reports: Vec<M::Report>,
}

impl<M: HybridModel<N, K>, const N: usize, const K: usize> Default for Record<M, N, K> {
    fn default() -> Self {
        Record {
            samples: Vec::new(),
            events: Vec::new(),
            reports: Vec::new(),
        }
    }
}

/// Where an advance stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Status {
    /// At the requested time.
    Reached,
    /// At a report the caller asked to stop at.
    Stopped,
    /// The run is over; it cannot be advanced further.
    Ended,
}

/// A steppable hybrid simulation. `Clone` is its snapshot: a clone continues
/// bit-identically to the original.
#[derive(Debug, Clone)]
pub struct Simulation<M: HybridModel<N, K>, S, const N: usize, const K: usize> {
    model: M,
    t: f64,
    y: V<N>,
    ctx: M::Ctx,
    stepper: S,
    grid: Option<SampleGrid>,
    peaks: Peaks,
    /// The event functions, peak quantities and their rates at the current state, while
    /// the last step's end values still hold (no event, no flag or input changed since).
    /// (A flag beside the values, not an `Option`: the values are written in place at
    /// every step's end, where a whole `Some(..)` moved through `memcpy`.)
    prev: EndValues<K>,
    prev_valid: bool,
    last: LastOutputs<M::Outputs, N>,
    events_since_report: usize,
    started: bool,
    ended: bool,
    /// Whether the peaks are searched ([`Simulation::without_peaks`]).
    track_peaks: bool,
    /// Whether the model's peak rates spare the search of steps without an inner
    /// maximum ([`Simulation::probe_every_step`]).
    gate_peaks: bool,
}

impl<M, S, const N: usize, const K: usize> Simulation<M, S, N, K>
where
    M: HybridModel<N, K> + Clone,
    S: StepControl<N> + for<'a> Stepper<N, Frozen<'a, M, N, K>>,
{
    /// A run from (y, ctx) at t = 0, sampled at `sample_rate` (Hz; `None`: no trace).
    pub fn new(model: M, y: V<N>, ctx: M::Ctx, stepper: S, sample_rate: Option<f64>) -> Self {
        let o = model.outputs(&y, &ctx);
        let mut p = [0.0; super::hybrid::peak::COUNT];
        peaks::raise(&mut p, &model.peak_quantities(&y, &o, &ctx));
        Simulation {
            model,
            t: 0.0,
            y,
            ctx,
            stepper,
            grid: SampleGrid::new(sample_rate),
            peaks: p,
            prev: (
                [0.0; K],
                [f64::NEG_INFINITY; super::hybrid::peak::COUNT],
                None,
            ),
            prev_valid: false,
            last: RefCell::new((V::from_element(f64::NAN), M::Outputs::default())),
            events_since_report: 0,
            started: false,
            ended: false,
            track_peaks: M::TRACKS_PEAKS,
            gate_peaks: true,
        }
    }

    pub fn model(&self) -> &M {
        &self.model
    }
    /// s
    pub fn time(&self) -> f64 {
        self.t
    }
    pub fn state(&self) -> &V<N> {
        &self.y
    }
    pub fn ctx(&self) -> &M::Ctx {
        &self.ctx
    }
    pub fn peaks(&self) -> &Peaks {
        &self.peaks
    }
    pub fn ended(&self) -> bool {
        self.ended
    }
    /// Accepted steps so far.
    pub fn steps(&self) -> usize {
        self.stepper.accepted()
    }
    pub fn outputs(&self) -> M::Outputs {
        self.model.outputs(&self.y, &self.ctx)
    }
    /// A sample of the current state.
    pub fn sample_now(&self) -> M::Sample {
        let o = self.outputs();
        self.model.sample(self.t, &self.y, &o, &self.ctx)
    }

    /// A copy to continue from later ([`Simulation::restore`]).
    pub fn snapshot(&self) -> Self {
        self.clone()
    }
    pub fn restore(&mut self, snapshot: &Self) {
        *self = snapshot.clone();
    }

    /// The stepper (its tolerances, its counters).
    pub fn stepper_mut(&mut self) -> &mut S {
        &mut self.stepper
    }

    /// Searches no peaks from now on: they keep their values so far (a run that reads
    /// only its takeoff).
    pub fn without_peaks(&mut self) {
        self.track_peaks = false;
    }

    /// Searches every step for a peak inside it, as if the model had no peak rates: the
    /// reference the rate gate is tested against (the same peaks, more probes).
    pub fn probe_every_step(&mut self) {
        self.gate_peaks = false;
    }

    /// Records no trace from now on (a controller's trial run).
    pub fn without_trace(&mut self) {
        self.grid = None;
        self.started = true;
    }

    /// Continues from (t, y) instead of the current state, with the discrete state
    /// changed by `f`: a point inside a step recorded by [`Simulation::advance_observed`]
    /// on a snapshot taken at that step's start.
    pub fn resume_at(&mut self, t: f64, y: V<N>, f: impl FnOnce(&M, &mut M::Ctx)) {
        self.t = t;
        self.y = y;
        f(&self.model, &mut self.ctx);
        self.prev_valid = false;
        self.stepper.reset();
    }

    /// Changes the discrete state from outside (a controller's decision between two
    /// advances); the stepper restarts.
    pub fn edit(&mut self, f: impl FnOnce(&M, &mut V<N>, &mut M::Ctx)) {
        f(&self.model, &mut self.y, &mut self.ctx);
        self.prev_valid = false;
        self.stepper.reset();
    }

    /// Sets the valve under external command (`Some(u)`) or back to the model's own
    /// controller (`None`), from now on.
    pub fn set_valve(&mut self, u: Option<f64>) {
        if self.model.set_valve(&self.y, &mut self.ctx, u) {
            self.prev_valid = false;
            self.stepper.reset();
        }
    }

    /// Applies a discrete decision at the current time through the model, with the run's
    /// peaks and reports as an event handler has them (a controller's safe stop between
    /// two advances); the stepper restarts. `End` ends the run.
    pub fn intervene(
        &mut self,
        rec: &mut Record<M, N, K>,
        f: impl FnOnce(&M, f64, &mut V<N>, &mut M::Ctx, &Peaks, &mut Vec<M::Report>) -> Transition,
    ) -> Status {
        if self.ended {
            return Status::Ended;
        }
        let flow = f(
            &self.model,
            self.t,
            &mut self.y,
            &mut self.ctx,
            &self.peaks,
            &mut rec.reports,
        );
        self.prev_valid = false;
        self.stepper.reset();
        if flow == Transition::End {
            self.ended = true;
            return Status::Ended;
        }
        Status::Reached
    }

    /// Advances to `t_target` with the valve under external command `u` (or the model's
    /// controller with `None`), and returns what happened on the way.
    pub fn advance_to(
        &mut self,
        t_target: f64,
        u: Option<f64>,
    ) -> Result<(Status, Record<M, N, K>), SimError> {
        self.set_valve(u);
        let mut rec = Record::default();
        let status = self.advance(t_target, &mut rec, |_| false)?;
        Ok((status, rec))
    }

    /// Runs to the end (the run-to-completion calls are this loop): what happened, or a
    /// timeout when the run has not ended by `t_limit`.
    pub fn run(&mut self, t_limit: f64) -> Result<Record<M, N, K>, SimError> {
        let mut rec = Record::default();
        if self.advance(t_limit, &mut rec, |_| false)? != Status::Ended {
            return Err(SimError::Timeout(t_limit));
        }
        Ok(rec)
    }

    /// Advances to `t_target`, or to the first report for which `stop` says true, or to
    /// the end of the run, appending samples, events and reports to `rec`.
    pub fn advance(
        &mut self,
        t_target: f64,
        rec: &mut Record<M, N, K>,
        stop: impl FnMut(&M::Report) -> bool,
    ) -> Result<Status, SimError> {
        self.advance_inner(t_target, rec, stop, |_, _, _| {}, false)
    }

    /// [`Simulation::advance`], handing every accepted step to `on_step` with the
    /// simulation as it was at the step's start and the time the step was cut at (a
    /// controller records a push this way, to resume a trial run inside any step with
    /// [`Simulation::resume_at`]).
    pub fn advance_observed(
        &mut self,
        t_target: f64,
        rec: &mut Record<M, N, K>,
        stop: impl FnMut(&M::Report) -> bool,
        on_step: impl FnMut(&Self, &S::Step, f64),
    ) -> Result<Status, SimError> {
        self.advance_inner(t_target, rec, stop, on_step, true)
    }

    /// The one loop. `observed`: every step goes to `on_step` with its dense output
    /// made; else a step makes it only where it is sampled, holds an event or may hold
    /// a peak.
    fn advance_inner(
        &mut self,
        t_target: f64,
        rec: &mut Record<M, N, K>,
        mut stop: impl FnMut(&M::Report) -> bool,
        mut on_step: impl FnMut(&Self, &S::Step, f64),
        observed: bool,
    ) -> Result<Status, SimError> {
        self.start(rec);
        if self.ended {
            return Ok(Status::Ended);
        }
        while self.t < t_target {
            let model = &self.model;
            let ctx = &self.ctx;
            let frozen = Frozen {
                model,
                ctx,
                last: &self.last,
            };
            // The step is read where the stepper put it: `map_err` and `?` would move it
            // twice (~600 bytes each).
            let result = self.stepper.step(&frozen, self.t, &self.y, t_target);
            let step = match &result {
                Ok(step) => step,
                Err(f) => return Err(SimError::StepFailure { t: f.t, h: f.h }),
            };
            let track_peaks = self.track_peaks;
            // The start's values: the last step's end, or from one evaluation of the
            // outputs there (after an event or a change of input).
            let (g0, qa, ra) = if std::mem::replace(&mut self.prev_valid, false) {
                self.prev
            } else {
                let start = Self::start_values(&frozen, step, track_peaks);
                // After an event or a new input the outputs can jump (a reversed valve's
                // p_b at a stroke-end takeoff): the first instant's values are the run's.
                peaks::raise(&mut self.peaks, &start.1);
                start
            };
            // The outputs at the step's end serve its events, and (no event in the step)
            // its peaks, the latches and the next step's start.
            // By reference into the cache: nothing evaluates the right-hand side again
            // before the next step (the outputs are large enough that a copy shows).
            let cache = self.last.borrow();
            let o1_fresh;
            let o1: &M::Outputs = if same_bits(&cache.0, step.y1()) {
                &cache.1
            } else {
                o1_fresh = model.outputs(step.y1(), ctx);
                &o1_fresh
            };
            let g1 = model.events(step.y1(), o1, ctx);
            let dense = self.dense_first(observed, &g0, &g1, step.t1());
            if dense {
                self.stepper.make_dense(&frozen, step);
            }
            let hit = Self::first_event(&frozen, step, &g0, &g1);
            let t_end = hit.map_or(step.t1(), |(te, _)| te);
            on_step(self, step, t_end);
            if let Some(g) = self.grid.as_mut() {
                Self::sample_step(&frozen, g, step, t_end, &mut rec.samples);
            }
            // A step cut at an event ends inside it (its dense output is made: the
            // crossing was searched on it).
            let cut = hit.map(|_| Self::state_at(&frozen, step, t_end));
            // The end state by reference until it becomes the simulation's (one copy).
            let (y_end, o): (&V<N>, &M::Outputs) =
                cut.as_ref().map_or((step.y1(), o1), |(y, o)| (y, o));
            let (q_end, r_end) = if track_peaks {
                // The end's slopes are f(y1)'s; a step cut at an event has no f there.
                Self::end_peaks(&frozen, y_end, o, hit.is_none().then(|| step.f1()))
            } else {
                ([f64::NEG_INFINITY; super::hybrid::peak::COUNT], None)
            };
            // The step is searched (and made dense for it) only where a peak may be
            // inside it.
            let gated = ra.zip(r_end).filter(|_| self.gate_peaks);
            if track_peaks && peaks::needs_search(Some(&qa), &q_end, gated.as_ref()) {
                if !dense {
                    self.stepper.make_dense(&frozen, step);
                }
                Self::search_peaks(&frozen, step, t_end, &mut self.peaks, qa, q_end);
            }
            self.t = t_end;
            self.y = *y_end;
            peaks::raise(&mut self.peaks, &q_end);
            let changed = self.model.after_step(&self.y, o, &mut self.ctx);
            drop(cache);
            let Some((_, slot)) = hit else {
                if !changed {
                    self.prev.0 = g1;
                    self.prev.1 = q_end;
                    self.prev.2 = r_end;
                    self.prev_valid = true;
                }
                continue;
            };
            if let Some(status) = self.on_hit(slot, rec, &mut stop)? {
                return Ok(status);
            }
        }
        Ok(Status::Reached)
    }

    /// The first event in a step from its event functions at the start (g0) and end
    /// (g1): its time and slot. A phase that starts exactly on its boundary (the
    /// accumulator has just begun to take oil at V0) can leave it again within the
    /// first step; earliest_crossing brackets that from inside the step.
    #[inline]
    fn first_event(
        frozen: &Frozen<M, N, K>,
        step: &S::Step,
        g0: &[f64; K],
        g1: &[f64; K],
    ) -> Option<(f64, usize)> {
        let (model, ctx) = (frozen.model, frozen.ctx);
        let ev = |y: &V<N>| model.events(y, &model.outputs(y, ctx), ctx);
        earliest_crossing(
            step.t0(),
            step.t1(),
            g0,
            g1,
            |tt, i| ev(&step.eval(tt))[i],
            EVENT_TIME_TOL,
        )
    }

    /// Whether a step's dense output is made before its peaks are known (whose need is
    /// known only at the step's end values): always for a stepper that has it with
    /// every step, else when observed, when an event may be inside the step (g0, g1)
    /// or when a sample is due by its end `t1`.
    #[inline]
    fn dense_first(&self, observed: bool, g0: &[f64; K], g1: &[f64; K], t1: f64) -> bool {
        !S::LAZY_DENSE
            || observed
            || crossing_possible(g0, g1)
            || self.grid.as_ref().is_some_and(|g| g.due(t1))
    }

    /// The state in a step at `t` (y1 at or past its end) and its outputs.
    #[inline]
    fn state_at(frozen: &Frozen<M, N, K>, step: &S::Step, t: f64) -> (V<N>, M::Outputs) {
        let y = step.truncated_state(t);
        let o = frozen.model.outputs(&y, frozen.ctx);
        (y, o)
    }

    /// Searches a step's interpolant, up to `t_end`, for peaks inside it, from the
    /// peak quantities at its start (`qa`) and end (`q_end`).
    #[inline]
    fn search_peaks(
        frozen: &Frozen<M, N, K>,
        step: &S::Step,
        t_end: f64,
        peaks: &mut Peaks,
        qa: Peaks,
        q_end: Peaks,
    ) {
        let (model, ctx) = (frozen.model, frozen.ctx);
        peaks::search_step(step, t_end, peaks, Some(qa), q_end, |y| {
            model.peak_quantities_at(y, ctx)
        });
    }

    /// The grid's samples in a step, up to `t_end`, from its dense output.
    #[inline]
    fn sample_step(
        frozen: &Frozen<M, N, K>,
        grid: &mut SampleGrid,
        step: &S::Step,
        t_end: f64,
        samples: &mut Vec<M::Sample>,
    ) {
        let (model, ctx) = (frozen.model, frozen.ctx);
        grid.until(t_end, |ts| {
            let ys = step.eval(ts);
            let o = model.outputs(&ys, ctx);
            samples.push(model.sample(ts, &ys, &o, ctx));
        });
    }

    /// The first advance samples the start (t = 0) when the run is sampled.
    #[inline]
    fn start(&mut self, rec: &mut Record<M, N, K>) {
        if !self.started {
            self.started = true;
            if self.grid.is_some() {
                rec.samples.push(self.sample_now());
            }
        }
    }

    /// A step's start values from one evaluation of the outputs at y0 (after an event
    /// or a change of input): the event functions, and the peak quantities and their
    /// rates when the peaks are tracked.
    #[inline]
    fn start_values(frozen: &Frozen<M, N, K>, step: &S::Step, track_peaks: bool) -> EndValues<K> {
        let (model, ctx) = (frozen.model, frozen.ctx);
        let y0 = step.y0();
        let o0 = model.outputs(y0, ctx);
        let g0 = model.events(y0, &o0, ctx);
        if track_peaks {
            let ra = model.peak_rates(y0, &o0, step.f0(), ctx);
            (g0, model.peak_quantities(y0, &o0, ctx), ra)
        } else {
            (g0, [f64::NEG_INFINITY; super::hybrid::peak::COUNT], None)
        }
    }

    /// The peak quantities at a step's end (y, o), and their rates from the slopes `f`
    /// there (`None`: no rates).
    #[inline]
    fn end_peaks(
        frozen: &Frozen<M, N, K>,
        y: &V<N>,
        o: &M::Outputs,
        f: Option<&V<N>>,
    ) -> (Peaks, Option<Peaks>) {
        let (model, ctx) = (frozen.model, frozen.ctx);
        let q_end = model.peak_quantities(y, o, ctx);
        let r_end = match f {
            Some(f) => model.peak_rates(y, o, f, ctx),
            None => None,
        };
        (q_end, r_end)
    }

    /// The event in `slot` at the current time (the step was cut there): it is recorded
    /// and handled by the model, and the stepper restarts. `Some`: the advance stops
    /// here (the run ended, or a new report is one `stop` asked for).
    #[inline]
    fn on_hit(
        &mut self,
        slot: usize,
        rec: &mut Record<M, N, K>,
        stop: &mut impl FnMut(&M::Report) -> bool,
    ) -> Result<Option<Status>, SimError> {
        self.events_since_report += 1;
        if self.events_since_report > MAX_EVENTS {
            return Err(SimError::StepFailure {
                t: self.t,
                h: self.stepper.next_step_size(),
            });
        }
        self.stepper.reset();
        let event = M::EVENTS[slot];
        rec.events.push(EventAt {
            time: self.t,
            event,
        });
        let before = rec.reports.len();
        let flow = self.model.on_event(
            event,
            self.t,
            &mut self.y,
            &mut self.ctx,
            &mut self.peaks,
            &mut rec.reports,
        )?;
        if rec.reports.len() > before {
            self.events_since_report = 0;
        }
        if flow == Transition::End {
            self.ended = true;
            return Ok(Some(Status::Ended));
        }
        if rec.reports[before..].iter().any(stop) {
            return Ok(Some(Status::Stopped));
        }
        Ok(None)
    }
}
