//! The paper-fidelity leg as a [`HybridModel`]: incompressible oil, a massless piston
//! and leg (paper Section II, eq. 1-14), the hop cycle and its controller (see
//! [`crate::scenario::hop`] for the cycle). The paper's jump is its horizontal, one-hop,
//! full-effort scenario.
//!
//! ```text
//! state y = [x, v, V_gas, z, vb, E_supply, E_tank, E_throttle, E_friction]
//!   stance, landing: dx/dt = v, m dv/dt = F - B v - m g (eq. 14), z = x, vb = v
//!   flight: the massless piston moves at its free velocity (F(v_p) = B v_p), dz/dt = vb,
//!     dvb/dt = -g
//!   holding: dV_gas/dt = q_c (eq. 11); the energy integrals take p_s q_s, p_t q_t, the
//!     two edges' dp*q and B v^2
//! events (slot order = tie priority within a phase):
//!   stance:  stroke end L - x | separation F - B v | accumulator | cutoff v_cut - v
//!   flight:  stroke end L - x (onto the stop) | retracted x - x_land | leaves the stop
//!            F(0) (in the separation slot) | touchdown z - x | accumulator | apex vb
//!     The stroke's ends are hard stops in flight too: charged gas above alpha*p_s
//!     out-pushes the reversed valve at x = L, and the piston rests on the stop (v = 0)
//!     while chamber A drains to tank, until its push F(0) falls to zero.
//!   landing: bottom -v | bottomed out x | accumulator
//!   accumulator: holding V0 - V_gas (empty), empty P0 - p_a(valve only) (charging)
//! ```

use nalgebra::SVector;

use super::hybrid::{peak, HybridModel, Peaks, Transition};
use super::outcome::{EndReason, EnergyAudit, Sample, SwitchEvent, SwitchKind};
use super::SimError;
use crate::model::paper_actuator::{AccumulatorMode, Outputs, PaperActuator};
use crate::numerics::control::Tolerances;
use crate::numerics::dop853::Dop853;
use crate::numerics::events::find_root;
use crate::params::actuator::ActuatorParams;
use crate::params::leg::{LegParams, Orientation};
use crate::sim::outcome::{Hop, HopSample, Phase};

/// State size.
pub const N: usize = 9;
pub type State = SVector<f64, N>;
/// State indices.
pub mod idx {
    pub const X: usize = 0;
    pub const V: usize = 1;
    pub const GAS: usize = 2;
    pub const Z: usize = 3;
    pub const VB: usize = 4;
    pub const ES: usize = 5;
    pub const ET: usize = 6;
    pub const ETH: usize = 7;
    pub const EF: usize = 8;
}
use idx::*;

/// The states the right-hand side reads: x, v, V_gas, z, vb (the energy integrals after
/// them are quadratures).
pub const ND: usize = 5;
/// The leg's stepper: DOP853 forming its inner stages for the first [`ND`] states.
pub type LegStepper = Dop853<N, ND>;

/// The largest load relaxation time, as a fraction of the period, at which a stance
/// period is a creep ([`PaperLeg::creep`]): its initial layer then decays by e^-1000.
pub const CREEP_RELAXATION: f64 = 1e-3;

/// The leg's event kinds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Event {
    /// Stance: the piston reaches the end of its stroke.
    StrokeEnd,
    /// Flight: the leg is retracted to its landing extension.
    LegRetracted,
    /// Landing: the body stops falling.
    LandingBottom,
    /// Stance: the push F - B v falls to zero.
    Separation,
    /// Flight: the foot reaches the ground.
    Touchdown,
    /// Landing: the leg reaches its bottom stop.
    BottomedOut,
    /// The accumulator gives back its last oil, or starts holding oil.
    Accumulator,
    /// Stance: the load reaches the controller's cutoff velocity.
    ValveCutoff,
    /// Flight: the body's velocity falls to zero.
    Apex,
}

/// Number of event kinds.
pub const K: usize = 9;

use crate::sim::outcome::LegEvent as Report;

/// The discrete state of the leg and its controller.
#[derive(Debug, Clone, PartialEq)]
pub struct Ctx {
    pub phase: Phase,
    pub mode: AccumulatorMode,
    /// The controller's valve opening.
    pub u: f64,
    /// An external valve command overriding the controller's.
    pub external: Option<f64>,
    /// The controller's cutoff velocity for this push (target modes).
    pub v_cut: Option<f64>,
    /// Flight: the leg has reached its landing extension and is held there.
    pub leg_locked: bool,
    /// Flight: the piston rests on its outer stop (x = L), pushed out by the gas.
    pub at_stroke_end: bool,
    pub apex_seen: bool,
    /// Flight: the foot has been above the ground (arms touchdown; see `after_step`).
    pub foot_clear: bool,
    /// The hop in progress.
    pub hop: Hop,
    pub supply_at_push: f64,
    pub gas_at_touchdown: f64,
    pub hops_done: u32,
    /// A safe stop was asked for ([`PaperLeg::stop`]): no further push.
    pub stopping: bool,
    /// Stance: the controller has cut this push off, but the leg still pushes (see
    /// `takeoff`): the valve is already reversed, the cutoff event disarmed.
    pub cut_done: bool,
    /// Kinetic energy taken by the rest rule so far (J): a takeoff slower than
    /// `leg.rest_velocity` settles in contact (see `takeoff`).
    pub impact: f64,
}

