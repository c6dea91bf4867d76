//! Variant 2 on the compressible model ([`hopper_actuator::model::compressible_actuator`]), run when
//! a `fidelity.*` effect (or seal friction, or gas heat exchange) is on, stepped by RODAS3
//! with the hydraulics' analytic Jacobian. The chamber pressures are the FMU's states, with
//! the spool (opening and rate), the throttled gas volume and the gas temperature where
//! those effects are on, and the energy integrals. The piston's position and velocity come
//! from the mechanical side and are held constant over a communication step (zero-order
//! hold, FMI 3.0's piecewise-constant inputs), as in the paper-model force element:
//!
//! ```text
//! y = the compressible model's state (x, v, p_a, p_b, u, u', V_gas, T, energies)
//! x, v: the inputs at the step's start, dx/dt = dv/dt = 0 inside the step
//! C_A(x)*dp_a/dt = q_v + q_c - q_l - A_p*v,  C_B(x)*dp_b/dt = q_l + alpha*A_p*v - q_b
//! event: the accumulator starts holding oil or gives back the last of it
//! ```
//!
//! Holding x while v moves the piston leaves the chamber volumes at the step's start value
//! (off by A_p*v*h at most, 4.9e-7 m^3 at 1 m/s and 1 ms); the pressures settle in well
//! under a millisecond (oil compliance over the valve's flow slope), so they follow the
//! held v quasi-statically and the volume lag does not show beyond the coupling itself.
//! The load (`load.*`) belongs to the mechanical side: its viscous friction is not
//! integrated here; the piston seals' friction (a cylinder setting) is, and is an output.

use hopper_actuator::model::compressible_actuator::{idx, CompressibleActuator, Outputs, N, ND};
use hopper_actuator::model::paper_actuator::AccumulatorMode;
use hopper_actuator::numerics::control::Tolerances;
use hopper_actuator::numerics::rosenbrock::Rosenbrock;
use hopper_actuator::params::actuator::ActuatorParams;
use hopper_actuator::sim::compressible_leg;
use hopper_actuator::sim::hybrid::{peak, HybridJacobian, HybridModel, Peaks, Transition};
use hopper_actuator::sim::outcome::{Sample, SwitchEvent, SwitchKind};
use hopper_actuator::sim::SimError;
use nalgebra::SMatrix;

pub use hopper_actuator::model::compressible_actuator::State;

pub const K: usize = 1;

/// The only event: the accumulator empties or starts holding oil.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct AccumulatorSwitch;

/// The accumulator's mode and the valve command (the spool's input, or the opening
/// itself without spool dynamics).
#[derive(Debug, Clone, PartialEq)]
pub struct Ctx {
    pub mode: AccumulatorMode,
    pub u: f64,
}

#[derive(Debug, Clone, Copy)]
pub struct CompressibleForce {
    pub sys: CompressibleActuator,
    /// Typical magnitudes of the states (for the tolerances).
    pub scales: State,
}

impl CompressibleForce {
    pub fn new(p: &ActuatorParams) -> Self {
        let sys = CompressibleActuator::new(p, 0.0);
        let c = &sys.cylinder;
        let ps = sys.supply_pressure;
        let e = ps * c.area_a * c.stroke;
        // States of effects that are off stay constant: an infinite scale leaves them out
        // of the error norm (as in the compressible leg).
        let off = f64::INFINITY;
        let (temp, heat) = match sys.gas_heat {
            Some(h) => (h.temperature, e),
            None => (off, off),
        };
        let seal = if sys.seal.is_some() { e } else { off };
        let omega = sys.spool.map_or(off, |s| s.omega);
        let vol = sys.accumulator.map_or(off, |a| a.volume);
        let scales = State::from_column_slice(&[
            c.stroke,
            sys.valve.rated_flow / c.area_a,
            ps,
            ps,
            1.0,
            omega,
            vol,
            temp,
            // Supply, tank, valve, (load friction: the mechanical side's), inlet, leakage,
            // compression, seal friction, gas heat.
            e,
            e,
            e,
            off,
            e,
            e,
            e,
            seal,
            heat,
        ]);
        CompressibleForce { sys, scales }
    }

