//! The jump controller and the hopping leg on the compressible model (any `fidelity.*`
//! effect on; [`crate::hop::simulate_hops`] dispatches here). Same hop cycle and outputs
//! as the paper-fidelity leg in [`crate::hop`], with what compressible oil changes:
//!
//! ```text
//! Bodies: the body (mass m, carries the cylinder barrel) at height z, the foot (piston,
//! rod and foot, mass m_f = leg.foot_mass) at z_f = z - x; x = leg extension, v = dx/dt.
//! F_net = F - B*v = p_a*A_p - p_b*alpha*A_p - B*v pushes them apart (eq. 13, 14).
//!   stance, landing (foot on the ground): m*dv/dt = F_net - m*g,  z = x
//!     ground reaction N = F_net + m_f*g; the foot lifts off when N falls to 0
//!   flight: m*dvb/dt = F_net - m*g,  m_f*dvf/dt = -F_net - m_f*g
//!     =>  dv/dt = F_net/mu,  mu = m*m_f/(m + m_f);  the centre of mass is ballistic
//!   end stops x = 0, L: plastic impact of the two bodies (momentum kept, relative
//!     velocity 0), held while F_net presses against the stop
//!   touchdown (z_f = 0): plastic impact of the foot on rigid ground (vf -> 0, v = vb);
//!     the hydraulic force is finite, so the body keeps its velocity
//! Valve command (the controller):
//!   push: u_cmd = u_open until the cutoff velocity (target modes), then 0
//!   flight: position loop u_cmd = clamp(K_x*(x_ref - x), -u_r, u_r), x_ref = the landing
//!     extension, or the takeoff extension if that is shorter (the foot stays clear)
//!   landing: u_cmd = 0 (the accumulator's air spring takes the impact), or -u_r without
//!     an accumulator (land through the valve to tank)
//! Energy: supply = tank + valve + friction + inlet + leakage + oil compression + gas
//!   + 0.5*m*vb^2 + 0.5*m_f*vf^2 + m*g*z + m_f*g*z_f + impact losses.
//! ```
//!
//! Target modes: with compressible oil (and a spool) closing the valve does not stop the
//! push at once, so each hop's cutoff velocity is found by shooting from that hop's own
//! start state (secant inside a bracket) on the takeoff velocity or the apex height.

use crate::hop::Target;
use crate::hop::{HopResult, HopRun, HopSample, LegParams, Orientation, Phase, TakeoffReason};
use crate::integrator::{
    earliest_crossing, find_root, RosStep, Rosenbrock, SampleGrid, Tolerances,
};
use crate::jump::{EnergyAudit, SimError, SimOptions, EVENT_TIME_TOL};
use crate::jump_compressible::sample_of;
use crate::model::compressible::{idx as c, CompressibleActuator, Outputs, State as HState};
use crate::model::AccumulatorMode;
use crate::params::ActuatorParams;
use nalgebra::{SMatrix, SVector};

/// Dynamic states: the compressible model's seven, then z and vb.
const ND: usize = 9;
/// With the seven energy integrals.
const N: usize = 16;
type St = SVector<f64, N>;
const X: usize = c::X;
const V: usize = c::V;
const Z: usize = 7;
const VB: usize = 8;
/// Offset of the energy integrals (the compressible state's `E_SUPPLY..`).
const E0: usize = 9;
const ES: usize = E0;
/// Event functions per phase (see [`Run::events`]).
const K: usize = 5;

/// The compressible model's state from the leg's.
#[inline]
fn hydraulic(y: &St) -> HState {
    let mut h = HState::zeros();
    h.fixed_rows_mut::<7>(0).copy_from(&y.fixed_rows::<7>(0));
    h.fixed_rows_mut::<7>(7).copy_from(&y.fixed_rows::<7>(E0));
    h
}

/// The leg at its end stop (held there by the hydraulic force).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Lock {
    Free,
    /// x = 0
    Bottom,
    /// x = L
    Top,
}

/// The valve command law.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Command {
    Hold(f64),
    /// Flight position loop on the leg extension, to `x_ref` (m).
    Position(f64),
}

struct Leg {
    sys: CompressibleActuator,
    m: f64,
    m_f: f64,
    mu: f64,
    g: f64,
    gain: f64,
    u_r: f64,
    vertical: bool,
    landing_extension: f64,
    spool: bool,
    scales: St,
}

/// Phase, accumulator mode, stop and command: what the right-hand side depends on.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Ctx {
    phase: Phase,
    mode: AccumulatorMode,
    lock: Lock,
    cmd: Command,
}