impl Ctx {
    /// The valve opening in effect.
    #[inline]
    pub fn opening(&self) -> f64 {
        self.external.unwrap_or(self.u)
    }
}

/// The paper's outputs and the leg velocity they were computed at.
#[derive(Debug, Clone, Copy, Default)]
pub struct LegOutputs {
    pub o: Outputs,
    /// Leg extension rate (m/s): the state's v, or the free piston's in flight.
    pub v: f64,
}

/// The paper-fidelity leg: the actuator, the leg, and the run's scenario.
#[derive(Debug, Clone, Copy)]
pub struct PaperLeg {
    pub sys: PaperActuator,
    pub leg: LegParams,
    /// Gravity on the body (0 horizontal).
    pub g: f64,
    pub vertical: bool,
    /// Hops to run.
    pub hops: u32,
    /// The valve opening of a push.
    pub push_opening: f64,
}

impl PaperLeg {
    pub fn new(params: &ActuatorParams, leg: &LegParams, hops: u32, push_opening: f64) -> Self {
        let vertical = leg.orientation == Orientation::Vertical;
        PaperLeg {
            sys: PaperActuator::from(params),
            leg: *leg,
            g: if vertical { leg.gravity } else { 0.0 },
            vertical,
            hops: hops.max(1),
            push_opening,
        }
    }

    /// The tolerances at `rtol`: absolute tolerances from the problem's scales (stroke,
    /// the valve's rated velocity, V0, the supply's work over a stroke).
    pub fn tolerances(&self, rtol: f64) -> Tolerances<N> {
        let sys = &self.sys;
        let stroke = sys.cylinder.stroke;
        let e = sys.supply_pressure * sys.cylinder.area_a * stroke;
        let vol = sys.accumulator.map_or(1e-6, |a| a.volume);
        let vs = sys.valve.rated_flow / sys.cylinder.area_a;
        let atol = State::from_column_slice(&[stroke, vs, vol, stroke, vs, e, e, e, e]) * rtol;
        Tolerances { rtol, atol }
    }

    /// The DOP853 stepper at `rtol` ([`PaperLeg::tolerances`]).
    pub fn stepper(&self, rtol: f64, max_step: f64) -> LegStepper {
        Dop853::new(self.tolerances(rtol), max_step)
    }

    /// At rest at the start of the first push, with the cutoff `v_cut`; the net push
    /// beyond the weight (N), which must be > 0 for the load to move.
    pub fn initial(&self, v_cut: Option<f64>) -> (State, Ctx, f64) {
        let mut y = State::zeros();
        // The gas at V0 (no accumulator: 0, never integrated).
        y[GAS] = self.sys.accumulator.map_or(0.0, |a| a.volume);
        let u = self.push_opening;
        let mode = self.mode_for(&y, 0.0, u);
        let ctx = Ctx {
            phase: Phase::Stance,
            mode,
            u,
            external: None,
            v_cut,
            leg_locked: false,
            at_stroke_end: false,
            apex_seen: false,
            foot_clear: false,
            hop: Hop::starting(1, 0.0),
            supply_at_push: 0.0,
            gas_at_touchdown: 0.0,
            hops_done: 0,
            stopping: false,
            cut_done: false,
            impact: 0.0,
        };
        let push = self.hydraulics(&y, 0.0, mode, u).net_push - self.sys.load.mass * self.g;
        (y, ctx, push)
    }

    /// The paper model's state vector (x, v, V_gas) from the leg's.
    #[inline]
    fn core_state(y: &State, v: f64) -> crate::model::paper_actuator::State {
        let mut s = crate::model::paper_actuator::State::zeros();
        s[0] = y[X];
        s[1] = v;
        s[2] = y[GAS];
        s
    }

    #[inline]
    fn hydraulics(&self, y: &State, v: f64, mode: AccumulatorMode, u: f64) -> Outputs {
        self.sys.outputs(&Self::core_state(y, v), mode, u)
    }

    fn mode_for(&self, y: &State, v: f64, u: f64) -> AccumulatorMode {
        self.sys.mode_for(&Self::core_state(y, v), u)
    }

    /// Gas energy at y (J).
    pub fn gas_energy(&self, y: &State) -> f64 {
        self.sys.gas_energy(&Self::core_state(y, 0.0))
    }

