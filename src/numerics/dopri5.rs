//! Dormand-Prince 5(4) with the 4th-order continuous extension (Hairer, Norsett & Wanner,
//! "Solving ODEs I", II.5 and II.6; coefficients as in their DOPRI5 code). FSAL: the last
//! stage of an accepted step is the first of the next.

use nalgebra::SVector;

use super::control::attempt_size;
use super::control::Tolerances;
use super::stepper::StepFailure;
use super::stepper::{DenseStep, Ode, StageFn, Stages, StepControl, Stepper};

type V<const N: usize> = SVector<f64, N>;

// Nodes and coupling coefficients of the Butcher tableau.
const C2: f64 = 1.0 / 5.0;
const C3: f64 = 3.0 / 10.0;
const C4: f64 = 4.0 / 5.0;
const C5: f64 = 8.0 / 9.0;
const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
const A71: f64 = 35.0 / 384.0;
const A73: f64 = 500.0 / 1113.0;
const A74: f64 = 125.0 / 192.0;
const A75: f64 = -2187.0 / 6784.0;
const A76: f64 = 11.0 / 84.0;
// Error estimate: 5th minus embedded 4th order weights.
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;
// Dense output.
const D1: f64 = -12715105075.0 / 11282082432.0;
const D3: f64 = 87487479700.0 / 32700410799.0;
const D4: f64 = -10690763975.0 / 1880347072.0;
const D5: f64 = 701980252875.0 / 199316789632.0;
const D6: f64 = -1453857185.0 / 822651844.0;
const D7: f64 = 69997945.0 / 29380423.0;

/// One accepted step with its dense output polynomial on [t0, t0 + h].
#[derive(Debug, Clone, Copy)]
pub struct Step<const N: usize> {
    pub t0: f64,
    pub h: f64,
    pub y0: V<N>,
    pub y1: V<N>,
    /// Derivative at the start of the step (its first stage).
    pub f0: V<N>,
    /// Derivative at the end of the step (FSAL stage).
    pub f1: V<N>,
    r: [V<N>; 4],
}

impl<const N: usize> Step<N> {
    pub fn t1(&self) -> f64 {
        self.t0 + self.h
    }

    /// State at time t in [t0, t0 + h] from the 4th-order continuous extension.
    #[inline]
    pub fn eval(&self, t: f64) -> V<N> {
        let th = (t - self.t0) / self.h;
        let th1 = 1.0 - th;
        self.y0 + (self.r[0] + (self.r[1] + (self.r[2] + self.r[3] * th1) * th) * th1) * th
    }

    /// The same step cut short at `t` (for a step that ends at an event): the state at
    /// `t` comes from the dense output.
    pub fn truncated_state(&self, t: f64) -> V<N> {
        if t >= self.t1() {
            self.y1
        } else {
            self.eval(t)
        }
    }
}

/// Adaptive DOPRI5 stepper. Call [`Dopri5::reset`] after any discontinuity of the
/// right-hand side, then [`Dopri5::step`] repeatedly.
///
/// The right-hand side reads only the state's first `D` components (default all); the
/// rest are quadratures (energy integrals) it never reads. The inner stages' states are
/// then formed for the first D only (the others keep y's values, which nothing reads);
/// y1, the error estimate and the dense output still cover all N. The results are the
/// full method's, bit for bit.
#[derive(Debug, Clone)]
pub struct Dopri5<const N: usize, const D: usize = N> {
    pub tol: Tolerances<N>,
    /// Largest step allowed (s).
    pub max_step: f64,
    /// Smallest step allowed before the stepper reports failure (s).
    pub min_step: f64,
    h: f64,
    f0: Option<V<N>>,
    pub accepted: usize,
    pub rejected: usize,
    pub evaluations: usize,
}

impl<const N: usize, const D: usize> Dopri5<N, D> {
    pub fn new(tol: Tolerances<N>, max_step: f64) -> Self {
        assert!(D <= N, "read part larger than the state");
        Dopri5 {
            tol,
            max_step,
            min_step: 1e-14,
            h: 0.0,
            f0: None,
            accepted: 0,
            rejected: 0,
            evaluations: 0,
        }
    }

    /// Forget the FSAL stage and pick a new first step at the next call (after a switch).
    pub fn reset(&mut self) {
        self.f0 = None;
    }

    /// The step size the next call starts from (0 before the first step).
    pub fn next_step_size(&self) -> f64 {
        self.h
    }