impl Leg {
    fn new(p: &ActuatorParams, leg: &LegParams) -> Result<Self, SimError> {
        let vertical = leg.orientation == Orientation::Vertical;
        for (name, v) in [
            ("leg.foot_mass", leg.foot_mass),
            ("leg.position_gain", leg.position_gain),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(SimError::InvalidParameters(format!(
                    "{name} must be a finite number > 0, got {v}"
                )));
            }
        }
        let sys = CompressibleActuator::new(p, 0.0);
        let m = p.load.mass;
        let x = sys.cylinder.stroke;
        let vs = sys.valve.rated_flow / sys.cylinder.area_a;
        let ps = sys.supply_pressure;
        let omega = sys.spool.map_or(1.0, |s| s.omega);
        let vol = sys.accumulator.map_or(1e-6, |a| a.volume);
        let e = ps * sys.cylinder.area_a * x;
        let scales =
            St::from_column_slice(&[x, vs, ps, ps, 1.0, omega, vol, x, vs, e, e, e, e, e, e, e]);
        Ok(Leg {
            sys,
            m,
            m_f: leg.foot_mass,
            mu: m * leg.foot_mass / (m + leg.foot_mass),
            g: if vertical { leg.gravity } else { 0.0 },
            gain: leg.position_gain,
            u_r: leg.reposition_opening,
            vertical,
            landing_extension: leg.landing_extension,
            spool: sys.spool.is_some(),
            scales,
        })
    }

    #[inline]
    fn command(&self, y: &St, cmd: Command) -> f64 {
        match cmd {
            Command::Hold(u) => u,
            Command::Position(x_ref) => (self.gain * (x_ref - y[X])).clamp(-self.u_r, self.u_r),
        }
    }

    /// The actuator with the command applied, and its state.
    #[inline]
    fn hydraulics(&self, y: &St, ctx: &Ctx) -> (CompressibleActuator, HState) {
        let u = self.command(y, ctx.cmd);
        let mut sys = self.sys;
        sys.command = u;
        let mut h = hydraulic(y);
        if !self.spool {
            // Without spool dynamics the opening is the command itself.
            h[c::SPOOL] = u;
        }
        (sys, h)
    }

    #[inline]
    fn outputs(&self, y: &St, ctx: &Ctx) -> Outputs {
        let (sys, h) = self.hydraulics(y, ctx);
        sys.outputs(&h, ctx.mode)
    }

    /// dy/dt and the outputs at y.
    #[inline]
    fn derivative(&self, y: &St, ctx: &Ctx) -> (St, Outputs) {
        let (sys, h) = self.hydraulics(y, ctx);
        let o = sys.outputs(&h, ctx.mode);
        let dh = sys.derivative_from(&h, &o, ctx.mode);
        let mut d = St::zeros();
        d.fixed_rows_mut::<7>(0).copy_from(&dh.fixed_rows::<7>(0));
        d.fixed_rows_mut::<7>(E0).copy_from(&dh.fixed_rows::<7>(7));
        if !self.spool {
            d[c::SPOOL] = 0.0;
        }
        let f = o.net_push;
        let free = ctx.lock == Lock::Free;
        match ctx.phase {
            Phase::Stance | Phase::Landing => {
                let a = if free { f / self.m - self.g } else { 0.0 };
                d[X] = y[V];
                d[V] = a;
                d[Z] = y[V];
                d[VB] = a;
            }
            Phase::Flight => {
                if free {
                    d[X] = y[V];
                    d[V] = f / self.mu;
                    d[VB] = f / self.m - self.g;
                } else {
                    d[X] = 0.0;
                    d[V] = 0.0;
                    d[VB] = -self.g;
                }
                d[Z] = y[VB];
            }
        }
        (d, o)
    }

    /// The Jacobian's ND dynamic columns at y: the hydraulics' analytic columns
    /// ([`CompressibleActuator::jacobian_columns`]) with the leg's mechanics and the
    /// controller on top:
    /// ```text
    ///   a row (stance, landing): d(F_net/m)/dy       flight: d(F_net/mu)/dy, vb: d(F_net/m)/dy
    ///   held at a stop: x, v, vb rows 0 (vb: -g)      dz/dt = v (foot down) or vb (flight)
    ///   position loop: du_cmd/dx = -K_x inside its limits, into the opening (no spool) or
    ///   the spool's w^2*(u_cmd - u)
    /// ```
    fn jacobian(&self, y: &St, ctx: &Ctx) -> SMatrix<f64, N, ND> {
        let (sys, h) = self.hydraulics(y, ctx);
        let o = sys.outputs(&h, ctx.mode);
        let mut jh = SMatrix::<f64, { c::E_SUPPLY + 7 }, 7>::zeros();
        sys.jacobian_columns(&h, &o, ctx.mode, &mut jh);
        let du_dx = match ctx.cmd {
            Command::Position(x_ref) if (self.gain * (x_ref - y[X])).abs() < self.u_r => -self.gain,
            _ => 0.0,
        };
        if du_dx != 0.0 {
            if let Some(sp) = sys.spool {
                jh[(c::SPOOL_RATE, c::X)] += sp.omega * sp.omega * du_dx;
            } else {
                let col = jh.column(c::SPOOL).into_owned();
                let mut cx = jh.column_mut(c::X);
                cx += col * du_dx;
            }
        }
        if !self.spool {
            // The opening is the command, not a state.
            jh.column_mut(c::SPOOL).fill(0.0);
            jh.row_mut(c::SPOOL).fill(0.0);
        }
        let mut j = SMatrix::<f64, N, ND>::zeros();
        j.fixed_view_mut::<7, 7>(0, 0)
            .copy_from(&jh.fixed_rows::<7>(0));
        j.fixed_view_mut::<7, 7>(E0, 0)
            .copy_from(&jh.fixed_rows::<7>(7));
        // Mechanics: jh's v row is d(F_net)/dy / m (the load's equation).
        let r_a = jh.row(c::V).into_owned();
        j.row_mut(X).fill(0.0);
        j.row_mut(V).fill(0.0);
        let free = ctx.lock == Lock::Free;
        match ctx.phase {
            Phase::Stance | Phase::Landing => {
                j[(X, V)] = 1.0;
                j[(Z, V)] = 1.0;
                if free {
                    j.fixed_view_mut::<1, 7>(V, 0).copy_from(&r_a);
                    j.fixed_view_mut::<1, 7>(VB, 0).copy_from(&r_a);
                }
            }
            Phase::Flight => {
                j[(Z, VB)] = 1.0;
                if free {
                    j[(X, V)] = 1.0;
                    j.fixed_view_mut::<1, 7>(V, 0)
                        .copy_from(&(r_a * (self.m / self.mu)));
                    j.fixed_view_mut::<1, 7>(VB, 0).copy_from(&r_a);
                }
            }
        }
        j
    }

    /// Foot velocity (m/s).
    fn foot_velocity(&self, y: &St, phase: Phase) -> f64 {
        match phase {
            Phase::Flight => y[VB] - y[V],
            _ => 0.0,
        }
    }

    fn kinetic(&self, y: &St, phase: Phase) -> f64 {
        let vf = self.foot_velocity(y, phase);
        0.5 * self.m * y[VB] * y[VB] + 0.5 * self.m_f * vf * vf
    }

    fn potential(&self, y: &St) -> f64 {
        self.g * (self.m * y[Z] + self.m_f * (y[Z] - y[X]))
    }

    fn gas_energy(&self, y: &St, mode: AccumulatorMode) -> f64 {
        self.sys.gas_energy(&hydraulic(y), mode)
    }

    fn sample(&self, t: f64, y: &St, ctx: &Ctx) -> HopSample {
        let (d, o) = self.derivative(y, ctx);
        let mut sample = sample_of(&self.sys, t, &hydraulic(y), &o, ctx.mode);
        sample.acceleration = d[V];
        sample.in_contact = ctx.phase != Phase::Flight;
        HopSample {
            sample,
            phase: ctx.phase,
            height: y[Z],
            body_velocity: y[VB],
        }
    }
}