    /// Piston velocity of the unloaded, massless piston: net push F(v) - B*v = 0, which
    /// falls monotonically with v (bisection).
    fn free_piston_velocity(&self, y: &State, mode: AccumulatorMode, u: f64) -> f64 {
        if u == 0.0 {
            return 0.0;
        }
        let sys = &self.sys;
        let vmax = 4.0 * sys.valve.rated_flow / sys.cylinder.area_b()
            * (sys.supply_pressure / sys.valve.rated_pressure_drop)
                .sqrt()
                .max(1.0);
        let f = |v: f64| self.hydraulics(y, v, mode, u).net_push;
        let (mut lo, mut hi) = (-vmax, vmax);
        if f(lo) <= 0.0 {
            return lo;
        }
        if f(hi) >= 0.0 {
            return hi;
        }
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if f(mid) > 0.0 {
                lo = mid;
            } else {
                hi = mid;
            }
            if hi - lo < 1e-12 {
                break;
            }
        }
        0.5 * (lo + hi)
    }

    /// The accumulator's switching function: > 0 inside the current mode.
    #[inline]
    fn acc_event(&self, y: &State, v: f64, mode: AccumulatorMode, u: f64) -> f64 {
        match (mode, self.sys.accumulator) {
            // Holding: V0 - V_gas reaches 0 when it has given back all its oil.
            (AccumulatorMode::Holding, Some(a)) => a.volume - y[GAS],
            // Empty: P0 - p_a(valve only) reaches 0 when the chamber climbs to P0.
            (AccumulatorMode::Empty, Some(a)) => {
                a.precharge - self.sys.valve_only_chamber_a_pressure(v, u)
            }
            _ => 1.0,
        }
    }

    /// The energy audit at y; `kinetic` is the body's, and the potential energy m*g*z
    /// relative to the start is returned beside it (J).
    pub fn energy(&self, y: &State, ctx: &Ctx) -> (EnergyAudit, f64) {
        let body_v = if ctx.phase == Phase::Flight {
            y[VB]
        } else {
            y[V]
        };
        let kinetic = self.sys.load.kinetic_energy(body_v);
        let potential = self.sys.load.mass * self.g * y[Z];
        let gas = self.gas_energy(y);
        let audit = EnergyAudit {
            supply: y[ES],
            tank: y[ET],
            throttling: y[ETH],
            friction: y[EF],
            gas_stored: gas,
            kinetic,
            residual: y[ES] - (y[ET] + y[ETH] + y[EF] + gas + kinetic + potential + ctx.impact),
            ..EnergyAudit::default()
        };
        (audit, potential)
    }

    /// Stance for `dt` under a valve so nearly closed that the load's inertia plays no
    /// part (a controller's hold at its set point): the state at its end, or `None` where
    /// the leg must be integrated. The load's velocity relaxes to the valve's force
    /// balance F(v) - B*v = m*g (eq. 14 with a = 0) with the time constant tau = m/c,
    /// c = -d(F - B*v)/dv; the orifice makes c grow as 1/u^2 (p_b ~ (A_b v / (K u))^2),
    /// so at u ~ 1e-8 tau is ~1 ns, and the explicit stepper, held to its stability
    /// limit ~3 tau, takes ~10^6 steps a period (this once held the node in one period).
    /// With tau below [`CREEP_RELAXATION`] of the period the initial layer decays as
    /// exp(-dt/tau) < e^-1000: the load creeps at the balance velocity (the singular
    /// limit, as the massless piston's `free_piston_velocity`), one Euler step over the
    /// period (the creep's rates change on the hold's own time scale, ~0.07 s at the
    /// docs' PD gains, so the step's error is ~1e-4 of a creep of ~1e-11 m). A period in
    /// which an event could fire (a sign change of its function) is integrated.
    pub fn creep(&self, y: &State, ctx: &Ctx, dt: f64) -> Option<State> {
        let u = ctx.opening();
        if ctx.phase != Phase::Stance || u == 0.0 {
            return None;
        }
        let (m, mode) = (self.sys.load.mass, ctx.mode);
        let excess = |y: &State, v: f64| self.hydraulics(y, v, mode, u).net_push - m * self.g;
        let v0 = self.balance_velocity(y, mode, u)?;
        // c from central differences over 0.1 % of the creep (the orifice's p_b is
        // smooth in v there).
        let dv = (1e-3 * v0.abs()).max(1e-18);
        let c = (excess(y, v0 - dv) - excess(y, v0 + dv)) / (2.0 * dv);
        if !(c > 0.0 && m / c < CREEP_RELAXATION * dt) {
            return None;
        }
        let mut y0 = *y;
        y0[V] = v0;
        y0[VB] = v0;
        let lo0 = self.outputs(&y0, ctx);
        let mut y1 = y0 + self.rhs(&y0, &lo0, ctx) * dt;
        let v1 = self.balance_velocity(&y1, mode, u)?;
        y1[V] = v1;
        y1[VB] = v1;
        // The initial layer's and the period's change of kinetic energy is the valve's
        // throttling (the balance holds: no other force does work on it).
        let kinetic = |v: f64| self.sys.load.kinetic_energy(v);
        y1[ETH] += kinetic(y[V]) - kinetic(v1);
        let g0 = self.events(&y0, &lo0, ctx);
        let g1 = self.events(&y1, &self.outputs(&y1, ctx), ctx);
        if g0.iter().chain(&g1).any(|g| g.is_nan() || *g <= 0.0) {
            return None;
        }
        Some(y1)
    }

    /// The load's velocity where the valve's push balances its weight, F(v) - B*v = m*g
    /// (the push falls monotonically with v; Brent's method to round-off: a handful of
    /// evaluations, where bisection from the valve's range took up to ~1,100 in every
    /// stance period of a live run); `None` outside the valve's range.
    fn balance_velocity(&self, y: &State, mode: AccumulatorMode, u: f64) -> Option<f64> {
        let sys = &self.sys;
        let vmax = 4.0 * sys.valve.rated_flow / sys.cylinder.area_b()
            * (sys.supply_pressure / sys.valve.rated_pressure_drop)
                .sqrt()
                .max(1.0);
        let weight = sys.load.mass * self.g;
        let f = |v: f64| self.hydraulics(y, v, mode, u).net_push - weight;
        if !(f(-vmax) > 0.0 && f(vmax) < 0.0) {
            return None;
        }
        Some(find_root(f, -vmax, vmax, 0.0))
    }

    /// The push ends: takeoff bookkeeping, then flight (vertical) or the end (horizontal).
    fn takeoff(
        &self,
        y: &mut State,
        ctx: &mut Ctx,
        t: f64,
        reason: EndReason,
        peaks: &Peaks,
        reports: &mut Vec<Report>,
    ) -> Transition {
        // Once: after the push is spent (the separation event) the body leaves.
        if self.vertical && reason == EndReason::ValveCutoff && !ctx.cut_done && !ctx.stopping {
            // The controller reverses the valve to retract the leg (or closes it, which
            // locks the massless leg where it is). Reversed, a charged accumulator can
            // still feed chamber A faster than the valve drains it: the free piston would
            // then extend faster than the body rises, i.e. the foot still pushes on the
            // ground. The push goes on with the reversed valve until the leg's push is
            // spent (the separation event), and the body leaves then, faster than the
            // controller's cutoff asked for. Without this the foot went into the ground
            // at once, and the "landing" that followed with the body still rising never
            // found its bottom (hop 31 of `hopper_sim hop --hops 100 --height 30mm`).
            let u = if self.leg.landing_extension - y[X] >= -1e-12 {
                0.0
            } else {
                -self.leg.reposition_opening
            };
            let mode = self.mode_for(y, y[V], u);
            if u != 0.0 && self.hydraulics(y, y[V], mode, u).net_push > 0.0 {
                ctx.u = u;
                ctx.mode = mode;
                ctx.cut_done = true;
                return Transition::Continue;
            }
        }
        // A bounce (closed or reversed valve: the gas alone pushed) or the top stop. An
        // open valve's slow takeoff is the massless leg outrunning its valve-limited
        // flow: the foot follows at once and lands, a creep the rule must not stutter.
        let bounce = ctx.opening() <= 0.0 || reason == EndReason::StrokeEnd;
        if self.vertical && bounce && y[V] < self.leg.rest_velocity {
            return self.come_to_rest(y, ctx, t, reason, peaks, reports);
        }
        let cur = &mut ctx.hop;
        cur.takeoff_time = t;
        cur.takeoff_velocity = y[V];
        cur.takeoff_reason = reason;
        cur.takeoff_extension = y[X];
        cur.takeoff_height = y[Z];
        cur.kinetic_energy = self.sys.load.kinetic_energy(y[V]);
        cur.gas_energy_at_takeoff = self.gas_energy(y);
        cur.apex_time = t;
        y[VB] = y[V];
        ctx.phase = Phase::Flight;
        ctx.foot_clear = false;
        if !self.vertical {
            ctx.hop.supply_energy = y[ES] - ctx.supply_at_push;
            ctx.hop.book_peaks(peaks);
            ctx.hops_done += 1;
            reports.push(Report::HopDone(ctx.hop));
            return Transition::End;
        }
        // Retract the leg to its landing extension during flight. A leg that took off
        // shorter than that is held where it is: extending it could put the foot back on
        // the ground before the apex.
        let dx = self.leg.landing_extension - y[X];
        ctx.u = if dx >= -1e-12 || ctx.stopping {
            0.0
        } else {
            -self.leg.reposition_opening
        };
        ctx.leg_locked = ctx.u == 0.0;
        y[V] = 0.0;
        ctx.mode = self.mode_for(y, 0.0, ctx.opening());
        // A takeoff at the stroke end whose gas still out-pushes the valve starts the
        // flight on the stop (the stroke-end event cannot fire at its own zero).
        ctx.at_stroke_end = !ctx.leg_locked
            && y[X] >= self.sys.cylinder.stroke
            && self.free_piston_velocity(y, ctx.mode, ctx.opening()) > 0.0;
        reports.push(Report::Takeoff(ctx.hop));
        Transition::Continue
    }

    /// The rest rule (`leg.rest_velocity`): a takeoff this slow would be a flight of
    /// less than 2*v_rest/g that a rigid foot and ground cannot stand for. The body stays
    /// in contact and stops: its kinetic energy goes to the impact loss (a plastic
    /// settle, as the compressible leg's foot impacts), and the hop ends here with no
    /// flight, at rest in stance (a live run holds it there until the valve moves it).
    fn come_to_rest(
        &self,
        y: &mut State,
        ctx: &mut Ctx,
        t: f64,
        reason: EndReason,
        peaks: &Peaks,
        reports: &mut Vec<Report>,
    ) -> Transition {
        ctx.impact += self.sys.load.kinetic_energy(y[V]);
        y[V] = 0.0;
        y[VB] = 0.0;
        let cur = &mut ctx.hop;
        cur.rests_at(t, reason, y[X], y[Z]);
        cur.gas_energy_at_takeoff = self.gas_energy(y);
        cur.supply_energy = y[ES] - ctx.supply_at_push;
        cur.book_peaks(peaks);
        ctx.hops_done += 1;
        ctx.phase = Phase::Stance;
        ctx.u = 0.0;
        ctx.mode = self.mode_for(y, 0.0, ctx.opening());
        reports.push(Report::HopDone(ctx.hop));
        Transition::End
    }

    /// A hop's peaks run from its push's start to the next push's start (the landing
    /// force from touchdown to the bottom of the landing).
    fn restart_push_peaks(peaks: &mut Peaks) {
        for k in [peak::POWER, peak::P_A, peak::P_B, peak::P_GAS, peak::OIL] {
            peaks[k] = 0.0;
        }
    }

    /// A safe stop at t (a cancelled command), applied with
    /// [`crate::sim::driver::Simulation::intervene`]: the valve closes now and no push follows.
    /// - stance, load moving: a closed 4-way valve blocks chamber B, so the piston stops
    ///   and the load leaves at its velocity (as at the controller's cutoff); a vertical
    ///   leg then flies and lands as below;
    /// - stance at rest: the closed valve holds the load where it is; the run ends;
    /// - flight: the leg is held at its current extension (no retraction) and lands on
    ///   the closed valve, where the accumulator's gas takes the body (without one, the
    ///   controller's landing through the valve to tank);
    /// - landing: as it is; the run ends at the bottom of the landing.
    pub fn stop(
        &self,
        t: f64,
        y: &mut State,
        ctx: &mut Ctx,
        peaks: &Peaks,
        reports: &mut Vec<Report>,
    ) -> Transition {
        ctx.stopping = true;
        match ctx.phase {
            Phase::Stance if y[V] > 0.0 => {
                self.takeoff(y, ctx, t, EndReason::ValveCutoff, peaks, reports)
            }
            Phase::Stance => {
                ctx.u = 0.0;
                Transition::End
            }
            Phase::Flight => {
                ctx.u = 0.0;
                ctx.leg_locked = true;
                ctx.at_stroke_end = false;
                ctx.mode = self.mode_for(y, 0.0, ctx.opening());
                Transition::Continue
            }
            Phase::Landing => Transition::Continue,
        }
    }

    /// Accumulator empty or charging: switch the right-hand side.
    #[inline]
    fn switch_accumulator(
        &self,
        t: f64,
        y: &mut State,
        ctx: &mut Ctx,
        peaks: &Peaks,
        reports: &mut Vec<Report>,
    ) -> Transition {
        let switch = |kind, y: &State| {
            Report::Switch(SwitchEvent {
                time: t,
                kind,
                position: y[X],
                velocity: y[V],
            })
        };
        let v = self.outputs(y, ctx).v;
        if ctx.mode == AccumulatorMode::Holding {
            // Exactly empty: gas back at V0 and P0.
            if let Some(a) = self.sys.accumulator {
                y[GAS] = a.volume;
            }
            ctx.mode = AccumulatorMode::Empty;
            reports.push(switch(SwitchKind::AccumulatorEmpty, y));
            if ctx.phase == Phase::Stance
                && self.hydraulics(y, v, ctx.mode, ctx.opening()).net_push <= 0.0
            {
                // The valve alone cannot keep chamber A above zero, or cannot push:
                // the load leaves here.
                return self.takeoff(y, ctx, t, EndReason::Separation, peaks, reports);
            }
        } else {
            ctx.mode = AccumulatorMode::Holding;
            reports.push(switch(SwitchKind::AccumulatorCharging, y));
        }
        Transition::Continue
    }

    /// Touchdown: the massless leg takes the body's velocity.
    #[inline]
    fn touchdown(&self, t: f64, y: &mut State, ctx: &mut Ctx, peaks: &mut Peaks) {
        ctx.hop.touchdown_time = Some(t);
        ctx.hop.touchdown_velocity = Some(y[VB]);
        ctx.at_stroke_end = false;
        y[V] = y[VB];
        y[Z] = y[X];
        ctx.phase = Phase::Landing;
        // Closed valve: the accumulator catches the body. Without one, land through
        // the valve to tank.
        ctx.u = if self.sys.accumulator.is_some() {
            0.0
        } else {
            -self.leg.reposition_opening
        };
        ctx.mode = self.mode_for(y, y[V], ctx.opening());
        ctx.gas_at_touchdown = self.gas_energy(y);
        let f = self.hydraulics(y, y[V], ctx.mode, ctx.opening()).force;
        peaks[peak::LEG_FORCE] = f;
        ctx.hop.peak_landing_force = Some(f);
    }

    /// Bottom of the landing: energy recovered, then the next push (unless the run is
    /// done, stopping, or too weak to lift the body again).
    #[inline]
    fn landing_bottom(
        &self,
        t: f64,
        y: &mut State,
        ctx: &mut Ctx,
        peaks: &mut Peaks,
        reports: &mut Vec<Report>,
    ) -> Transition {
        y[V] = 0.0;
        y[VB] = 0.0;
        let cur = &mut ctx.hop;
        cur.peak_landing_force = Some(peaks[peak::LEG_FORCE]);
        cur.landing_energy_recovered = Some(self.gas_energy(y) - ctx.gas_at_touchdown);
        cur.landing_bottom_extension = Some(y[X]);
        cur.supply_energy = y[ES] - ctx.supply_at_push;
        cur.book_peaks(peaks);
        ctx.hops_done += 1;
        let done = ctx.hop;
        if ctx.hops_done >= self.hops || ctx.stopping {
            reports.push(Report::HopDone(done));
            return Transition::End;
        }
        let next = Hop {
            index: done.index + 1,
            push_start_time: t,
            touchdown_time: None,
            touchdown_velocity: None,
            peak_landing_force: None,
            landing_energy_recovered: None,
            landing_bottom_extension: None,
            apex_height: 0.0,
            ..done
        };
        ctx.hop = next;
        ctx.supply_at_push = y[ES];
        ctx.phase = Phase::Stance;
        ctx.u = self.push_opening;
        ctx.mode = self.mode_for(y, 0.0, ctx.opening());
        ctx.leg_locked = false;
        ctx.apex_seen = false;
        ctx.cut_done = false;
        Self::restart_push_peaks(peaks);
        peaks[peak::LEG_FORCE] = f64::NEG_INFINITY;
        let push = self.hydraulics(y, 0.0, ctx.mode, ctx.opening()).net_push;
        if push <= self.sys.load.mass * self.g {
            // Too weak to lift the body again: the run ends here.
            reports.push(Report::HopDone(done));
            return Transition::End;
        }
        reports.push(Report::HopDone(done));
        Transition::Continue
    }
}