    /// At rest at x = 0, both chambers at tank pressure, spool closed, gas at V0; valve
    /// commanded to `u`.
    pub fn initial(&self, u: f64) -> (State, Ctx) {
        let y = self.sys.initial_state();
        let ctx = Ctx {
            mode: self.sys.mode_for(&y),
            u,
        };
        (y, ctx)
    }

    /// The RODAS3 stepper at `rtol`, with absolute tolerances from the states' scales.
    pub fn stepper(&self, rtol: f64, max_step: f64) -> Rosenbrock<N, ND> {
        Rosenbrock::new(
            Tolerances {
                rtol,
                atol: self.scales * rtol,
            },
            max_step,
        )
    }

    /// New kinematic inputs from the mechanical side (held until the next ones).
    pub fn set_kinematics(y: &mut State, x: f64, v: f64) {
        y[idx::X] = x;
        y[idx::V] = v;
    }

    /// The hydraulic state the model reads: without spool dynamics the opening is the
    /// command itself.
    #[inline]
    fn hydraulic(&self, y: &State, ctx: &Ctx) -> State {
        let mut h = *y;
        if self.sys.spool.is_none() {
            h[idx::SPOOL] = ctx.u;
        }
        h
    }

    /// Gas energy (J) in the current mode.
    pub fn gas_energy(&self, y: &State, ctx: &Ctx) -> f64 {
        self.sys.gas_energy(&self.hydraulic(y, ctx), ctx.mode)
    }
}

impl HybridModel<N, K> for CompressibleForce {
    type Ctx = Ctx;
    type Event = AccumulatorSwitch;
    type Outputs = Outputs;
    type Sample = Sample;
    type Report = SwitchEvent;

    const EVENTS: [AccumulatorSwitch; K] = [AccumulatorSwitch];

    #[inline]
    fn outputs(&self, y: &State, ctx: &Ctx) -> Outputs {
        self.sys.outputs(&self.hydraulic(y, ctx), ctx.mode)
    }

    #[inline]
    fn rhs(&self, y: &State, o: &Outputs, ctx: &Ctx) -> State {
        let mut d = self
            .sys
            .derivative_commanded(&self.hydraulic(y, ctx), o, ctx.mode, ctx.u);
        // The kinematics are held inputs; the load's friction is the mechanical side's.
        d[idx::X] = 0.0;
        d[idx::V] = 0.0;
        d[idx::E_FRICTION] = 0.0;
        if self.sys.spool.is_none() {
            d[idx::SPOOL] = 0.0;
        }
        d
    }

    fn events(&self, y: &State, _o: &Outputs, ctx: &Ctx) -> [f64; K] {
        [self.sys.accumulator_event(
            y[idx::P_A],
            y[idx::GAS_VOLUME],
            y[idx::TEMPERATURE],
            ctx.mode,
        )]
    }

    fn on_event(
        &self,
        _event: AccumulatorSwitch,
        t: f64,
        y: &mut State,
        ctx: &mut Ctx,
        _peaks: &mut Peaks,
        reports: &mut Vec<SwitchEvent>,
    ) -> Result<Transition, SimError> {
        ctx.mode = self.sys.switch_accumulator(y, ctx.mode);
        reports.push(SwitchEvent {
            time: t,
            kind: if ctx.mode == AccumulatorMode::Holding {
                SwitchKind::AccumulatorCharging
            } else {
                SwitchKind::AccumulatorEmpty
            },
            position: y[idx::X],
            velocity: y[idx::V],
        });
        Ok(Transition::Continue)
    }

    fn sample(&self, t: f64, y: &State, o: &Outputs, ctx: &Ctx) -> Sample {
        compressible_leg::sample_of(&self.sys, t, y, o, ctx.mode)
    }

    const TRACKS_PEAKS: bool = false;