/// Where [`Run::advance`] stops.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Until {
    Takeoff,
    Apex,
    /// The bottom of the landing (the next push can start) or the end of the run.
    HopEnd,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Outcome {
    Takeoff,
    Apex,
    /// Bottom of the landing: ready for the next push.
    HopDone,
    /// Nothing more to do: a horizontal push ended, or the leg bottomed out.
    Ended,
}

/// Most events per hop before the run is declared chattering.
const MAX_EVENTS: usize = 10_000;

/// The whole simulation state; cloned for the controller's trial pushes.
#[derive(Clone)]
struct Run {
    t: f64,
    y: St,
    ctx: Ctx,
    /// The liftoff event is armed once the ground reaction has been > 0.
    armed: bool,
    apex_seen: bool,
    /// The foot has been above the ground this flight (arms touchdown).
    foot_clear: bool,
    v_cut: Option<f64>,
    cut_done: bool,
    stepper: Rosenbrock<N, ND>,
    /// The trace's sample times still to come.
    grid: Option<SampleGrid>,
    impact: f64,
    cur: HopResult,
    supply_at_push: f64,
    gas_at_touchdown: f64,
}

/// A step of a recorded push and the run as it was at the step's start.
#[derive(Clone)]
struct Snapshot {
    run: Run,
    step: RosStep<N>,
    t_end: f64,
}

/// The run at the instant a full-effort push first reaches `vc`, with the valve just
/// cut: where a trial push with that cutoff parts from the recorded one. `None` when the
/// push never gets that fast.
fn cut_point(rec: &[Snapshot], vc: f64) -> Option<Run> {
    for snap in rec {
        let v0 = snap.run.y[V];
        let v1 = snap.step.eval(snap.t_end)[V];
        if v0 < vc && v1 >= vc && snap.run.ctx.phase == Phase::Stance {
            let t = find_root(
                |t| snap.step.eval(t)[V] - vc,
                snap.step.t0,
                snap.t_end,
                EVENT_TIME_TOL,
            );
            let mut r = snap.run.clone();
            r.t = t;
            r.y = snap.step.eval(t);
            r.v_cut = Some(vc);
            r.cut_done = true;
            r.ctx.cmd = Command::Hold(0.0);
            r.stepper.reset();
            return Some(r);
        }
    }
    None
}

impl Run {
    fn new(lg: &Leg, opts: &SimOptions) -> Self {
        let h0 = lg.sys.initial_state();
        let mut y = St::zeros();
        y.fixed_rows_mut::<7>(0).copy_from(&h0.fixed_rows::<7>(0));
        let mode = lg.sys.mode_for(&h0);
        let tol = Tolerances {
            rtol: opts.stiff_rtol,
            atol: lg.scales * opts.stiff_rtol,
        };
        let ctx = Ctx {
            phase: Phase::Stance,
            mode,
            lock: Lock::Free,
            cmd: Command::Hold(0.0),
        };
        // At rest on the bottom stop until the push exceeds the weight.
        let f = lg.outputs(&y, &ctx).net_push;
        let lock = if f - lg.m * lg.g <= 0.0 {
            Lock::Bottom
        } else {
            Lock::Free
        };
        Run {
            t: 0.0,
            y,
            ctx: Ctx { lock, ..ctx },
            armed: false,
            apex_seen: false,
            foot_clear: false,
            v_cut: None,
            cut_done: false,
            stepper: Rosenbrock::new(tol, opts.max_step),
            grid: SampleGrid::new(opts.sample_rate),
            impact: 0.0,
            cur: HopResult::starting(1, 0.0),
            supply_at_push: 0.0,
            gas_at_touchdown: 0.0,
        }
    }