impl HybridModel<N, K> for PaperLeg {
    type Ctx = Ctx;
    type Event = Event;
    type Outputs = LegOutputs;
    type Sample = HopSample;
    type Report = Report;

    const EVENTS: [Event; K] = [
        Event::StrokeEnd,
        Event::LegRetracted,
        Event::LandingBottom,
        Event::Separation,
        Event::Touchdown,
        Event::BottomedOut,
        Event::Accumulator,
        Event::ValveCutoff,
        Event::Apex,
    ];

    #[inline]
    fn outputs(&self, y: &State, ctx: &Ctx) -> LegOutputs {
        let u = ctx.opening();
        let v = match ctx.phase {
            Phase::Flight if ctx.at_stroke_end => 0.0,
            Phase::Flight => self.free_piston_velocity(y, ctx.mode, u),
            _ => y[V],
        };
        LegOutputs {
            o: self.hydraulics(y, v, ctx.mode, u),
            v,
        }
    }

    #[inline]
    fn rhs(&self, y: &State, lo: &LegOutputs, ctx: &Ctx) -> State {
        let o = &lo.o;
        let mut d = State::zeros();
        d[X] = lo.v;
        match ctx.phase {
            Phase::Flight => {
                d[Z] = y[VB];
                d[VB] = -self.g;
            }
            _ => {
                // eq. 14 with the body's weight.
                let a = o.acceleration - self.g;
                d[V] = a;
                d[Z] = y[V];
                d[VB] = a;
            }
        }
        if ctx.mode == AccumulatorMode::Holding {
            d[GAS] = o.q_c;
        }
        d[ES] = o.supply_power;
        d[ET] = o.tank_power;
        d[ETH] = o.throttle_power;
        d[EF] = o.friction_power;
        d
    }

