//! The hopping leg on the compressible model ([`crate::model::compressible_actuator`]) as a
//! [`HybridModel`], stepped by RODAS3 with its analytic Jacobian. Same hop cycle and
//! outputs as the paper-fidelity leg ([`super::paper_leg`]), with what compressible oil
//! changes; the compressible jump is its horizontal, one-hop, full-effort scenario:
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
//!   + seal friction + gas heat + 0.5*m*vb^2 + 0.5*m_f*vf^2 + m*g*z + m_f*g*z_f
//!   + impact losses.
//! F_net includes the piston's seal friction F_f(v) (internal to the leg, like B*v).
//! ```
//!

use nalgebra::{SMatrix, SVector};

use super::hybrid::{peak, HybridJacobian, HybridModel, Peaks, Transition};
use super::outcome::{EndReason, EnergyAudit, Sample, SwitchEvent, SwitchKind};
use super::SimError;
use crate::model::compressible_actuator::{
    self as c_nd, idx as c, CompressibleActuator, Outputs, State as HState,
};
use crate::model::paper_actuator::AccumulatorMode;
use crate::numerics::control::Tolerances;
use crate::numerics::rosenbrock::Rosenbrock;
use crate::params::actuator::ActuatorParams;
use crate::params::leg::{LegParams, Orientation};
use crate::sim::outcome::{Hop, HopSample, Phase};

/// The compressible model's dynamic states (HD) and energy integrals (HE).
pub const HD: usize = c_nd::ND;
const HE: usize = c_nd::NE;
/// Dynamic states: the compressible model's HD, then z and vb.
pub const ND: usize = HD + 2;
/// With the compressible model's energy integrals.
pub const N: usize = ND + HE;
pub type St = SVector<f64, N>;
pub const X: usize = c::X;
pub const V: usize = c::V;
pub const Z: usize = HD;
pub const VB: usize = HD + 1;
/// Offset of the energy integrals (the compressible state's `E_SUPPLY..`).
pub const E0: usize = ND;
pub const ES: usize = E0;

/// The compressible model's state from the leg's.
#[inline]
pub fn hydraulic(y: &St) -> HState {
    let mut h = HState::zeros();
    h.fixed_rows_mut::<HD>(0).copy_from(&y.fixed_rows::<HD>(0));
    h.fixed_rows_mut::<HE>(c::E_SUPPLY)
        .copy_from(&y.fixed_rows::<HE>(E0));
    h
}

/// A trace sample of the compressible model at (t, y) with outputs `o`.
pub fn sample_of(
    sys: &CompressibleActuator,
    t: f64,
    y: &HState,
    o: &Outputs,
    mode: AccumulatorMode,
) -> Sample {
    let v = y[c::V];
    Sample {
        time: t,
        p_supply: sys.supply_pressure,
        p_tank: sys.tank_pressure,
        p_a: o.p_a,
        p_b: o.p_b,
        p_gas: o.p_gas,
        q_valve: o.q_v,
        q_accumulator: o.q_c,
        q_a: o.q_a,
        q_b: o.q_b,
        gas_volume: o.gas_volume,
        position: y[c::X],
        velocity: v,
        acceleration: o.acceleration,
        force: o.force,
        power: o.force * v,
        valve_opening: o.opening,
        in_contact: true,
        accumulator_holding: mode == AccumulatorMode::Holding,
    }
}

/// The leg at its end stop (held there by the hydraulic force).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Lock {
    Free,
    /// x = 0
    Bottom,
    /// x = L
    Top,
}

/// The valve command law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Command {
    Hold(f64),
    /// Flight position loop on the leg extension, to `x_ref` (m).
    Position(f64),
}

/// The leg's event kinds. The discriminant is the slot in the event function array; the
/// order is the tie priority within a phase.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Event {
    /// Stance: L - x.
    StrokeEnd = 0,
    /// Stance or flight on the bottom stop: the push (stance: beyond the weight) turns
    /// positive.
    LeaveBottomStop = 1,
    /// Flight: L - x.
    HitTopStop = 2,
    /// Flight on the top stop: F_net turns negative.
    LeaveTopStop = 3,
    /// Landing: -v, the body stops falling.
    LandingBottom = 4,
    /// Stance: the ground reaction F_net + m_f*g falls to zero.
    Liftoff = 5,
    /// Flight: x reaches 0.
    HitBottomStop = 6,
    /// Landing: x reaches 0.
    BottomedOut = 7,
    /// The accumulator starts holding oil or gives back the last of it.
    Accumulator = 8,
    /// Stance: v reaches the controller's cutoff velocity.
    ValveCutoff = 9,
    /// Flight: the body's velocity falls to zero.
    Apex = 10,
    /// Stance after the cutoff: v falls to zero (the body comes to rest on the oil).
    RestOnOil = 11,
    /// Flight: the foot height z - x falls to zero.
    Touchdown = 12,
}

/// Number of event kinds.
pub const K: usize = 13;

use crate::sim::outcome::LegEvent as Report;

/// Phase, accumulator mode, stop, valve command, the controller's flags and the hop's
/// bookkeeping.
#[derive(Debug, Clone, PartialEq)]
pub struct Ctx {
    pub phase: Phase,
    pub mode: AccumulatorMode,
    pub lock: Lock,
    pub cmd: Command,
    /// An external valve command overriding the controller's.
    pub external: Option<f64>,
    /// The liftoff event is armed once the ground reaction has been > 0.
    pub armed: bool,
    pub apex_seen: bool,
    /// The foot has been above the ground this flight (arms touchdown).
    pub foot_clear: bool,
    /// The controller's cutoff velocity for this push.
    pub v_cut: Option<f64>,
    pub cut_done: bool,
    /// Energy lost in plastic impacts so far (J).
    pub impact: f64,
    pub hop: Hop,
    pub supply_at_push: f64,
    pub gas_at_touchdown: f64,
    pub hops_done: u32,
    /// A safe stop was asked for ([`CompressibleLeg::stop`]): the valve stays closed, no
    /// further push.
    pub stopping: bool,
}