    /// Starts a push from the current state (rest at the bottom of a landing, or t = 0).
    fn start_push(&mut self, lg: &Leg, opts: &SimOptions, v_cut: Option<f64>) {
        self.ctx.phase = Phase::Stance;
        self.ctx.cmd = Command::Hold(opts.valve_opening);
        self.v_cut = v_cut;
        self.cut_done = false;
        self.apex_seen = false;
        self.foot_clear = false;
        self.armed = self.ground_reaction(lg) > 0.0;
        self.supply_at_push = self.y[ES];
        self.stepper.reset();
    }

    /// Ground reaction on the foot in stance (N): F_net + m_f*g, or the whole weight when
    /// the body rests on the bottom stop.
    fn ground_reaction(&self, lg: &Leg) -> f64 {
        if self.ctx.lock == Lock::Bottom {
            return (lg.m + lg.m_f) * lg.g;
        }
        lg.outputs(&self.y, &self.ctx).net_push + lg.m_f * lg.g
    }

    /// Event functions; each fires when it falls from > 0 to <= 0.
    /// ```text
    /// stance:  [L - x (stroke end) | m*g - F_net (leaves the bottom stop),
    ///           F_net + m_f*g (liftoff), accumulator, v_cut - v, v (after the cutoff:
    ///           the body stops on the oil without lifting off)]
    /// flight:  [L - x | F_net (leaves the top stop), x | -F_net (leaves the bottom stop),
    ///           accumulator, vb (apex), z - x (touchdown)]
    /// landing: [-v (bottom of the landing), x (bottoms out), accumulator, 1, 1]
    /// ```
    #[inline]
    fn events(&self, lg: &Leg, y: &St, o: &Outputs) -> [f64; K] {
        let ctx = &self.ctx;
        let acc = lg
            .sys
            .accumulator_event(y[c::P_A], y[c::GAS_VOLUME], ctx.mode);
        let f = o.net_push;
        let stroke = lg.sys.cylinder.stroke;
        match ctx.phase {
            Phase::Stance => [
                match ctx.lock {
                    Lock::Bottom => lg.m * lg.g - f,
                    _ => stroke - y[X],
                },
                if self.armed && ctx.lock == Lock::Free {
                    f + lg.m_f * lg.g
                } else {
                    1.0
                },
                acc,
                match (self.v_cut, self.cut_done) {
                    (Some(vc), false) => vc - y[V],
                    _ => 1.0,
                },
                if self.cut_done { y[V] } else { 1.0 },
            ],
            Phase::Flight => [
                match ctx.lock {
                    Lock::Top => f,
                    Lock::Free => stroke - y[X],
                    Lock::Bottom => 1.0,
                },
                match ctx.lock {
                    Lock::Bottom => -f,
                    Lock::Free => y[X],
                    Lock::Top => 1.0,
                },
                acc,
                if self.apex_seen { 1.0 } else { y[VB] },
                if self.foot_clear || self.apex_seen {
                    y[Z] - y[X]
                } else {
                    1.0
                },
            ],
            Phase::Landing => [-y[V], y[X], acc, 1.0, 1.0],
        }
    }

    /// Integrates until `until` (or an earlier end of the hop). `trace` gets the samples.
    fn advance(
        &mut self,
        lg: &Leg,
        until: Until,
        t_limit: f64,
        mut trace: Option<&mut Vec<HopSample>>,
        mut record: Option<&mut Vec<Snapshot>>,
    ) -> Result<Outcome, SimError> {
        let mut events = 0usize;
        let mut g_prev: Option<[f64; K]> = None;
        loop {
            let ctx = self.ctx;
            let mut rhs = |_t: f64, y: &St| lg.derivative(y, &ctx).0;
            let mut jac = |_f: &mut _, _t: f64, y: &St, _f0: &St| lg.jacobian(y, &ctx);
            let step = self
                .stepper
                .step(&mut rhs, &mut jac, self.t, &self.y, t_limit)
                .map_err(|f| SimError::StepFailure { t: f.t, h: f.h })?;
            let ev = |y: &St| self.events(lg, y, &lg.outputs(y, &ctx));
            // g at the step's start is the last step's g at its end, unless an event or a
            // flag changed the functions since.
            let g0 = g_prev.take().unwrap_or_else(|| ev(&step.y0));
            let g1 = ev(&step.y1);
            let hit = earliest_crossing(
                step.t0,
                step.t1(),
                &g0,
                &g1,
                |tt, i| ev(&step.eval(tt))[i],
                EVENT_TIME_TOL,
            );
            let t_end = hit.map_or(step.t1(), |(te, _)| te);
            if let Some(rec) = record.as_deref_mut() {
                rec.push(Snapshot {
                    run: self.clone(),
                    step,
                    t_end,
                });
            }
            if let (Some(g), Some(tr)) = (self.grid.as_mut(), trace.as_deref_mut()) {
                g.until(t_end, |ts| tr.push(lg.sample(ts, &step.eval(ts), &ctx)));
            }
            let y_end = if hit.is_some() {
                step.truncated_state(t_end)
            } else {
                step.y1
            };
            if ctx.phase == Phase::Landing {
                // Peak leg force, at the step's end and inside it.
                let pk = self.cur.peak_landing_force.get_or_insert(0.0);
                for frac in [1.0 / 3.0, 2.0 / 3.0] {
                    let yp = step.eval(step.t0 + frac * (t_end - step.t0));
                    *pk = pk.max(lg.outputs(&yp, &ctx).force);
                }
                *pk = pk.max(lg.outputs(&y_end, &ctx).force);
            }
            self.t = t_end;
            self.y = y_end;
            let flags = (self.armed, self.foot_clear);
            if ctx.phase == Phase::Stance && !self.armed && ctx.lock == Lock::Free {
                self.armed = lg.outputs(&self.y, &ctx).net_push + lg.m_f * lg.g > 0.0;
            }
            if ctx.phase == Phase::Flight && self.y[Z] - self.y[X] > 1e-6 {
                self.foot_clear = true;
            }
            if hit.is_none() && flags == (self.armed, self.foot_clear) {
                g_prev = Some(g1);
            }
            let Some((_, which)) = hit else {
                if self.t >= t_limit {
                    return Err(SimError::Timeout(t_limit));
                }
                continue;
            };
            events += 1;
            if events > MAX_EVENTS {
                return Err(SimError::StepFailure {
                    t: self.t,
                    h: self.stepper.next_step_size(),
                });
            }
            self.stepper.reset();
            if let Some(out) = self.handle(lg, which)? {
                let stop = matches!(
                    (until, out),
                    (_, Outcome::Ended | Outcome::HopDone)
                        | (Until::Takeoff, Outcome::Takeoff)
                        | (Until::Apex, Outcome::Apex)
                );
                if stop {
                    return Ok(out);
                }
            }
        }
    }