    #[inline]
    /// Arms touchdown once the foot is clear of the ground (1 um). At takeoff z - x is 0
    /// up to rounding, and the driver compares it with the stance's unarmed value: armed
    /// at once, a rounding <= 0 fired it at the takeoff instant.
    fn after_step(&self, y: &State, _lo: &LegOutputs, ctx: &mut Ctx) -> bool {
        if ctx.phase == Phase::Flight && !ctx.foot_clear && y[Z] - y[X] > 1e-6 {
            ctx.foot_clear = true;
            return true;
        }
        false
    }

    fn events(&self, y: &State, lo: &LegOutputs, ctx: &Ctx) -> [f64; K] {
        let acc = self.acc_event(y, lo.v, ctx.mode, ctx.opening());
        let mut g = [1.0; K];
        g[6] = acc;
        match ctx.phase {
            Phase::Stance => {
                g[0] = self.sys.cylinder.stroke - y[X];
                g[3] = lo.o.net_push;
                if let (Some(vc), false) = (ctx.v_cut, ctx.cut_done) {
                    g[7] = vc - y[V];
                }
            }
            Phase::Flight => {
                if ctx.at_stroke_end {
                    // Leaves the stop when the push at rest falls to zero.
                    g[3] = lo.o.net_push;
                } else if !ctx.leg_locked {
                    g[0] = self.sys.cylinder.stroke - y[X];
                    g[1] = y[X] - self.leg.landing_extension;
                }
                if ctx.foot_clear {
                    g[4] = y[Z] - y[X];
                }
                if !ctx.apex_seen {
                    g[8] = y[VB];
                }
            }
            Phase::Landing => {
                g[2] = -y[V];
                g[5] = y[X];
            }
        }
        g
    }