    fn peak_quantities(&self, _y: &State, _o: &Outputs, _ctx: &Ctx) -> Peaks {
        [f64::NEG_INFINITY; peak::COUNT]
    }

    fn set_valve(&self, _y: &State, ctx: &mut Ctx, u: Option<f64>) -> bool {
        let u = u.unwrap_or(ctx.u);
        if u == ctx.u {
            return false;
        }
        ctx.u = u;
        true
    }
}

impl HybridJacobian<N, K, ND> for CompressibleForce {
    /// The hydraulics' analytic columns ([`CompressibleActuator::jacobian_columns`]) with
    /// the rows of the held x and v and of the load's friction integral at 0; without
    /// spool dynamics the opening is no state (its row and column 0).
    fn jacobian(&self, y: &State, o: &Outputs, ctx: &Ctx) -> SMatrix<f64, N, ND> {
        let mut j = SMatrix::<f64, N, ND>::zeros();
        self.sys
            .jacobian_columns(&self.hydraulic(y, ctx), o, ctx.mode, &mut j);
        for r in [idx::X, idx::V, idx::E_FRICTION] {
            j.row_mut(r).fill(0.0);
        }
        if self.sys.spool.is_none() {
            j.row_mut(idx::SPOOL).fill(0.0);
            j.column_mut(idx::SPOOL).fill(0.0);
        }
        j
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::accuracy::within;
    use hopper_actuator::params::fidelity::FidelityParams;

    /// The Jacobian against central differences of the right-hand side, with every effect
    /// on and off, in both accumulator modes.
    #[test]
    fn jacobian_matches_finite_differences() {
        // The worst relative error beyond the central difference's round-off.
        let mut worst: f64 = 0.0;
        for (spool, throttle, leak, heat) in [
            (false, false, false, false),
            (true, false, false, false),
            (false, true, false, false),
            (false, false, true, true),
            (true, true, true, true),
        ] {
            let mut p = ActuatorParams {
                fidelity: FidelityParams::compressible(),
                ..ActuatorParams::default()
            };
            p.fidelity.spool.enabled = spool;
            p.fidelity.accumulator_throttle.enabled = throttle;
            p.fidelity.leakage.enabled = leak;
            if heat {
                p.accumulator.thermal_time_constant = 0.7;
            }
            let m = CompressibleForce::new(&p);
            let (mut y, mut ctx) = m.initial(0.8);
            CompressibleForce::set_kinematics(&mut y, 0.04, 0.7);
            y[idx::P_A] = 110e5;
            y[idx::P_B] = 30e5;
            y[idx::SPOOL] = 0.6;
            y[idx::SPOOL_RATE] = 20.0;
            y[idx::GAS_VOLUME] = 33e-6;
            y[idx::TEMPERATURE] = 310.0;
            for mode in [AccumulatorMode::Holding, AccumulatorMode::Empty] {
                ctx.mode = mode;
                let f = |y: &State| m.rhs(y, &m.outputs(y, &ctx), &ctx);
                let j = m.jacobian(&y, &m.outputs(&y, &ctx), &ctx);
                let f0 = f(&y);
                let steps = [1e-7, 1e-6, 10.0, 10.0, 1e-6, 1e-3, 1e-11, 1e-4];
                for (c, &h) in steps.iter().enumerate() {
                    let (mut yp, mut ym) = (y, y);
                    yp[c] += h;
                    ym[c] -= h;
                    let fd = (f(&yp) - f(&ym)) / (2.0 * h);
                    for r in 0..N {
                        let noise = 1e3 * f64::EPSILON * f0[r].abs() / h;
                        let excess = (fd[r] - j[(r, c)]).abs() - noise;
                        if excess > 0.0 {
                            worst = worst.max(excess / fd[r].abs().max(j[(r, c)].abs()));
                        }
                    }
                }
                assert_eq!(f0[idx::X], 0.0);
                assert_eq!(f0[idx::V], 0.0);
            }
        }
        // Every entry within its difference's round-off (measured: none beyond it).
        within(
            "Jacobian against central differences (relative)",
            worst,
            2e-15,
        );
    }
}