/// The compressible leg: the actuator, the leg's bodies and controller, the scenario.
#[derive(Debug, Clone, Copy)]
pub struct CompressibleLeg {
    pub sys: CompressibleActuator,
    pub m: f64,
    pub m_f: f64,
    pub mu: f64,
    pub g: f64,
    pub gain: f64,
    pub u_r: f64,
    pub vertical: bool,
    pub landing_extension: f64,
    /// The rest rule's takeoff velocity (m/s, `leg.rest_velocity`).
    pub rest_velocity: f64,
    pub spool: bool,
    /// Typical magnitudes of the state components (for the tolerances).
    pub scales: St,
    /// Hops to run.
    pub hops: u32,
    /// The valve opening of a push.
    pub push_opening: f64,
}

impl CompressibleLeg {
    pub fn new(
        p: &ActuatorParams,
        leg: &LegParams,
        hops: u32,
        push_opening: f64,
    ) -> Result<Self, SimError> {
        let vertical = leg.orientation == Orientation::Vertical;
        let sys = CompressibleActuator::new(p, 0.0);
        let m = p.load.mass;
        let x = sys.cylinder.stroke;
        let vs = sys.valve.rated_flow / sys.cylinder.area_a;
        let ps = sys.supply_pressure;
        let omega = sys.spool.map_or(1.0, |s| s.omega);
        let vol = sys.accumulator.map_or(1e-6, |a| a.volume);
        let e = ps * sys.cylinder.area_a * x;
        // States of effects that are off stay constant: an infinite scale leaves them out
        // of the error norm (see `Tolerances`), so the step control is exactly as without.
        let off = f64::INFINITY;
        let (temp, heat) = match sys.gas_heat {
            Some(h) => (h.temperature, e),
            None => (off, off),
        };
        let seal = if sys.seal.is_some() { e } else { off };
        let scales = St::from_column_slice(&[
            x, vs, ps, ps, 1.0, omega, vol, temp, x, vs, e, e, e, e, e, e, e, seal, heat,
        ]);
        Ok(CompressibleLeg {
            sys,
            hops: hops.max(1),
            push_opening,
            m,
            m_f: leg.foot_mass,
            mu: m * leg.foot_mass / (m + leg.foot_mass),
            g: if vertical { leg.gravity } else { 0.0 },
            gain: leg.position_gain,
            u_r: leg.reposition_opening,
            vertical,
            landing_extension: leg.landing_extension,
            rest_velocity: leg.rest_velocity,
            spool: sys.spool.is_some(),
            scales,
        })
    }

    /// The valve command u_cmd: the external one, else the controller's law.
    #[inline]
    fn command(&self, y: &St, ctx: &Ctx) -> f64 {
        if let Some(u) = ctx.external {
            return u;
        }
        match ctx.cmd {
            Command::Hold(u) => u,
            Command::Position(x_ref) => (self.gain * (x_ref - y[X])).clamp(-self.u_r, self.u_r),
        }
    }

    /// The actuator with the command applied, and its state.
    #[inline]
    /// The valve command and the hydraulic state (the actuator itself is not copied: only
    /// the spool's equation reads the command).
    fn hydraulics(&self, y: &St, ctx: &Ctx) -> (f64, HState) {
        let u = self.command(y, ctx);
        let mut h = hydraulic(y);
        if !self.spool {
            // Without spool dynamics the opening is the command itself.
            h[c::SPOOL] = u;
        }
        (u, h)
    }

    #[inline]
    fn leg_outputs(&self, y: &St, ctx: &Ctx) -> Outputs {
        let (_, h) = self.hydraulics(y, ctx);
        self.sys.outputs(&h, ctx.mode)
    }