    /// Acts on event `which` at the current state; says what happened when it matters
    /// to the caller.
    fn handle(&mut self, lg: &Leg, which: usize) -> Result<Option<Outcome>, SimError> {
        let stroke = lg.sys.cylinder.stroke;
        let ctx = self.ctx;
        if which == 2 {
            self.switch_accumulator(lg);
            return Ok(None);
        }
        match (ctx.phase, which) {
            (Phase::Stance, 0) if ctx.lock == Lock::Bottom => {
                self.ctx.lock = Lock::Free;
                self.y[V] = 0.0;
                self.armed = self.ground_reaction(lg) > 0.0;
            }
            (Phase::Stance, 0) => {
                self.y[X] = stroke;
                return Ok(Some(self.takeoff(lg, TakeoffReason::StrokeEnd)));
            }
            (Phase::Stance, 1) => {
                let reason = if self.cut_done {
                    TakeoffReason::ValveCutoff
                } else {
                    TakeoffReason::Separation
                };
                return Ok(Some(self.takeoff(lg, reason)));
            }
            (Phase::Stance, 4) => {
                // Cut off too early to lift off: the body comes to rest on the oil. The
                // hop ends here with no flight.
                self.y[V] = 0.0;
                self.y[VB] = 0.0;
                let cur = &mut self.cur;
                cur.takeoff_time = self.t;
                cur.takeoff_velocity = 0.0;
                cur.takeoff_reason = TakeoffReason::ValveCutoff;
                cur.takeoff_extension = self.y[X];
                cur.takeoff_height = self.y[Z];
                cur.kinetic_energy = 0.0;
                cur.apex_time = self.t;
                cur.apex_height = 0.0;
                cur.supply_energy = self.y[ES] - self.supply_at_push;
                return Ok(Some(Outcome::Ended));
            }
            (Phase::Stance, 3) => {
                // The controller closes the valve (through the spool when it is on).
                self.cut_done = true;
                self.ctx.cmd = Command::Hold(0.0);
            }
            (Phase::Flight, 0) if ctx.lock == Lock::Top => self.ctx.lock = Lock::Free,
            (Phase::Flight, 1) if ctx.lock == Lock::Bottom => self.ctx.lock = Lock::Free,
            (Phase::Flight, 0 | 1) => {
                // End stop: plastic impact of body and foot (momentum kept).
                let (vb, vf) = (self.y[VB], lg.foot_velocity(&self.y, Phase::Flight));
                let before = lg.kinetic(&self.y, Phase::Flight);
                let vc = (lg.m * vb + lg.m_f * vf) / (lg.m + lg.m_f);
                self.y[VB] = vc;
                self.y[V] = 0.0;
                let (x, lock) = if which == 0 {
                    (stroke, Lock::Top)
                } else {
                    (0.0, Lock::Bottom)
                };
                self.y[X] = x;
                self.ctx.lock = lock;
                self.impact += before - lg.kinetic(&self.y, Phase::Flight);
            }
            (Phase::Flight, 3) => {
                self.apex_seen = true;
                self.cur.apex_time = self.t;
                self.cur.apex_height = self.y[Z] - self.cur.takeoff_height;
                return Ok(Some(Outcome::Apex));
            }
            (Phase::Flight, 4) => {
                // Touchdown: the foot stops on the rigid ground; the body keeps its speed.
                let vf = lg.foot_velocity(&self.y, Phase::Flight);
                self.impact += 0.5 * lg.m_f * vf * vf;
                self.cur.touchdown_time = Some(self.t);
                self.cur.touchdown_velocity = Some(self.y[VB]);
                self.y[V] = self.y[VB];
                self.y[Z] = self.y[X];
                self.ctx.phase = Phase::Landing;
                self.ctx.lock = Lock::Free;
                self.ctx.cmd = Command::Hold(if lg.sys.accumulator.is_some() {
                    0.0
                } else {
                    -lg.u_r
                });
                self.gas_at_touchdown = lg.gas_energy(&self.y, self.ctx.mode);
                self.cur.peak_landing_force = Some(lg.outputs(&self.y, &self.ctx).force);
                if self.y[X] <= 0.0 {
                    return Ok(Some(self.bottomed_out()));
                }
            }
            (Phase::Landing, 0) => {
                // Bottom of the landing: the hop is complete.
                self.y[V] = 0.0;
                self.y[VB] = 0.0;
                self.cur.landing_energy_recovered =
                    Some(lg.gas_energy(&self.y, self.ctx.mode) - self.gas_at_touchdown);
                self.cur.landing_bottom_extension = Some(self.y[X]);
                self.cur.supply_energy = self.y[ES] - self.supply_at_push;
                return Ok(Some(Outcome::HopDone));
            }
            (Phase::Landing, 1) => {
                self.y[X] = 0.0;
                return Ok(Some(self.bottomed_out()));
            }
            _ => {}
        }
        Ok(None)
    }