    fn on_event(
        &self,
        event: Event,
        t: f64,
        y: &mut State,
        ctx: &mut Ctx,
        peaks: &mut Peaks,
        reports: &mut Vec<Report>,
    ) -> Result<Transition, SimError> {
        use Transition::{Continue, End};
        Ok(match (ctx.phase, event) {
            (_, Event::Accumulator) => self.switch_accumulator(t, y, ctx, peaks, reports),
            (Phase::Stance, Event::StrokeEnd) => {
                y[X] = self.sys.cylinder.stroke;
                self.takeoff(y, ctx, t, EndReason::StrokeEnd, peaks, reports)
            }
            (Phase::Stance, Event::Separation) => {
                let reason = if ctx.cut_done {
                    EndReason::ValveCutoff
                } else {
                    EndReason::Separation
                };
                self.takeoff(y, ctx, t, reason, peaks, reports)
            }
            (Phase::Stance, Event::ValveCutoff) => {
                self.takeoff(y, ctx, t, EndReason::ValveCutoff, peaks, reports)
            }
            (Phase::Flight, Event::StrokeEnd) => {
                // The free piston reaches its outer stop: it rests there.
                y[X] = self.sys.cylinder.stroke;
                ctx.at_stroke_end = true;
                ctx.mode = self.mode_for(y, 0.0, ctx.opening());
                Continue
            }
            (Phase::Flight, Event::Separation) => {
                // Chamber A has drained enough: the piston leaves the stop.
                ctx.at_stroke_end = false;
                ctx.mode = self.mode_for(y, self.outputs(y, ctx).v, ctx.opening());
                Continue
            }
            (Phase::Flight, Event::LegRetracted) => {
                // Leg at its landing extension: close the valve and hold it there.
                y[X] = self.leg.landing_extension;
                ctx.u = 0.0;
                ctx.leg_locked = true;
                ctx.mode = self.mode_for(y, 0.0, ctx.opening());
                Continue
            }
            (Phase::Flight, Event::Apex) => {
                ctx.apex_seen = true;
                ctx.hop.apex_time = t;
                ctx.hop.apex_height = y[Z] - ctx.hop.takeoff_height;
                reports.push(Report::Apex(ctx.hop));
                Continue
            }
            (Phase::Flight, Event::Touchdown) => {
                self.touchdown(t, y, ctx, peaks);
                Continue
            }
            (Phase::Landing, Event::LandingBottom) => {
                self.landing_bottom(t, y, ctx, peaks, reports)
            }
            (Phase::Landing, Event::BottomedOut) => {
                // Bottomed out: the leg hit its end stop. The run ends here.
                ctx.hop.landing_bottom_extension = Some(0.0);
                ctx.hop.peak_landing_force = Some(peaks[peak::LEG_FORCE]);
                ctx.hop.supply_energy = y[ES] - ctx.supply_at_push;
                ctx.hop.book_peaks(peaks);
                ctx.hops_done += 1;
                reports.push(Report::HopDone(ctx.hop));
                End
            }
            _ => Continue,
        })
    }