    /// dy/dt at y with its outputs `o`.
    #[inline]
    fn derivative_from(&self, y: &St, o: &Outputs, ctx: &Ctx) -> St {
        let (u, h) = self.hydraulics(y, ctx);
        let dh = self.sys.derivative_commanded(&h, o, ctx.mode, u);
        let mut d = St::zeros();
        d.fixed_rows_mut::<HD>(0).copy_from(&dh.fixed_rows::<HD>(0));
        d.fixed_rows_mut::<HE>(E0)
            .copy_from(&dh.fixed_rows::<HE>(c::E_SUPPLY));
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
        d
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
    #[cfg(test)]
    fn leg_jacobian(&self, y: &St, ctx: &Ctx) -> SMatrix<f64, N, ND> {
        self.leg_jacobian_with(y, &self.leg_outputs(y, ctx), ctx)
    }

    /// [`Self::leg_jacobian`] with the outputs at y already known.
    fn leg_jacobian_with(&self, y: &St, o: &Outputs, ctx: &Ctx) -> SMatrix<f64, N, ND> {
        let (_, h) = self.hydraulics(y, ctx);
        let sys = &self.sys;
        // The actuator's columns straight into the leg's rows (hydraulic, then energy).
        let mut j = SMatrix::<f64, N, ND>::zeros();
        sys.jacobian_columns(&h, o, ctx.mode, &mut LegRows(&mut j));
        let du_dx = match (ctx.external, ctx.cmd) {
            (None, Command::Position(x_ref)) if (self.gain * (x_ref - y[X])).abs() < self.u_r => {
                -self.gain
            }
            _ => 0.0,
        };
        // (The rows z and vb are still 0 here: the column operations leave them so.)
        if du_dx != 0.0 {
            if let Some(sp) = sys.spool {
                j[(c::SPOOL_RATE, c::X)] += sp.omega * sp.omega * du_dx;
            } else {
                let col = j.column(c::SPOOL).into_owned();
                let mut cx = j.column_mut(c::X);
                cx += col * du_dx;
            }
        }
        if !self.spool {
            // The opening is the command, not a state.
            j.column_mut(c::SPOOL).fill(0.0);
            j.row_mut(c::SPOOL).fill(0.0);
        }
        // Mechanics: the actuator's v row is d(F_net)/dy / m (the load's equation).
        let r_a = j.fixed_view::<1, HD>(c::V, 0).into_owned();
        j.row_mut(X).fill(0.0);
        j.row_mut(V).fill(0.0);
        let free = ctx.lock == Lock::Free;
        match ctx.phase {
            Phase::Stance | Phase::Landing => {
                j[(X, V)] = 1.0;
                j[(Z, V)] = 1.0;
                if free {
                    j.fixed_view_mut::<1, HD>(V, 0).copy_from(&r_a);
                    j.fixed_view_mut::<1, HD>(VB, 0).copy_from(&r_a);
                }
            }
            Phase::Flight => {
                j[(Z, VB)] = 1.0;
                if free {
                    j[(X, V)] = 1.0;
                    j.fixed_view_mut::<1, HD>(V, 0)
                        .copy_from(&(r_a * (self.m / self.mu)));
                    j.fixed_view_mut::<1, HD>(VB, 0).copy_from(&r_a);
                }
            }
        }
        j
    }

    /// Foot velocity (m/s).
    pub fn foot_velocity(&self, y: &St, phase: Phase) -> f64 {
        match phase {
            Phase::Flight => y[VB] - y[V],
            _ => 0.0,
        }
    }

    pub fn kinetic(&self, y: &St, phase: Phase) -> f64 {
        let vf = self.foot_velocity(y, phase);
        0.5 * self.m * y[VB] * y[VB] + 0.5 * self.m_f * vf * vf
    }

    pub fn potential(&self, y: &St) -> f64 {
        self.g * (self.m * y[Z] + self.m_f * (y[Z] - y[X]))
    }

    pub fn gas_energy(&self, y: &St, mode: AccumulatorMode) -> f64 {
        self.sys.gas_energy(&hydraulic(y), mode)
    }

    fn leg_sample(&self, t: f64, y: &St, o: &Outputs, ctx: &Ctx) -> HopSample {
        let d = self.derivative_from(y, o, ctx);
        let mut sample = sample_of(&self.sys, t, &hydraulic(y), o, ctx.mode);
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

impl CompressibleLeg {
    /// The [`peak`] quantities from the outputs they need.
    fn peaks_of(&self, y: &St, o: &c_nd::PeakOutputs, ctx: &Ctx) -> Peaks {
        let mut q = [f64::NEG_INFINITY; peak::COUNT];
        q[peak::POWER] = o.force * y[V];
        q[peak::P_A] = o.p_a;
        q[peak::P_B] = o.p_b;
        q[peak::P_GAS] = o.p_gas;
        if let Some(a) = self.sys.accumulator {
            q[peak::OIL] = a.volume - o.gas_volume;
        }
        if ctx.phase == Phase::Landing {
            q[peak::LEG_FORCE] = o.force;
        }
        q
    }
}

/// The leg's Jacobian as the actuator's [`c_nd::JacobianSink`]: its hydraulic rows are
/// the leg's first HD, its energy rows the leg's from E0 on (z and vb between them).
struct LegRows<'a>(&'a mut SMatrix<f64, N, ND>);

impl c_nd::JacobianSink for LegRows<'_> {
    #[inline]
    fn set_column(&mut self, col: usize, c: &HState) {
        // Contiguous slices of the column-major storage (strided row views cost ~3x).
        let dst = &mut self.0.data.0[col];
        dst[..HD].copy_from_slice(&c.as_slice()[..HD]);
        dst[E0..].copy_from_slice(&c.as_slice()[c::E_SUPPLY..]);
    }
    #[inline]
    fn set(&mut self, row: usize, col: usize, v: f64) {
        let r = if row < HD {
            row
        } else {
            row - c::E_SUPPLY + E0
        };
        self.0[(r, col)] = v;
    }
}

/// The leg's RODAS3 stepper: the Jacobian's ND columns, the LU on the hydraulics' HD
/// (z and vb are passive: dz/dt = v or vb, dvb/dt from the hydraulics, and nothing reads
/// either, so they are solved after the LU). Without heat exchange the gas temperature
/// (the last hydraulic state) is inert and the LU is 7 x 7.
pub type LegStepper = Rosenbrock<N, ND, HD, { c::TEMPERATURE }>;

impl CompressibleLeg {
    /// The RODAS3 stepper at `rtol`, with absolute tolerances from the problem's scales.
    pub fn stepper(&self, rtol: f64, max_step: f64) -> LegStepper {
        let mut s = Rosenbrock::new(
            Tolerances {
                rtol,
                atol: self.scales * rtol,
            },
            max_step,
        );
        s.reduced = self.sys.gas_heat.is_none();
        s
    }

    /// At rest at the start of the first push (on the bottom stop until the push exceeds
    /// the weight).
    pub fn initial(&self, v_cut: Option<f64>) -> (St, Ctx) {
        let h0 = self.sys.initial_state();
        let mut y = St::zeros();
        y.fixed_rows_mut::<HD>(0).copy_from(&h0.fixed_rows::<HD>(0));
        let mut ctx = Ctx {
            phase: Phase::Stance,
            mode: self.sys.mode_for(&h0),
            lock: Lock::Free,
            cmd: Command::Hold(0.0),
            external: None,
            armed: false,
            apex_seen: false,
            foot_clear: false,
            v_cut: None,
            cut_done: false,
            impact: 0.0,
            hop: Hop::starting(1, 0.0),
            supply_at_push: 0.0,
            gas_at_touchdown: 0.0,
            hops_done: 0,
            stopping: false,
        };
        let f = self.leg_outputs(&y, &ctx).net_push;
        if f - self.m * self.g <= 0.0 {
            ctx.lock = Lock::Bottom;
        }
        self.start_push(&y, &mut ctx, v_cut);
        (y, ctx)
    }