    /// The leg hit its bottom stop while landing: the run ends here.
    fn bottomed_out(&mut self) -> Outcome {
        self.cur.landing_bottom_extension = Some(0.0);
        self.cur.supply_energy = self.y[ES] - self.supply_at_push;
        Outcome::Ended
    }

    fn takeoff(&mut self, lg: &Leg, reason: TakeoffReason) -> Outcome {
        if reason == TakeoffReason::StrokeEnd && lg.vertical {
            // The barrel hits the rod's end: plastic impact that takes the foot along.
            let v = self.y[V];
            let vc = lg.m * v / (lg.m + lg.m_f);
            self.impact += 0.5 * lg.m * v * v - 0.5 * (lg.m + lg.m_f) * vc * vc;
            self.y[VB] = vc;
            self.y[V] = 0.0;
            self.ctx.lock = Lock::Top;
        } else {
            // The foot leaves at rest: the extension rate is the body's velocity.
            self.y[VB] = self.y[V];
            self.ctx.lock = Lock::Free;
        }
        let cur = &mut self.cur;
        cur.takeoff_time = self.t;
        cur.takeoff_velocity = self.y[VB];
        cur.takeoff_reason = reason;
        cur.takeoff_extension = self.y[X];
        cur.takeoff_height = self.y[Z];
        cur.kinetic_energy = 0.5 * lg.m * self.y[VB] * self.y[VB];
        cur.gas_energy_at_takeoff = lg.gas_energy(&self.y, self.ctx.mode);
        cur.apex_time = self.t;
        if !lg.vertical {
            cur.supply_energy = self.y[ES] - self.supply_at_push;
            return Outcome::Ended;
        }
        self.ctx.phase = Phase::Flight;
        self.ctx.cmd = Command::Position(lg.landing_extension.min(self.y[X]));
        Outcome::Takeoff
    }

    /// The accumulator starts holding oil or gives back the last of it.
    fn switch_accumulator(&mut self, lg: &Leg) {
        let a = lg
            .sys
            .accumulator
            .expect("accumulator events need an accumulator");
        if self.ctx.mode == AccumulatorMode::Holding {
            if lg.sys.throttle.is_some() {
                self.y[c::GAS_VOLUME] = a.volume;
            } else {
                self.y[c::P_A] = a.precharge;
            }
            self.ctx.mode = AccumulatorMode::Empty;
        } else {
            self.y[c::P_A] = a.precharge;
            self.y[c::GAS_VOLUME] = a.volume;
            self.ctx.mode = AccumulatorMode::Holding;
        }
    }
}

/// Shooting tolerances: takeoff velocity to 1e-4 of the target, apex height to 0.02 mm.
const VELOCITY_RTOL: f64 = 1e-4;
const HEIGHT_ATOL: f64 = 2e-5;
const MAX_SHOTS: usize = 40;