    fn sample(&self, t: f64, y: &State, lo: &LegOutputs, ctx: &Ctx) -> HopSample {
        let (o, v) = (&lo.o, lo.v);
        let phase = ctx.phase;
        let acc = match phase {
            Phase::Flight => 0.0,
            _ => o.acceleration - self.g,
        };
        HopSample {
            sample: Sample {
                time: t,
                p_supply: self.sys.supply_pressure,
                p_tank: self.sys.tank_pressure,
                p_a: o.p_a,
                p_b: o.p_b,
                p_gas: o.p_gas,
                q_valve: o.q_v,
                q_accumulator: o.q_c,
                q_a: o.q_a,
                q_b: o.q_b,
                gas_volume: y[GAS],
                position: y[X],
                velocity: v,
                acceleration: acc,
                force: o.force,
                power: o.force * v,
                valve_opening: ctx.opening(),
                in_contact: phase != Phase::Flight,
                accumulator_holding: ctx.mode == AccumulatorMode::Holding,
            },
            phase,
            height: y[Z],
            body_velocity: if phase == Phase::Flight { y[VB] } else { y[V] },
        }
    }

    #[inline]
    fn peak_quantities(&self, y: &State, lo: &LegOutputs, ctx: &Ctx) -> Peaks {
        let mut q = [f64::NEG_INFINITY; peak::COUNT];
        let o = &lo.o;
        q[peak::POWER] = o.force * lo.v;
        q[peak::P_A] = o.p_a;
        q[peak::P_B] = o.p_b;
        q[peak::P_GAS] = o.p_gas;
        if let Some(a) = self.sys.accumulator {
            q[peak::OIL] = a.oil_volume(y[GAS]);
        }
        if ctx.phase == Phase::Landing {
            q[peak::LEG_FORCE] = o.force;
        }
        q
    }