    /// The stall force less the weight (N): must be > 0 for the leg to push at all.
    pub fn stall_margin(&self) -> f64 {
        self.sys
            .cylinder
            .force(self.sys.supply_pressure, self.sys.tank_pressure)
            - self.m * self.g
    }

    /// Starts a push from the current state (rest at the bottom of a landing, or t = 0).
    pub fn start_push(&self, y: &St, ctx: &mut Ctx, v_cut: Option<f64>) {
        ctx.phase = Phase::Stance;
        ctx.cmd = Command::Hold(self.push_opening);
        ctx.v_cut = v_cut;
        ctx.cut_done = false;
        ctx.apex_seen = false;
        ctx.foot_clear = false;
        ctx.armed = self.ground_reaction(y, ctx) > 0.0;
        ctx.supply_at_push = y[ES];
    }

    /// Ground reaction on the foot in stance (N): F_net + m_f*g, or the whole weight when
    /// the body rests on the bottom stop.
    fn ground_reaction(&self, y: &St, ctx: &Ctx) -> f64 {
        if ctx.lock == Lock::Bottom {
            return (self.m + self.m_f) * self.g;
        }
        self.leg_outputs(y, ctx).net_push + self.m_f * self.g
    }

    /// The energy audit at y, and the potential energy beside it (J).
    pub fn energy(&self, y: &St, ctx: &Ctx) -> (EnergyAudit, f64) {
        let kinetic = self.kinetic(y, ctx.phase);
        let potential = self.potential(y);
        let gas = self.gas_energy(y, ctx.mode);
        let e = |i: usize| y[E0 + i - c::E_SUPPLY];
        let audit = EnergyAudit {
            supply: e(c::E_SUPPLY),
            tank: e(c::E_TANK),
            throttling: e(c::E_VALVE),
            friction: e(c::E_FRICTION),
            gas_stored: gas,
            kinetic,
            inlet_throttling: e(c::E_INLET),
            leakage: e(c::E_LEAKAGE),
            oil_compression: e(c::E_COMPRESSION),
            seal_friction: e(c::E_SEAL),
            gas_heat: e(c::E_HEAT),
            residual: e(c::E_SUPPLY)
                - (e(c::E_TANK)
                    + e(c::E_VALVE)
                    + e(c::E_FRICTION)
                    + e(c::E_INLET)
                    + e(c::E_LEAKAGE)
                    + e(c::E_COMPRESSION)
                    + e(c::E_SEAL)
                    + e(c::E_HEAT)
                    + gas
                    + kinetic
                    + potential
                    + ctx.impact),
        };
        (audit, potential)
    }

    /// The hop is over (and the run, unless a next push follows).
    fn finish_hop(&self, y: &St, ctx: &mut Ctx, peaks: &Peaks, reports: &mut Vec<Report>) {
        ctx.hop.supply_energy = y[ES] - ctx.supply_at_push;
        ctx.hop.book_peaks(peaks);
        ctx.hops_done += 1;
        reports.push(Report::HopDone(ctx.hop));
    }

    fn takeoff(
        &self,
        y: &mut St,
        ctx: &mut Ctx,
        t: f64,
        reason: EndReason,
        peaks: &Peaks,
        reports: &mut Vec<Report>,
    ) -> Transition {
        if reason == EndReason::StrokeEnd && self.vertical && y[V] < self.rest_velocity {
            // The rest rule at the top stop: the barrel reaches the rod's end too slowly
            // to take the foot along; the body stops there (a plastic impact with the
            // foot on the ground) and stands on the stop while the push presses it up.
            ctx.impact += 0.5 * self.m * y[V] * y[V];
            y[V] = 0.0;
            y[VB] = 0.0;
            let pressed = self.leg_outputs(y, ctx).net_push >= self.m * self.g;
            ctx.lock = if pressed { Lock::Top } else { Lock::Free };
            if ctx.cut_done || ctx.stopping {
                self.rest_on_oil(t, y, ctx, peaks, reports);
                return Transition::End;
            }
            return Transition::Continue;
        }
        if reason == EndReason::StrokeEnd && self.vertical {
            // The barrel hits the rod's end: plastic impact that takes the foot along.
            let v = y[V];
            let vc = self.m * v / (self.m + self.m_f);
            ctx.impact += 0.5 * self.m * v * v - 0.5 * (self.m + self.m_f) * vc * vc;
            y[VB] = vc;
            y[V] = 0.0;
            ctx.lock = Lock::Top;
        } else {
            // The foot leaves at rest: the extension rate is the body's velocity.
            y[VB] = y[V];
            ctx.lock = Lock::Free;
        }
        let cur = &mut ctx.hop;
        cur.takeoff_time = t;
        cur.takeoff_velocity = y[VB];
        cur.takeoff_reason = reason;
        cur.takeoff_extension = y[X];
        cur.takeoff_height = y[Z];
        cur.kinetic_energy = 0.5 * self.m * y[VB] * y[VB];
        cur.gas_energy_at_takeoff = self.gas_energy(y, ctx.mode);
        cur.apex_time = t;
        if !self.vertical {
            self.finish_hop(y, ctx, peaks, reports);
            return Transition::End;
        }
        ctx.phase = Phase::Flight;
        ctx.cmd = if ctx.stopping {
            Command::Hold(0.0)
        } else {
            Command::Position(self.landing_extension.min(y[X]))
        };
        reports.push(Report::Takeoff(ctx.hop));
        Transition::Continue
    }

    /// The hop ends at rest on the oil at (t, y), with no flight (v = 0 already).
    fn rest_on_oil(&self, t: f64, y: &St, ctx: &mut Ctx, peaks: &Peaks, reports: &mut Vec<Report>) {
        ctx.hop.rests_at(t, EndReason::ValveCutoff, y[X], y[Z]);
        self.finish_hop(y, ctx, peaks, reports);
    }