/// The cutoff velocity that makes this push reach `target`, by trial pushes from the
/// run's current state; `None` (full effort) when even that falls short.
///
/// Trial pushes stop at takeoff. For an apex height the apex is predicted there from the
/// ballistic centre of mass, z_b = Z_cm + (m_f/M)*x:
///   h = v_cm^2/(2g) + (m_f/M)*(x_ref - x_to),  v_cm = (m*vb + m_f*vf)/M,
/// exact once the flight position loop has settled at x_ref before the apex (measured
/// within ~1e-7 m). The first hop's one trial to the real apex corrects the goal for
/// what is left (the loop's transient).
///
/// `hint` is the previous hop's cutoff and goal correction: consecutive hops start from
/// nearly the same state, so it saves most of the trials.
fn cutoff_for(
    lg: &Leg,
    run: &Run,
    target: Target,
    opts: &SimOptions,
    t_limit: f64,
    hint: &mut Option<(f64, f64)>,
    slope: &mut Option<f64>,
) -> Result<Option<f64>, SimError> {
    let quiet = SimOptions {
        sample_rate: None,
        ..*opts
    };
    if target == Target::MaxEffort {
        return Ok(None);
    }
    // Every trial follows the full-effort push until its cutoff: record that push once
    // and start each trial where it parts from it. Trials run at up to 10x the tolerance
    // (capped at 1e-6, where the apex is still within ~4e-7 m of a 1e-10 run: far inside
    // the shooting tolerance); the hop itself then runs at the full tolerance.
    let mut full = run.clone();
    let rtol = (10.0 * opts.stiff_rtol).min(1e-6).max(opts.stiff_rtol);
    full.stepper.tol = Tolerances {
        rtol,
        atol: lg.scales * rtol,
    };
    full.start_push(lg, &quiet, None);
    let mut rec = Vec::new();
    let full_out = full.advance(lg, Until::Takeoff, t_limit, None, Some(&mut rec))?;
    let trial = |vc: f64, until: Until| -> Result<Run, SimError> {
        match cut_point(&rec, vc) {
            Some(mut r) => {
                r.advance(lg, until, t_limit, None, None)?;
                Ok(r)
            }
            None => {
                // Never that fast: the full-effort push itself.
                let mut r = full.clone();
                if full_out == Outcome::Takeoff && until == Until::Apex {
                    r.advance(lg, until, t_limit, None, None)?;
                }
                Ok(r)
            }
        }
    };
    match target {
        Target::MaxEffort => Ok(None),
        Target::Velocity(v) => {
            let guess = hint.map_or(v, |(vc, _)| vc);
            let vc = shoot(v, VELOCITY_RTOL * v, guess, 1.0, slope, |vc| {
                let r = trial(vc, Until::Takeoff)?;
                Ok((r.cur.takeoff_velocity, r.cut_done))
            })?;
            *hint = vc.map(|c| (c, 0.0));
            Ok(vc)
        }
        Target::Height(h) => {
            let predicted = |r: &Run| {
                let y = &r.y;
                let big_m = lg.m + lg.m_f;
                let vcm = (lg.m * y[VB] + lg.m_f * lg.foot_velocity(y, r.ctx.phase)) / big_m;
                let x_ref = lg.landing_extension.min(r.cur.takeoff_extension);
                vcm * vcm / (2.0 * lg.g) + lg.m_f / big_m * (x_ref - r.cur.takeoff_extension)
            };
            // The first hop checks the prediction against the real apex (it is good to
            // ~1e-7 m); later hops reuse that hop's correction.
            let verified = hint.is_some();
            let (mut guess, mut goal) =
                hint.map_or(((2.0 * lg.g * h).sqrt(), h), |(vc, dg)| (vc, h + dg));
            for _ in 0..3 {
                let Some(vc) = shoot(goal, 0.25 * HEIGHT_ATOL, guess, 0.5, slope, |vc| {
                    let r = trial(vc, Until::Takeoff)?;
                    Ok((predicted(&r), r.cut_done))
                })?
                else {
                    *hint = None;
                    return Ok(None);
                };
                guess = vc;
                *hint = Some((vc, goal - h));
                if verified {
                    break;
                }
                let r = trial(vc, Until::Apex)?;
                let miss = r.cur.apex_height - h;
                if miss.abs() <= HEIGHT_ATOL || r.cur.apex_time <= r.cur.takeoff_time {
                    break;
                }
                goal -= miss;
                if goal <= 0.0 {
                    break;
                }
            }
            Ok(Some(guess))
        }
    }
}

/// Solves achieved(vc) = goal to `tol` for the cutoff vc, from `guess`: the second point
/// from the last search's secant slope `slope` (or, in the first search, from
/// achieved ~ vc^(1/power)), then secant steps inside a bracket [lo, hi]
/// (bisection when a step leaves it). `achieved` also says whether the cutoff happened;
/// `None` when full effort falls short. Unconverged (a jump in achieved(vc), e.g. between
/// no liftoff and a minimum hop), the closest cutoff above the goal.
fn shoot<F>(
    goal: f64,
    tol: f64,
    guess: f64,
    power: f64,
    slope: &mut Option<f64>,
    mut achieved: F,
) -> Result<Option<f64>, SimError>
where
    F: FnMut(f64) -> Result<(f64, bool), SimError>,
{
    let mut lo: (f64, f64) = (0.0, -goal);
    let mut hi: Option<(f64, f64)> = None;
    let mut prev: Option<(f64, f64)> = None;
    let mut vc = guess;
    for _ in 0..MAX_SHOTS {
        let (a, cut) = achieved(vc)?;
        let f = a - goal;
        if f.abs() <= tol {
            return Ok(Some(vc));
        }
        if f < 0.0 {
            if !cut {
                // Full effort falls short: nothing to cut.
                return Ok(None);
            }
            lo = (vc, f);
        } else {
            hi = Some((vc, f));
            if vc - lo.0 <= 1e-9 {
                // Even the earliest cutoff overshoots: the smallest push there is.
                return Ok(Some(vc));
            }
        }
        if let Some((cp, fp)) = prev {
            let s = (vc - cp) / (f - fp);
            if s.is_finite() && s > 0.0 {
                *slope = Some(s);
            }
        }
        // The secant's slope: from this search's last two shots, or the last search's.
        let secant = slope.map(|s| vc - f * s);
        prev = Some((vc, f));
        let model = vc * (goal / a.max(1e-3 * goal)).powf(power);
        let next = secant.unwrap_or(model);
        vc = match hi {
            None => next.max(vc * 1.01).min(vc * 2.0),
            Some((ch, _)) => {
                if next > lo.0 && next < ch {
                    next
                } else {
                    0.5 * (lo.0 + ch)
                }
            }
        };
    }
    Ok(Some(hi.map_or(vc, |(ch, _)| ch)))
}

/// The smallest first hop the controller can make (takeoff velocity m/s, apex height m):
/// the valve opens and is cut off at once. Spool lag and the oil's compliance make it
/// larger than zero; targets below it cannot be reached.
pub(crate) fn smallest_hop(
    params: &ActuatorParams,
    leg: &LegParams,
    opts: &SimOptions,
) -> Result<(f64, f64), SimError> {
    let lg = Leg::new(params, leg)?;
    let quiet = SimOptions {
        sample_rate: None,
        ..*opts
    };
    let mut r = Run::new(&lg, &quiet);
    r.start_push(&lg, &quiet, Some(1e-9));
    let until = if lg.vertical {
        Until::Apex
    } else {
        Until::Takeoff
    };
    r.advance(&lg, until, quiet.max_time, None, None)?;
    Ok((r.cur.takeoff_velocity, r.cur.apex_height))
}