    /// Takes one accepted step from (t, y), no further than `t_end`.
    pub fn step<F: StageFn<N>>(
        &mut self,
        f: &mut F,
        t: f64,
        y: &V<N>,
        t_end: f64,
    ) -> Result<Step<N>, StepFailure> {
        let k1 = match self.f0 {
            Some(k) => k,
            None => {
                let k = f.end(t, y);
                self.evaluations += 1;
                self.h = self.tol.initial_step(5, self.max_step, f, t, y, &k);
                self.evaluations += 1;
                k
            }
        };
        let mut h = self.h.min(self.max_step);
        loop {
            let last;
            (h, last) = attempt_size(t, h, t_end, self.min_step)?;
            // The inner stages' states, first D components only (the same operations, in
            // the same order, as the vector expressions y + (sum a_ij k_j) h).
            let mut z = *y;
            for i in 0..D {
                z[i] = y[i] + k1[i] * (A21 * h);
            }
            let k2 = f.stage(t + C2 * h, &z);
            for i in 0..D {
                z[i] = y[i] + (k1[i] * A31 + k2[i] * A32) * h;
            }
            let k3 = f.stage(t + C3 * h, &z);
            for i in 0..D {
                z[i] = y[i] + (k1[i] * A41 + k2[i] * A42 + k3[i] * A43) * h;
            }
            let k4 = f.stage(t + C4 * h, &z);
            for i in 0..D {
                z[i] = y[i] + (k1[i] * A51 + k2[i] * A52 + k3[i] * A53 + k4[i] * A54) * h;
            }
            let k5 = f.stage(t + C5 * h, &z);
            for i in 0..D {
                z[i] = y[i]
                    + (k1[i] * A61 + k2[i] * A62 + k3[i] * A63 + k4[i] * A64 + k5[i] * A65) * h;
            }
            let k6 = f.stage(t + h, &z);
            let y1 = y + (k1 * A71 + k3 * A73 + k4 * A74 + k5 * A75 + k6 * A76) * h;
            let k7 = f.end(t + h, &y1);
            self.evaluations += 6;
            let e = (k1 * E1 + k3 * E3 + k4 * E4 + k5 * E5 + k6 * E6 + k7 * E7) * h;
            let err = self.tol.err_norm(y, &y1, &e);
            if err <= 1.0 || !err.is_finite() && h <= self.min_step {
                // Accepted: next step from the usual safety-factor rule.
                let fac = if err == 0.0 {
                    5.0
                } else {
                    (0.9 * err.powf(-0.2)).clamp(0.2, 5.0)
                };
                self.accepted += 1;
                if !last {
                    self.h = (h * fac).min(self.max_step);
                }
                self.f0 = Some(k7);
                let ydiff = y1 - y;
                let bspl = k1 * h - ydiff;
                let r = [
                    ydiff,
                    bspl,
                    ydiff - k7 * h - bspl,
                    (k1 * D1 + k3 * D3 + k4 * D4 + k5 * D5 + k6 * D6 + k7 * D7) * h,
                ];
                return Ok(Step {
                    t0: t,
                    h,
                    y0: *y,
                    y1,
                    f0: k1,
                    f1: k7,
                    r,
                });
            }
            self.rejected += 1;
            let fac = if err.is_finite() {
                (0.9 * err.powf(-0.2)).clamp(0.1, 0.9)
            } else {
                0.1
            };
            h *= fac;
            if h < self.min_step {
                return Err(StepFailure { t, h });
            }
        }
    }
}

// The driver's traits (stepper.rs) for this method.

impl<const N: usize> DenseStep<N> for Step<N> {
    fn t0(&self) -> f64 {
        self.t0
    }
    fn t1(&self) -> f64 {
        Step::t1(self)
    }
    fn y0(&self) -> &V<N> {
        &self.y0
    }
    fn y1(&self) -> &V<N> {
        &self.y1
    }
    fn f0(&self) -> &V<N> {
        &self.f0
    }
    fn f1(&self) -> &V<N> {
        &self.f1
    }
    #[inline]
    fn eval(&self, t: f64) -> V<N> {
        Step::eval(self, t)
    }
}

impl<const N: usize, const D: usize, P: Ode<N> + ?Sized> Stepper<N, P> for Dopri5<N, D> {
    #[inline]
    fn step(&mut self, p: &P, t: f64, y: &V<N>, t_end: f64) -> Result<Step<N>, StepFailure> {
        Dopri5::step(self, &mut Stages(p), t, y, t_end)
    }
}

impl<const N: usize, const D: usize> StepControl<N> for Dopri5<N, D> {
    type Step = Step<N>;
    fn reset(&mut self) {
        Dopri5::reset(self)
    }
    fn accepted(&self) -> usize {
        self.accepted
    }
    fn next_step_size(&self) -> f64 {
        Dopri5::next_step_size(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::accuracy::within;

    /// Harmonic oscillator: the solution and the dense output stay on the exact circle,
    /// and the global error shrinks with the tolerance at close to 5th order.
    #[test]
    fn oscillator_accuracy_and_dense_output() {
        let mut errs = vec![];
        // The global and the dense errors in units of rtol: the worst of the tolerances.
        let (mut global, mut dense): (f64, f64) = (0.0, 0.0);
        for &rtol in &[1e-6, 1e-8, 1e-10] {
            let tol = Tolerances {
                rtol,
                atol: V::<2>::repeat(rtol),
            };
            let mut s = Dopri5::<2>::new(tol, 1.0);
            let mut f = |_t: f64, y: &V<2>| V::<2>::new(y[1], -y[0]);
            let (mut t, mut y) = (0.0, V::<2>::new(1.0, 0.0));
            let mut worst_dense: f64 = 0.0;
            while t < 10.0 {
                let st = s.step(&mut f, t, &y, 10.0).unwrap();
                let tm = st.t0 + 0.37 * st.h;
                let ym = st.eval(tm);
                worst_dense = worst_dense.max((ym[0] - tm.cos()).abs());
                t = st.t1();
                y = st.y1;
            }
            let e = (y[0] - 10f64.cos()).abs().max((y[1] + 10f64.sin()).abs());
            global = global.max(e / rtol);
            dense = dense.max(worst_dense / rtol);
            errs.push(e);
        }
        // Measured: 4.4 rtol at most, at the end and in the dense output; each 100x
        // tighter rtol takes the error down by 100x (ratio 0.0093 at most).
        within("global error at t = 10 (of rtol)", global, 40.0);
        within("dense output error (of rtol)", dense, 40.0);
        let fall = errs.windows(2).map(|w| w[1] / w[0]).fold(0.0, f64::max);
        within(
            "global error ratio per 100x tighter rtol, largest",
            fall,
            0.1,
        );
    }
}