    /// The next hop's push from (t, y), its peaks from scratch.
    fn next_push(&self, t: f64, y: &St, ctx: &mut Ctx, peaks: &mut Peaks) {
        ctx.hop = Hop::starting(ctx.hop.index + 1, t);
        let v_cut = ctx.v_cut;
        self.start_push(y, ctx, v_cut);
        for k in [peak::POWER, peak::P_A, peak::P_B, peak::P_GAS, peak::OIL] {
            peaks[k] = 0.0;
        }
        peaks[peak::LEG_FORCE] = f64::NEG_INFINITY;
    }

    /// The safe stop at (t, y), as [`super::paper_leg::PaperLeg::stop`] on this model: the
    /// valve closes (through the spool when it is on) and stays closed. In a push the
    /// controller's cutoff happens now, and the body lifts off or comes to rest on the
    /// oil as after any cutoff; a vertical leg then flies, lands on the closed valve (the
    /// gas takes the landing) and the run ends at the landing's bottom, with no further
    /// push. In stance not rising (at rest before a push) the run ends at once.
    pub fn stop(&self, y: &St, ctx: &mut Ctx) -> Transition {
        ctx.stopping = true;
        ctx.external = None;
        match ctx.phase {
            Phase::Stance if y[V] <= 0.0 => {
                ctx.cmd = Command::Hold(0.0);
                Transition::End
            }
            Phase::Stance | Phase::Flight => {
                ctx.cut_done = true;
                ctx.cmd = Command::Hold(0.0);
                Transition::Continue
            }
            // Already on the closed valve (or, without accumulator, landing through it).
            Phase::Landing => Transition::Continue,
        }
    }

    /// The accumulator starts holding oil or gives back the last of it.
    fn switch_accumulator(&self, y: &mut St, ctx: &mut Ctx) -> SwitchKind {
        ctx.mode = self.sys.switch_accumulator(y, ctx.mode);
        if ctx.mode == AccumulatorMode::Holding {
            SwitchKind::AccumulatorCharging
        } else {
            SwitchKind::AccumulatorEmpty
        }
    }

    /// Liftoff under the rest rule (`leg.rest_velocity`, see [`LegParams`]): too slow
    /// a liftoff for a hop. The foot stays down and the body stops on the oil: its
    /// kinetic energy goes to the impact loss (a plastic settle).
    #[inline]
    fn slow_liftoff(
        &self,
        t: f64,
        y: &mut St,
        ctx: &mut Ctx,
        peaks: &Peaks,
        reports: &mut Vec<Report>,
    ) -> Transition {
        ctx.impact += 0.5 * self.m * y[V] * y[V];
        y[V] = 0.0;
        y[VB] = 0.0;
        if ctx.cut_done || ctx.stopping {
            // After the controller's cutoff: the hop ends at rest, as at RestOnOil.
            self.rest_on_oil(t, y, ctx, peaks, reports);
            return Transition::End;
        }
        // A live run: the leg stands on its closed oil and gas spring, re-armed once
        // the ground reaction is back above 0 (`after_step`).
        ctx.armed = false;
        Transition::Continue
    }

    /// End stop in flight (top when `top`, else bottom): plastic impact of body and
    /// foot (momentum kept).
    #[inline]
    fn hit_end_stop(&self, top: bool, y: &mut St, ctx: &mut Ctx) {
        let (vb, vf) = (y[VB], self.foot_velocity(y, Phase::Flight));
        let before = self.kinetic(y, Phase::Flight);
        let vc = (self.m * vb + self.m_f * vf) / (self.m + self.m_f);
        y[VB] = vc;
        y[V] = 0.0;
        let (x, lock) = if top {
            (self.sys.cylinder.stroke, Lock::Top)
        } else {
            (0.0, Lock::Bottom)
        };
        y[X] = x;
        ctx.lock = lock;
        ctx.impact += before - self.kinetic(y, Phase::Flight);
    }

    /// Touchdown: the foot stops on the rigid ground; the body keeps its speed.
    #[inline]
    fn touchdown(
        &self,
        t: f64,
        y: &mut St,
        ctx: &mut Ctx,
        peaks: &mut Peaks,
        reports: &mut Vec<Report>,
    ) -> Transition {
        let vf = self.foot_velocity(y, Phase::Flight);
        ctx.impact += 0.5 * self.m_f * vf * vf;
        ctx.hop.touchdown_time = Some(t);
        ctx.hop.touchdown_velocity = Some(y[VB]);
        y[V] = y[VB];
        y[Z] = y[X];
        ctx.phase = Phase::Landing;
        ctx.lock = Lock::Free;
        ctx.cmd = Command::Hold(if self.sys.accumulator.is_some() {
            0.0
        } else {
            -self.u_r
        });
        ctx.gas_at_touchdown = self.gas_energy(y, ctx.mode);
        let f = self.leg_outputs(y, ctx).force;
        peaks[peak::LEG_FORCE] = f;
        ctx.hop.peak_landing_force = Some(f);
        if y[X] <= 0.0 {
            ctx.hop.landing_bottom_extension = Some(0.0);
            self.finish_hop(y, ctx, peaks, reports);
            return Transition::End;
        }
        if y[V] > 0.0 && !ctx.stopping {
            // The foot is down while the body still rises (an external valve that
            // extends the leg in flight): no fall to catch. The hop ends here and the
            // next push starts at once, with the stance's stroke end and liftoff armed
            // (a landing has neither: the leg ran through its stop).
            ctx.hop.landing_energy_recovered = Some(0.0);
            ctx.hop.landing_bottom_extension = Some(y[X]);
            self.finish_hop(y, ctx, peaks, reports);
            if ctx.hops_done >= self.hops {
                return Transition::End;
            }
            self.next_push(t, y, ctx, peaks);
        }
        Transition::Continue
    }