/// [`crate::hop::simulate_hops`] on the compressible model; the arguments are checked.
pub(crate) fn simulate_hops(
    params: &ActuatorParams,
    leg: &LegParams,
    target: Target,
    hops: u32,
    opts: &SimOptions,
) -> Result<HopRun, SimError> {
    let lg = Leg::new(params, leg)?;
    let stall = lg
        .sys
        .cylinder
        .force(lg.sys.supply_pressure, lg.sys.tank_pressure);
    if stall <= lg.m * lg.g {
        return Err(SimError::NoMotion(stall - lg.m * lg.g));
    }
    let t_limit = opts.max_time * hops as f64;
    let mut run = Run::new(&lg, opts);
    let mut trace = opts.sample_rate.map(|_| Vec::new());
    if let Some(tr) = trace.as_mut() {
        tr.push(lg.sample(0.0, &run.y, &run.ctx));
    }
    let mut results = Vec::with_capacity(hops as usize);
    let (mut hint, mut slope) = (None, None);
    loop {
        let v_cut = cutoff_for(&lg, &run, target, opts, t_limit, &mut hint, &mut slope)?;
        run.start_push(&lg, opts, v_cut);
        let out = run.advance(&lg, Until::HopEnd, t_limit, trace.as_mut(), None)?;
        results.push(run.cur);
        if out == Outcome::Ended || results.len() as u32 >= hops {
            break;
        }
        run.cur = HopResult::starting(run.cur.index + 1, run.t);
    }
    let y = &run.y;
    let kinetic = lg.kinetic(y, run.ctx.phase);
    let potential = lg.potential(y);
    let gas = lg.gas_energy(y, run.ctx.mode);
    let e = |i: usize| y[E0 + i - c::E_SUPPLY];
    let energy = EnergyAudit {
        supply: e(c::E_SUPPLY),
        tank: e(c::E_TANK),
        throttling: e(c::E_VALVE),
        friction: e(c::E_FRICTION),
        gas_stored: gas,
        kinetic,
        inlet_throttling: e(c::E_INLET),
        leakage: e(c::E_LEAKAGE),
        oil_compression: e(c::E_COMPRESSION),
        residual: e(c::E_SUPPLY)
            - (e(c::E_TANK)
                + e(c::E_VALVE)
                + e(c::E_FRICTION)
                + e(c::E_INLET)
                + e(c::E_LEAKAGE)
                + e(c::E_COMPRESSION)
                + gas
                + kinetic
                + potential
                + run.impact),
    };
    Ok(HopRun {
        hops: results,
        trace: trace.unwrap_or_default(),
        energy,
        potential_energy: potential,
        impact_loss: run.impact,
        end_time: run.t,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fidelity::FidelityParams;

    /// The leg's analytic Jacobian against central differences of its right-hand side,
    /// in every phase, held and free, with and without spool, inside and outside the
    /// position loop's limits.
    #[test]
    fn jacobian_matches_finite_differences() {
        let leg = LegParams {
            orientation: Orientation::Vertical,
            ..LegParams::default()
        };
        for spool in [false, true] {
            let mut p = ActuatorParams {
                fidelity: FidelityParams::compressible(),
                ..ActuatorParams::default()
            };
            p.fidelity.spool.enabled = spool;
            p.fidelity.compressibility.air_fraction = 0.005;
            let lg = Leg::new(&p, &leg).unwrap();
            let mut y = St::zeros();
            y[X] = 0.07;
            y[V] = -0.6;
            y[c::P_A] = 95e5;
            y[c::P_B] = 30e5;
            y[c::SPOOL] = -0.3;
            y[c::SPOOL_RATE] = 20.0;
            y[c::GAS_VOLUME] = 35e-6;
            y[Z] = 0.12;
            y[VB] = 0.4;
            let cases = [
                (Phase::Stance, Lock::Free, Command::Hold(1.0)),
                (Phase::Stance, Lock::Bottom, Command::Hold(1.0)),
                (Phase::Flight, Lock::Free, Command::Position(0.068)),
                (Phase::Flight, Lock::Free, Command::Position(0.08)),
                (Phase::Flight, Lock::Top, Command::Position(0.05)),
                (Phase::Landing, Lock::Free, Command::Hold(0.0)),
            ];
            for mode in [AccumulatorMode::Holding, AccumulatorMode::Empty] {
                for (phase, lock, cmd) in cases {
                    let ctx = Ctx {
                        phase,
                        mode,
                        lock,
                        cmd,
                    };
                    let j = lg.jacobian(&y, &ctx);
                    let f0 = lg.derivative(&y, &ctx).0;
                    for col in 0..ND {
                        let hh = 1e-7 * lg.scales[col];
                        let (mut yp, mut ym) = (y, y);
                        yp[col] += hh;
                        ym[col] -= hh;
                        let fd =
                            (lg.derivative(&yp, &ctx).0 - lg.derivative(&ym, &ctx).0) / (2.0 * hh);
                        for r in 0..N {
                            let noise = 1e3 * f64::EPSILON * f0[r].abs() / hh;
                            let scale = fd[r].abs().max(j[(r, col)].abs());
                            assert!(
                                (fd[r] - j[(r, col)]).abs() <= 1e-5 * scale + noise,
                                "spool {spool}, {mode:?} {phase:?} {lock:?} {cmd:?}: \
                                 d f[{r}]/d y[{col}] = {} (FD {})",
                                j[(r, col)],
                                fd[r]
                            );
                        }
                    }
                }
            }
        }
    }
}