    /// The chain rule through [`PaperActuator::pressure_rates`]: F' = A_a p_a' - A_b p_b'
    /// (eq. 13), (F v)' = F' v + F v'. In flight the massless piston's velocity is the
    /// root of a force balance (no cheap derivative): `None`, every step is probed.
    #[inline]
    fn peak_rates(&self, y: &State, lo: &LegOutputs, dy: &State, ctx: &Ctx) -> Option<Peaks> {
        if ctx.phase == Phase::Flight {
            return None;
        }
        let o = &lo.o;
        let core = Self::core_state(y, lo.v);
        let (dp_a, dp_b, dp_gas) =
            self.sys
                .pressure_rates(&core, o, ctx.mode, ctx.opening(), dy[V], dy[GAS]);
        let df = self.sys.cylinder.force(dp_a, dp_b);
        let mut r = [0.0; peak::COUNT];
        r[peak::POWER] = df * lo.v + o.force * dy[V];
        r[peak::P_A] = dp_a;
        r[peak::P_B] = dp_b;
        r[peak::P_GAS] = dp_gas;
        r[peak::OIL] = -dy[GAS];
        if ctx.phase == Phase::Landing {
            r[peak::LEG_FORCE] = df;
        }
        Some(r)
    }

    fn set_valve(&self, y: &State, ctx: &mut Ctx, u: Option<f64>) -> bool {
        if ctx.external == u {
            return false;
        }
        ctx.external = u;
        let v = self.outputs(y, ctx).v;
        ctx.mode = self.mode_for(y, v, ctx.opening());
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::leg::Orientation;

    /// The peak rates are the peak quantities' derivatives along f (central differences
    /// over 1 ns), in stance and landing, every accumulator mode, open, part-open,
    /// reversed and closed, extending and retracting; flight has none.
    #[test]
    fn peak_rates_are_the_peak_quantities_derivatives() {
        let p = ActuatorParams::default();
        let model = PaperLeg::new(&p, &LegParams::default(), 1, 1.0);
        let (y0, ctx0, _) = model.initial(None);
        let (mut checked, mut worst) = (0, 0.0f64);
        for phase in [Phase::Stance, Phase::Landing, Phase::Flight] {
            for mode in [
                AccumulatorMode::Holding,
                AccumulatorMode::Empty,
                AccumulatorMode::Disabled,
            ] {
                for u in [1.0, 0.7, -0.6, 0.0] {
                    for v in [0.4, -0.3] {
                        let mut y = y0;
                        y[X] = 0.03;
                        y[V] = v;
                        y[GAS] = 0.8 * p.accumulator.volume;
                        let ctx = Ctx {
                            phase,
                            mode,
                            u,
                            ..ctx0.clone()
                        };
                        let q = |y: &State| model.peak_quantities(y, &model.outputs(y, &ctx), &ctx);
                        let o = model.outputs(&y, &ctx);
                        let f = model.rhs(&y, &o, &ctx);
                        let Some(r) = model.peak_rates(&y, &o, &f, &ctx) else {
                            assert_eq!(phase, Phase::Flight);
                            continue;
                        };
                        let (e, n) = super::super::peaks::rate_errors(q, &y, &f, &r);
                        worst = worst.max(e);
                        checked += n;
                    }
                }
            }
        }
        assert!(checked > 100, "{checked}");
        // Every rate within its difference's round-off (measured: none beyond it).
        crate::accuracy::within(
            "peak rates against central differences (relative)",
            worst,
            2e-15,
        );
    }

    /// [`LegStepper`] forms its inner stages for the first [`ND`] states only, which is
    /// exact only if the right-hand side never reads the rest: changing the energy
    /// integrals changes no output, derivative or event function, in any phase, mode or
    /// valve opening.
    #[test]
    fn right_hand_side_reads_only_the_first_nd_states() {
        let params = ActuatorParams::default();
        for orientation in [Orientation::Horizontal, Orientation::Vertical] {
            for acc in [true, false] {
                let mut p = params;
                p.accumulator.enabled = acc;
                let leg = LegParams {
                    orientation,
                    ..LegParams::default()
                };
                let model = PaperLeg::new(&p, &leg, 3, 1.0);
                let (y0, ctx0, _) = model.initial(None);
                for phase in [Phase::Stance, Phase::Flight, Phase::Landing] {
                    for mode in [
                        AccumulatorMode::Holding,
                        AccumulatorMode::Empty,
                        AccumulatorMode::Disabled,
                    ] {
                        for u in [1.0, 0.4, 0.0, -0.6] {
                            let mut y = y0;
                            y[X] = 0.03;
                            y[V] = 0.7;
                            y[GAS] = 0.8 * p.accumulator.volume;
                            y[Z] = 0.05;
                            y[VB] = 0.5;
                            let ctx = Ctx {
                                phase,
                                mode,
                                u,
                                ..ctx0.clone()
                            };
                            let mut y2 = y;
                            for (k, e) in (ND..N).enumerate() {
                                y2[e] = 1.0 + k as f64;
                            }
                            let (o1, o2) = (model.outputs(&y, &ctx), model.outputs(&y2, &ctx));
                            assert_eq!(format!("{o1:?}"), format!("{o2:?}"));
                            assert_eq!(model.rhs(&y, &o1, &ctx), model.rhs(&y2, &o2, &ctx));
                            let (g1, g2) =
                                (model.events(&y, &o1, &ctx), model.events(&y2, &o2, &ctx));
                            assert_eq!(format!("{g1:?}"), format!("{g2:?}"));
                        }
                    }
                }
            }
        }
    }
}