    /// Bottom of the landing: the hop is complete; the next push starts.
    #[inline]
    fn landing_bottom(
        &self,
        t: f64,
        y: &mut St,
        ctx: &mut Ctx,
        peaks: &mut Peaks,
        reports: &mut Vec<Report>,
    ) -> Transition {
        y[V] = 0.0;
        y[VB] = 0.0;
        ctx.hop.peak_landing_force = Some(peaks[peak::LEG_FORCE]);
        ctx.hop.landing_energy_recovered =
            Some(self.gas_energy(y, ctx.mode) - ctx.gas_at_touchdown);
        ctx.hop.landing_bottom_extension = Some(y[X]);
        self.finish_hop(y, ctx, peaks, reports);
        if ctx.hops_done >= self.hops || ctx.stopping {
            return Transition::End;
        }
        self.next_push(t, y, ctx, peaks);
        Transition::Continue
    }
}

impl HybridModel<N, K> for CompressibleLeg {
    type Ctx = Ctx;
    type Event = Event;
    type Outputs = Outputs;
    type Sample = HopSample;
    type Report = Report;

    const EVENTS: [Event; K] = [
        Event::StrokeEnd,
        Event::LeaveBottomStop,
        Event::HitTopStop,
        Event::LeaveTopStop,
        Event::LandingBottom,
        Event::Liftoff,
        Event::HitBottomStop,
        Event::BottomedOut,
        Event::Accumulator,
        Event::ValveCutoff,
        Event::Apex,
        Event::RestOnOil,
        Event::Touchdown,
    ];

    #[inline]
    fn outputs(&self, y: &St, ctx: &Ctx) -> Outputs {
        self.leg_outputs(y, ctx)
    }

    fn outputs_into(&self, y: &St, ctx: &Ctx, out: &mut Outputs) {
        *out = self.leg_outputs(y, ctx);
    }

    #[inline]
    fn rhs(&self, y: &St, o: &Outputs, ctx: &Ctx) -> St {
        self.derivative_from(y, o, ctx)
    }

    /// ```text
    /// stance:  L - x (stroke end) | m*g - F_net (leaves the bottom stop),
    ///          F_net + m_f*g (liftoff, armed once > 0), accumulator, v_cut - v,
    ///          v (after the cutoff: the body stops on the oil without lifting off)
    /// flight:  L - x | F_net (leaves the top stop), x | -F_net (leaves the bottom
    ///          stop), accumulator, vb (apex), z - x (touchdown, once the foot was clear)
    /// landing: -v (bottom of the landing), x (bottoms out), accumulator
    /// ```
    #[inline]
    fn events(&self, y: &St, o: &Outputs, ctx: &Ctx) -> [f64; K] {
        let mut g = [1.0; K];
        let mut set = |e: Event, v: f64| g[e as usize] = v;
        set(
            Event::Accumulator,
            self.sys
                .accumulator_event(y[c::P_A], y[c::GAS_VOLUME], y[c::TEMPERATURE], ctx.mode),
        );
        let f = o.net_push;
        let stroke = self.sys.cylinder.stroke;
        match ctx.phase {
            Phase::Stance => {
                match ctx.lock {
                    Lock::Bottom => set(Event::LeaveBottomStop, self.m * self.g - f),
                    // Standing on the top stop (the rest rule): until the push falls below
                    // the weight.
                    Lock::Top => set(Event::LeaveTopStop, f - self.m * self.g),
                    Lock::Free => set(Event::StrokeEnd, stroke - y[X]),
                }
                if ctx.armed && ctx.lock == Lock::Free {
                    set(Event::Liftoff, f + self.m_f * self.g);
                }
                if let (Some(vc), false) = (ctx.v_cut, ctx.cut_done) {
                    set(Event::ValveCutoff, vc - y[V]);
                }
                if ctx.cut_done {
                    set(Event::RestOnOil, y[V]);
                }
            }
            Phase::Flight => {
                match ctx.lock {
                    Lock::Top => set(Event::LeaveTopStop, f),
                    Lock::Bottom => set(Event::LeaveBottomStop, -f),
                    Lock::Free => {
                        set(Event::HitTopStop, stroke - y[X]);
                        set(Event::HitBottomStop, y[X]);
                    }
                }
                if !ctx.apex_seen {
                    set(Event::Apex, y[VB]);
                }
                if ctx.foot_clear || ctx.apex_seen {
                    set(Event::Touchdown, y[Z] - y[X]);
                }
            }
            Phase::Landing => {
                set(Event::LandingBottom, -y[V]);
                set(Event::BottomedOut, y[X]);
            }
        }
        g
    }

    fn after_step(&self, y: &St, o: &Outputs, ctx: &mut Ctx) -> bool {
        let flags = (ctx.armed, ctx.foot_clear);
        if ctx.phase == Phase::Stance && !ctx.armed && ctx.lock == Lock::Free {
            ctx.armed = o.net_push + self.m_f * self.g > 0.0;
        }
        if ctx.phase == Phase::Flight && y[Z] - y[X] > 1e-6 {
            ctx.foot_clear = true;
        }
        flags != (ctx.armed, ctx.foot_clear)
    }

    fn on_event(
        &self,
        event: Event,
        t: f64,
        y: &mut St,
        ctx: &mut Ctx,
        peaks: &mut Peaks,
        reports: &mut Vec<Report>,
    ) -> Result<Transition, SimError> {
        use Transition::{Continue, End};
        let stroke = self.sys.cylinder.stroke;
        let switch = |kind, y: &St| {
            Report::Switch(SwitchEvent {
                time: t,
                kind,
                position: y[X],
                velocity: y[V],
            })
        };
        Ok(match (ctx.phase, event) {
            (_, Event::Accumulator) => {
                let kind = self.switch_accumulator(y, ctx);
                reports.push(switch(kind, y));
                Continue
            }
            (Phase::Stance, Event::LeaveBottomStop) => {
                ctx.lock = Lock::Free;
                y[V] = 0.0;
                ctx.armed = self.ground_reaction(y, ctx) > 0.0;
                Continue
            }
            (Phase::Stance, Event::StrokeEnd) => {
                y[X] = stroke;
                self.takeoff(y, ctx, t, EndReason::StrokeEnd, peaks, reports)
            }
            (Phase::Stance, Event::Liftoff) if self.vertical && y[V] < self.rest_velocity => {
                self.slow_liftoff(t, y, ctx, peaks, reports)
            }
            (Phase::Stance, Event::Liftoff) => {
                let reason = if ctx.cut_done {
                    EndReason::ValveCutoff
                } else {
                    EndReason::Separation
                };
                self.takeoff(y, ctx, t, reason, peaks, reports)
            }
            (Phase::Stance, Event::RestOnOil) => {
                // Cut off too early to lift off: the body comes to rest on the oil. The
                // hop ends here with no flight.
                y[V] = 0.0;
                y[VB] = 0.0;
                self.rest_on_oil(t, y, ctx, peaks, reports);
                End
            }
            (Phase::Stance, Event::ValveCutoff) => {
                // The controller closes the valve (through the spool when it is on).
                ctx.cut_done = true;
                ctx.cmd = Command::Hold(0.0);
                reports.push(switch(SwitchKind::ValveCutoff, y));
                Continue
            }
            (Phase::Stance, Event::LeaveTopStop) => {
                ctx.lock = Lock::Free;
                ctx.armed = self.ground_reaction(y, ctx) > 0.0;
                Continue
            }
            (Phase::Flight, Event::LeaveTopStop | Event::LeaveBottomStop) => {
                ctx.lock = Lock::Free;
                Continue
            }
            (Phase::Flight, Event::HitTopStop | Event::HitBottomStop) => {
                self.hit_end_stop(event == Event::HitTopStop, y, ctx);
                Continue
            }
            (Phase::Flight, Event::Apex) => {
                ctx.apex_seen = true;
                ctx.hop.apex_time = t;
                ctx.hop.apex_height = y[Z] - ctx.hop.takeoff_height;
                reports.push(Report::Apex(ctx.hop));
                Continue
            }
            (Phase::Flight, Event::Touchdown) => self.touchdown(t, y, ctx, peaks, reports),
            (Phase::Landing, Event::LandingBottom) => {
                self.landing_bottom(t, y, ctx, peaks, reports)
            }
            (Phase::Landing, Event::BottomedOut) => {
                y[X] = 0.0;
                ctx.hop.landing_bottom_extension = Some(0.0);
                ctx.hop.peak_landing_force = Some(peaks[peak::LEG_FORCE]);
                self.finish_hop(y, ctx, peaks, reports);
                End
            }
            _ => Continue,
        })
    }

    fn sample(&self, t: f64, y: &St, o: &Outputs, ctx: &Ctx) -> HopSample {
        self.leg_sample(t, y, o, ctx)
    }

    #[inline]
    fn peak_quantities(&self, y: &St, o: &Outputs, ctx: &Ctx) -> Peaks {
        self.peaks_of(y, &c_nd::PeakOutputs::of(o), ctx)
    }

    /// Without the flows, the oil's stiffness and the friction (a third of the cost).
    fn peak_quantities_at(&self, y: &St, ctx: &Ctx) -> Peaks {
        self.peaks_of(y, &self.sys.peak_outputs(&hydraulic(y), ctx.mode), ctx)
    }

    /// The chain rule through [`CompressibleActuator::peak_output_rates`]:
    /// F' = A_a p_a' - A_b p_b' (eq. 13), (F v)' = F' v + F v'.
    #[inline]
    fn peak_rates(&self, y: &St, o: &Outputs, dy: &St, ctx: &Ctx) -> Option<Peaks> {
        let po = c_nd::PeakOutputs::of(o);
        let (dp_a, dp_b, dp_gas, dv_gas) =
            self.sys
                .peak_output_rates(&hydraulic(y), &hydraulic(dy), ctx.mode, &po);
        let df = self.sys.cylinder.force(dp_a, dp_b);
        let mut r = [0.0; peak::COUNT];
        r[peak::POWER] = df * y[V] + o.force * dy[V];
        r[peak::P_A] = dp_a;
        r[peak::P_B] = dp_b;
        r[peak::P_GAS] = dp_gas;
        r[peak::OIL] = -dv_gas;
        if ctx.phase == Phase::Landing {
            r[peak::LEG_FORCE] = df;
        }
        Some(r)
    }

    fn set_valve(&self, _y: &St, ctx: &mut Ctx, u: Option<f64>) -> bool {
        if ctx.external == u {
            return false;
        }
        ctx.external = u;
        true
    }
}

impl HybridJacobian<N, K, ND> for CompressibleLeg {
    #[inline]
    fn jacobian(&self, y: &St, o: &Outputs, ctx: &Ctx) -> SMatrix<f64, N, ND> {
        self.leg_jacobian_with(y, o, ctx)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::fidelity::FidelityParams;

    /// The leg's analytic Jacobian against central differences of its right-hand side,
    /// in every phase, held and free, with and without spool, gas heat exchange, seal
    /// friction and the accumulator's inlet throttle, inside and outside the position
    /// loop's limits; there too, the structure the split solve needs and the peak probes.
    #[test]
    fn jacobian_matches_finite_differences() {
        let leg = LegParams {
            orientation: Orientation::Vertical,
            ..LegParams::default()
        };
        // The worst relative errors of the Jacobian and of the peak rates.
        let (mut jacobian, mut rates) = (0.0f64, 0.0f64);
        for (spool, heat, seal, throttle) in [
            (false, false, false, false),
            (true, false, false, false),
            (false, true, true, false),
            (true, true, false, false),
            (true, false, true, false),
            (false, false, false, true),
            (true, true, true, true),
        ] {
            let mut p = ActuatorParams {
                fidelity: FidelityParams::compressible(),
                ..ActuatorParams::default()
            };
            p.fidelity.spool.enabled = spool;
            p.fidelity.accumulator_throttle.enabled = throttle;
            p.fidelity.compressibility.air_fraction = 0.005;
            if heat {
                p.accumulator.thermal_time_constant = 0.7;
            }
            if seal {
                p.cylinder.coulomb_friction = 120.0;
                p.cylinder.stribeck_friction = 80.0;
                p.cylinder.stribeck_velocity = 0.5;
                p.cylinder.friction_smoothing_velocity = 0.05;
            }
            let lg = CompressibleLeg::new(&p, &leg, 1, 1.0).unwrap();
            let mut y = St::zeros();
            y[X] = 0.07;
            y[V] = -0.6;
            y[c::P_A] = 95e5;
            y[c::P_B] = 30e5;
            y[c::SPOOL] = -0.3;
            y[c::SPOOL_RATE] = 20.0;
            y[c::GAS_VOLUME] = 35e-6;
            y[c::TEMPERATURE] = 320.0;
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
                        ..lg.initial(None).1
                    };
                    let j = lg.leg_jacobian(&y, &ctx);
                    // z and vb are passive for the split solve of LegStepper: a passive
                    // column is read only by the passive rows before it (z's reads vb).
                    for col in HD..ND {
                        for r in (0..HD).chain(col..N) {
                            assert_eq!(j[(r, col)], 0.0, "{phase:?} {lock:?}: row {r} reads {col}");
                        }
                    }
                    // Without heat exchange the temperature is inert (LegStepper's reduced
                    // 7 x 7 LU): nothing reads it and it does not move.
                    if !heat {
                        assert!(lg.stepper(1e-7, 1e-3).reduced);
                        let t = c::TEMPERATURE;
                        for k in 0..N {
                            assert_eq!(j[(k, t)], 0.0, "{phase:?} {lock:?}: row {k} reads T");
                        }
                        for k in 0..ND {
                            assert_eq!(j[(t, k)], 0.0, "{phase:?} {lock:?}: T reads {k}");
                        }
                    } else {
                        assert!(!lg.stepper(1e-7, 1e-3).reduced);
                    }
                    // The driver's peak probes give the outputs' peak quantities, bit for bit.
                    let o = lg.leg_outputs(&y, &ctx);
                    assert_eq!(
                        lg.peak_quantities_at(&y, &ctx).map(f64::to_bits),
                        lg.peak_quantities(&y, &o, &ctx).map(f64::to_bits)
                    );
                    let f = |y: &St| lg.derivative_from(y, &lg.leg_outputs(y, &ctx), &ctx);
                    let f0 = f(&y);
                    // The peak rates are the peak quantities' derivatives along f.
                    let q = |y: &St| lg.peak_quantities(y, &lg.leg_outputs(y, &ctx), &ctx);
                    let r = lg.peak_rates(&y, &o, &f0, &ctx).unwrap();
                    rates = rates.max(super::super::peaks::rate_errors(q, &y, &f0, &r).0);
                    for col in 0..ND {
                        // Inert states have an infinite scale (and zero columns).
                        let hh = 1e-7 * lg.scales[col].min(1e4);
                        let (mut yp, mut ym) = (y, y);
                        yp[col] += hh;
                        ym[col] -= hh;
                        let fd = (f(&yp) - f(&ym)) / (2.0 * hh);
                        for r in 0..N {
                            let noise = 1e3 * f64::EPSILON * f0[r].abs() / hh;
                            let e = super::super::peaks::fd_error(fd[r], j[(r, col)], noise);
                            jacobian = jacobian.max(e);
                        }
                    }
                }
            }
        }
        // Every entry within its difference's round-off (measured: none beyond it).
        let within = crate::accuracy::within;
        within(
            "Jacobian against central differences (relative)",
            jacobian,
            2e-15,
        );
        within(
            "peak rates against central differences (relative)",
            rates,
            2e-15,
        );
    }

    #[test]
    fn event_slots_are_the_discriminants() {
        for (k, e) in <CompressibleLeg as HybridModel<N, K>>::EVENTS
            .iter()
            .enumerate()
        {
            assert_eq!(*e as usize, k);
        }
    }
}

#[cfg(test)]
mod end_stop_tests {
    use super::*;
    use crate::params::leg::Orientation;

    #[test]
    fn an_end_stop_in_flight_keeps_momentum_and_loses_energy() {
        // A plastic impact of body and foot (they move on together): the momentum
        // m vb + m_f vf is kept, and the kinetic energy lost is what is booked.
        let p = ActuatorParams {
            fidelity: crate::params::fidelity::FidelityParams::compressible(),
            ..ActuatorParams::default()
        };
        let leg = LegParams {
            orientation: Orientation::Vertical,
            ..LegParams::default()
        };
        let model = CompressibleLeg::new(&p, &leg, 1, 1.0).unwrap();
        for (top, vb, v) in [(false, 0.8, -0.6), (true, -0.3, 0.9), (false, -1.2, -0.4)] {
            let (mut y, mut ctx) = model.initial(None);
            ctx.phase = Phase::Flight;
            y[X] = if top { p.cylinder.stroke } else { 0.0 };
            (y[VB], y[V]) = (vb, v);
            let momentum =
                |y: &St| model.m * y[VB] + model.m_f * model.foot_velocity(y, Phase::Flight);
            let (p0, e0, i0) = (momentum(&y), model.kinetic(&y, Phase::Flight), ctx.impact);
            model.hit_end_stop(top, &mut y, &mut ctx);
            crate::accuracy::close_over(
                "momentum kept (kg m/s)",
                momentum(&y),
                p0,
                p0.abs(),
                2e-15,
            );
            assert_eq!(y[V], 0.0, "the foot moves with the body");
            let lost = ctx.impact - i0;
            assert!(lost > 0.0, "a plastic impact loses energy: {lost}");
            crate::accuracy::close_over(
                "the loss booked is the kinetic energy lost (J)",
                model.kinetic(&y, Phase::Flight) + lost,
                e0,
                e0,
                2e-15,
            );
        }
    }
}
