//! RODAS3: a 4-stage, L-stable, stiffly accurate Rosenbrock method of order 3 with an
//! embedded order-2 error estimate (Sandu, Verwer, Blom, Spee, Carmichael, Potra,
//! "Benchmarking stiff ODE solvers for atmospheric chemistry problems II: Rosenbrock
//! solvers", Atmos. Environ. 31 (1997); coefficients as in KPP/FATODE).
//!
//! ```text
//!   G = I/(h*gamma) - J,  J = df/dy(t0, y0)
//!   Y_i = y0 + sum_{j<i} A_ij*K_j,   T_i = t0 + alpha_i*h
//!   G*K_i = f(T_i, Y_i) + sum_{j<i} C_ij/h*K_j + h*gamma_i*df/dt
//!   y1 = y0 + sum M_i*K_i,   err = sum E_i*K_i
//! ```
//! Dense output: cubic Hermite through (y0, f0) and (y1, f1), third order like the
//! method; f1 is the first stage of the next step.
//!
//! The state's first `D` components are the ones the right-hand side reads; the
//! remaining `N - D` are quadratures (energy integrals) whose values it does not read, so
//! the Jacobian has zero columns beyond `D`. Of the D, the first `L` (default D) are the
//! coupled block; states L..D are *passive*: no row below L reads them, and a passive
//! row reads only passive states after it (e.g. the leg's body height z and velocity vb:
//! dz/dt = vb, dvb/dt = f(x, v, p, ..), nothing else reads either). G = I/(h*gamma) - J is
//! then block lower triangular, and the linear solve splits into an LU of the L x L block
//! and an explicit update of the rows L..N, from the last up:
//! `K_i = h*gamma*(r_i + sum_j J_ij*K_j)`, exactly the full solve's result.

use nalgebra::{SMatrix, SVector};

use super::control::{attempt_size, Tolerances};
use super::stepper::StepFailure;
use super::stepper::{DenseStep, Jacobian, StageFn, Stages, StepControl, Stepper};

type V<const N: usize> = SVector<f64, N>;

const GAMMA: f64 = 0.5;
const A31: f64 = 2.0;
const A41: f64 = 2.0;
const A43: f64 = 1.0;
const C21: f64 = 4.0;
const C31: f64 = 1.0;
const C32: f64 = -1.0;
const C41: f64 = 1.0;
const C42: f64 = -1.0;
const C43: f64 = -8.0 / 3.0;
const M1: f64 = 2.0;
const M3: f64 = 1.0;
const M4: f64 = 1.0;
// E = (0, 0, 0, 1): err = K4. alpha = (0, 0, 1, 1), gamma_i = (0.5, 1.5, 0, 0).
const ALPHA3: f64 = 1.0;
const ALPHA4: f64 = 1.0;
const GAMMA1: f64 = 0.5;
const GAMMA2: f64 = 1.5;
/// Order of the error estimate's leading term + 1 (KPP's ELO).
const ELO: f64 = 3.0;

/// One accepted step with its cubic Hermite dense output.
#[derive(Debug, Clone, Copy)]
pub struct RosStep<const N: usize> {
    pub t0: f64,
    pub h: f64,
    pub y0: V<N>,
    pub y1: V<N>,
    pub f0: V<N>,
    pub f1: V<N>,
}

impl<const N: usize> RosStep<N> {
    pub fn t1(&self) -> f64 {
        self.t0 + self.h
    }

    /// State at t in [t0, t0 + h] (cubic Hermite).
    #[inline]
    pub fn eval(&self, t: f64) -> V<N> {
        let s = (t - self.t0) / self.h;
        let s2 = s * s;
        let s3 = s2 * s;
        let h00 = 2.0 * s3 - 3.0 * s2 + 1.0;
        let h10 = s3 - 2.0 * s2 + s;
        let h01 = -2.0 * s3 + 3.0 * s2;
        let h11 = s3 - s2;
        self.y0 * h00 + self.f0 * (h10 * self.h) + self.y1 * h01 + self.f1 * (h11 * self.h)
    }

    /// State at `t`, exactly y1 at or past the step's end.
    pub fn truncated_state(&self, t: f64) -> V<N> {
        if t >= self.t1() {
            self.y1
        } else {
            self.eval(t)
        }
    }
}

/// LU factors with partial pivoting of a small dense matrix, row-major on the stack
/// (nalgebra's `lu()` needs typenum bounds that a generic const dimension cannot name).
struct Lu<const D: usize> {
    m: [[f64; D]; D],
    /// Row i of the factors is row perm[i] of the matrix (P*A = L*U).
    perm: [usize; D],
    /// 1/U_ii: the back substitution multiplies (a division's latency is ~4x).
    inv_diag: [f64; D],
}

impl<const D: usize> Lu<D> {
    /// None when the matrix is singular or not finite.
    #[cfg(test)]
    fn new(g: SMatrix<f64, D, D>) -> Option<Self> {
        Self::from_rows(std::array::from_fn(|i| std::array::from_fn(|j| g[(i, j)])))
    }

    /// Factors the row-major matrix `m`; None when it is singular or not finite.
    #[cfg(test)]
    fn from_rows(m: [[f64; D]; D]) -> Option<Self> {
        let mut lu = Lu {
            m,
            perm: std::array::from_fn(|i| i),
            inv_diag: [0.0; D],
        };
        lu.factor().then_some(lu)
    }

    /// Factors `self.m` in place (the matrix is large enough that moving it costs a
    /// copy); false when it is singular or not finite.
    #[inline]
    #[allow(clippy::needless_range_loop)] // the index loop is the fast one here (see below)
    fn factor(&mut self) -> bool {
        // Index loops: the iterator adapters (`skip`, `enumerate`) and an unconditional
        // row swap cost about as much as the arithmetic at this size.
        let Lu { m, perm, inv_diag } = self;
        for k in 0..D {
            let mut p = k;
            let mut best = m[k][k].abs();
            for i in k + 1..D {
                let a = m[i][k].abs();
                if a > best {
                    best = a;
                    p = i;
                }
            }
            if best == 0.0 || !best.is_finite() {
                return false;
            }
            if p != k {
                m.swap(k, p);
                perm.swap(k, p);
            }
            let pivot = m[k];
            let inv = 1.0 / pivot[k];
            inv_diag[k] = inv;
            for row in &mut m[k + 1..] {
                let l = row[k] * inv;
                row[k] = l;
                if l != 0.0 {
                    for j in k + 1..D {
                        row[j] -= l * pivot[j];
                    }
                }
            }
        }
        true
    }

    /// x = A^-1*b for the first D entries of `b` (a gather by the permutation, then the
    /// two triangular substitutions).
    #[inline]
    fn solve_into(&self, b: &[f64], x: &mut [f64]) {
        let x = &mut x[..D];
        for (xi, &p) in x.iter_mut().zip(self.perm.iter()) {
            *xi = b[p];
        }
        for i in 1..D {
            let row = &self.m[i];
            let mut s = x[i];
            for j in 0..i {
                s -= row[j] * x[j];
            }
            x[i] = s;
        }
        for i in (0..D).rev() {
            let row = &self.m[i];
            let mut s = x[i];
            for j in i + 1..D {
                s -= row[j] * x[j];
            }
            x[i] = s * self.inv_diag[i];
        }
    }

    #[cfg(test)]
    fn solve(&self, b: SVector<f64, D>) -> SVector<f64, D> {
        let mut x = SVector::<f64, D>::zeros();
        self.solve_into(b.as_slice(), x.as_mut_slice());
        x
    }
}

/// The components of a vector as an array.
#[inline]
fn arr<const N: usize>(v: &V<N>) -> [f64; N] {
    v.data.0[0]
}

/// Whether the column-major N x D Jacobian `js` has the block structure the split solve
/// needs: a passive column j in L..D is read only by the passive rows L..j before it.
fn passive_structure<const N: usize, const D: usize, const L: usize>(cols: &[[f64; N]; D]) -> bool {
    (L..D).all(|j| cols[j][..L].iter().chain(&cols[j][j..]).all(|&x| x == 0.0))
}

/// Forward-difference Jacobian of the first `D` columns of f at (t, y), f0 = f(t, y).
/// `scale[j]` is a typical magnitude of y_j (the increment is sqrt(eps)*max(|y_j|, scale_j));
/// columns with `active[j] == false` are left zero (states the right-hand side ignores).
pub fn fd_jacobian<const N: usize, const D: usize, F: FnMut(f64, &V<N>) -> V<N>>(
    f: &mut F,
    t: f64,
    y: &V<N>,
    f0: &V<N>,
    scale: &V<N>,
    active: &[bool; D],
) -> SMatrix<f64, N, D> {
    let mut j = SMatrix::<f64, N, D>::zeros();
    let sq = f64::EPSILON.sqrt();
    for c in 0..D {
        if !active[c] {
            continue;
        }
        let mut yp = *y;
        let d = sq * y[c].abs().max(scale[c]);
        yp[c] += d;
        let d = yp[c] - y[c];
        let fp = f(t, &yp);
        j.set_column(c, &((fp - f0) / d));
    }
    j
}

/// Adaptive RODAS3 stepper. `autonomous = true` skips the df/dt term. Call
/// [`Rosenbrock::reset`] after any discontinuity of the right-hand side. The Jacobian has
/// D columns, of which the first L form the block the LU factors (see the module's text).
/// With `reduced` set, the states R..L are inert for the run (zero rows and columns: a
/// state held constant while its effect is off, e.g. the gas temperature without heat
/// exchange) and the LU covers the first R only; they are then passive, and the results
/// are the L-block's bit for bit (their K is 0 either way, and they add 0 to every sum).
#[derive(Debug, Clone)]
pub struct Rosenbrock<const N: usize, const D: usize, const L: usize = D, const R: usize = L> {
    pub tol: Tolerances<N>,
    pub max_step: f64,
    pub min_step: f64,
    pub autonomous: bool,
    /// The states R..L are inert: factor the R x R block only.
    pub reduced: bool,
    h: f64,
    f0: Option<V<N>>,
    pub accepted: usize,
    pub rejected: usize,
    pub evaluations: usize,
    pub jacobians: usize,
}

impl<const N: usize, const D: usize, const L: usize, const R: usize> Rosenbrock<N, D, L, R> {
    pub fn new(tol: Tolerances<N>, max_step: f64) -> Self {
        assert!(
            R <= L && L <= D && D <= N,
            "dynamic part larger than the state"
        );
        Rosenbrock {
            tol,
            max_step,
            min_step: 1e-14,
            autonomous: true,
            reduced: false,
            h: 0.0,
            f0: None,
            accepted: 0,
            rejected: 0,
            evaluations: 0,
            jacobians: 0,
        }
    }

    /// Forget f0 and pick a new first step at the next call.
    pub fn reset(&mut self) {
        self.f0 = None;
    }

    /// The step size the next call starts from (0 before the first step).
    pub fn next_step_size(&self) -> f64 {
        self.h
    }

    /// One RODAS3 step of size h from (t, y) with Jacobian `jac` and f0 = f(t, y), the
    /// first B states as the LU's block (L, or R when `reduced`): y1 and the error
    /// estimate into the caller's `y1` and `e` (no moves of them through an `Option`);
    /// false when the iteration matrix is singular or the result not finite. `y1` comes
    /// in as the stage-state buffer: its first D entries are
    /// overwritten before each stage reads them, the rest are never read (y's on a first
    /// attempt, a rejected attempt's after), and all N are y1's on return.
    #[allow(clippy::too_many_arguments)]
    #[inline]
    pub fn attempt<const B: usize, F: StageFn<N>>(
        &mut self,
        f: &mut F,
        t: f64,
        y: &V<N>,
        f0: &V<N>,
        jac: &SMatrix<f64, N, D>,
        dfdt: &V<N>,
        h: f64,
        y1: &mut V<N>,
        e: &mut V<N>,
    ) -> bool {
        let hg = h * GAMMA;
        // Column j of the N x D Jacobian is cols[j].
        let cols: &[[f64; N]; D] = &jac.data.0;
        debug_assert!(
            passive_structure::<N, D, B>(cols),
            "passive states read: {jac}"
        );
        // G is built in the factors' own storage and factored there.
        let mut lu = Lu::<B> {
            m: [[0.0; B]; B],
            perm: std::array::from_fn(|i| i),
            inv_diag: [0.0; B],
        };
        for (i, row) in lu.m.iter_mut().enumerate() {
            for (j, x) in row.iter_mut().enumerate() {
                *x = -cols[j][i];
            }
            row[i] += 1.0 / hg;
        }
        if !lu.factor() {
            return false;
        }
        // Solves G*K = r: the LU for the block, then K_i = h*gamma*(r_i + J_i*K) for the
        // rows L..N from the last up (a passive row reads only passive states after it).
        let solve = |r: &[f64; N]| -> [f64; N] {
            let mut k = *r;
            lu.solve_into(r, &mut k);
            let mut q = *r;
            for (col, &kj) in cols.iter().zip(k.iter()).take(B) {
                for i in B..N {
                    q[i] += col[i] * kj;
                }
            }
            for i in (B..N).rev() {
                let mut s = q[i];
                for j in i + 1..D {
                    s += cols[j][i] * k[j];
                }
                k[i] = hg * s;
            }
            k
        };
        // The stage state z and the stage right-hand sides stay vectors (each conversion
        // to and from an array is a copy); y is only read.
        let f0 = arr(f0);
        let dfdt = arr(dfdt);
        let nonaut = !self.autonomous;
        // h*gamma_i*df/dt added to the stage's right-hand side r.
        let add_dt = |r: &mut [f64; N], gi: f64| {
            if nonaut {
                for i in 0..N {
                    r[i] += dfdt[i] * (h * gi);
                }
            }
        };
        let mut r = f0;
        add_dt(&mut r, GAMMA1);
        let k1 = solve(&r);
        // A21 = 0: stage 2 evaluates f at y0 again.
        let c = C21 / h;
        for i in 0..N {
            r[i] = f0[i] + k1[i] * c;
        }
        add_dt(&mut r, GAMMA2);
        let k2 = solve(&r);
        // Stage states for the first D components only: the right-hand side reads no
        // others.
        let z = y1;
        for i in 0..D {
            z[i] = y[i] + k1[i] * A31;
        }
        let f3 = f.stage(t + ALPHA3 * h, z);
        let (c1, c2) = (C31 / h, C32 / h);
        for i in 0..N {
            r[i] = f3[i] + k1[i] * c1 + k2[i] * c2;
        }
        let k3 = solve(&r);
        for i in 0..D {
            z[i] = y[i] + k1[i] * A41 + k3[i] * A43;
        }
        let f4 = f.stage(t + ALPHA4 * h, z);
        let (c1, c2, c3) = (C41 / h, C42 / h, C43 / h);
        for i in 0..N {
            r[i] = f4[i] + k1[i] * c1 + k2[i] * c2 + k3[i] * c3;
        }
        let k4 = solve(&r);
        self.evaluations += 2;
        let mut finite = true;
        for i in 0..N {
            z[i] = y[i] + k1[i] * M1 + k3[i] * M3 + k4[i] * M4;
            e[i] = k4[i];
            finite &= z[i].is_finite() && k4[i].is_finite();
        }
        finite
    }

    /// Takes one accepted step from (t, y), no further than `t_end`. `jac(t, y, f0)`
    /// gives the Jacobian's first D columns.
    pub fn step<F, J>(
        &mut self,
        f: &mut F,
        jac: &mut J,
        t: f64,
        y: &V<N>,
        t_end: f64,
    ) -> Result<RosStep<N>, StepFailure>
    where
        F: StageFn<N>,
        J: FnMut(&mut F, f64, &V<N>, &V<N>) -> SMatrix<f64, N, D>,
    {
        let f0 = match self.f0 {
            Some(k) => k,
            None => {
                let k = f.end(t, y);
                self.evaluations += 1;
                self.h = self.tol.initial_step(4, self.max_step, f, t, y, &k);
                self.evaluations += 1;
                k
            }
        };
        let j = jac(f, t, y, &f0);
        self.jacobians += 1;
        let dfdt = if self.autonomous {
            V::<N>::zeros()
        } else {
            let dt = f64::EPSILON.sqrt() * t.abs().max(1e-5);
            self.evaluations += 1;
            (f.stage(t + dt, y) - f0) / dt
        };
        // The attempts' outputs, reused across rejections (see `attempt`).
        let (mut y1, mut e) = (*y, V::<N>::zeros());
        let mut h = self.h.min(self.max_step);
        loop {
            let last;
            (h, last) = attempt_size(t, h, t_end, self.min_step)?;
            let ok = if self.reduced {
                self.attempt::<R, F>(f, t, y, &f0, &j, &dfdt, h, &mut y1, &mut e)
            } else {
                self.attempt::<L, F>(f, t, y, &f0, &j, &dfdt, h, &mut y1, &mut e)
            };
            let err = if ok {
                self.tol.err_norm(y, &y1, &e)
            } else {
                f64::INFINITY
            };
            if err <= 1.0 {
                let f1 = f.end(t + h, &y1);
                self.evaluations += 1;
                if arr(&f1).iter().all(|x| x.is_finite()) {
                    let fac = if err == 0.0 {
                        6.0
                    } else {
                        (0.9 * err.powf(-1.0 / ELO)).clamp(0.2, 6.0)
                    };
                    self.accepted += 1;
                    if !last {
                        self.h = (h * fac).min(self.max_step);
                    }
                    self.f0 = Some(f1);
                    return Ok(RosStep {
                        t0: t,
                        h,
                        y0: *y,
                        y1,
                        f0,
                        f1,
                    });
                }
            }
            self.rejected += 1;
            let fac = if err.is_finite() {
                (0.9 * err.powf(-1.0 / ELO)).clamp(0.1, 0.9)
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

impl<const N: usize> DenseStep<N> for RosStep<N> {
    fn t0(&self) -> f64 {
        self.t0
    }
    fn t1(&self) -> f64 {
        RosStep::t1(self)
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
        RosStep::eval(self, t)
    }
}

impl<
        const N: usize,
        const D: usize,
        const L: usize,
        const R: usize,
        P: Jacobian<N, D> + ?Sized,
    > Stepper<N, P> for Rosenbrock<N, D, L, R>
{
    #[inline]
    fn step(&mut self, p: &P, t: f64, y: &V<N>, t_end: f64) -> Result<RosStep<N>, StepFailure> {
        Rosenbrock::step(
            self,
            &mut Stages(p),
            &mut |_f: &mut _, _t, y: &V<N>, f0: &V<N>| p.jacobian(y, f0),
            t,
            y,
            t_end,
        )
    }
}

impl<const N: usize, const D: usize, const L: usize, const R: usize> StepControl<N>
    for Rosenbrock<N, D, L, R>
{
    type Step = RosStep<N>;
    fn reset(&mut self) {
        Rosenbrock::reset(self)
    }
    fn accepted(&self) -> usize {
        self.accepted
    }
    fn next_step_size(&self) -> f64 {
        Rosenbrock::next_step_size(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::accuracy::{close, close_over, plausible, within};

    /// One attempt of h = 0.1 from (0, y): Some((y1, e)), or None where it failed.
    macro_rules! attempt {
        ($r:expr, $b:literal, $f:expr, $y:expr, $f0:expr, $j:expr, $dfdt:expr) => {{
            let (mut y1, mut e) = (*$y, V::zeros());
            $r.attempt::<$b, _>($f, 0.0, $y, $f0, $j, $dfdt, 0.1, &mut y1, &mut e)
                .then_some((y1, e))
        }};
    }

    fn fd<const N: usize, F: FnMut(f64, &V<N>) -> V<N>>(
        f: &mut F,
        t: f64,
        y: &V<N>,
        f0: &V<N>,
    ) -> SMatrix<f64, N, N> {
        fd_jacobian::<N, N, F>(f, t, y, f0, &V::<N>::repeat(1e-3), &[true; N])
    }

    /// Global error at t = 1 with n fixed steps.
    fn fixed_steps<const N: usize, F: FnMut(f64, &V<N>) -> V<N>>(
        mut f: F,
        y0: V<N>,
        n: usize,
        autonomous: bool,
    ) -> V<N> {
        let tol = Tolerances {
            rtol: 1e-6,
            atol: V::<N>::repeat(1e-6),
        };
        let mut r = Rosenbrock::<N, N>::new(tol, 1.0);
        r.autonomous = autonomous;
        let h = 1.0 / n as f64;
        let mut y = y0;
        for k in 0..n {
            let t = k as f64 * h;
            let f0 = f(t, &y);
            let j = fd(&mut f, t, &y, &f0);
            let dt = 1e-7;
            let dfdt = (f(t + dt, &y) - f0) / dt;
            let (mut y1, mut e) = (y, V::zeros());
            assert!(r.attempt::<N, _>(&mut f, t, &y, &f0, &j, &dfdt, h, &mut y1, &mut e));
            y = y1;
        }
        y
    }

    /// Observed global order on a nonlinear problem with a known solution:
    /// y' = -y^2 + [0, y_1 - y_2], y_1 = 1/(1 + t).
    #[test]
    fn third_order_convergence() {
        let f = |_t: f64, y: &V<2>| V::<2>::new(-y[0] * y[0], y[0] - y[1]);
        // y_2' = 1/(1+t) - y_2, y_2(0) = 0: y_2 = e^{-t} * integral e^s/(1+s) ds;
        // reference from a very fine run.
        let reference = fixed_steps(f, V::<2>::new(1.0, 0.0), 4096, true);
        close(
            "the fine run's y_1(1) against 1/2",
            reference[0],
            0.5,
            1.2e-12,
        );
        let mut errs = vec![];
        for n in [8, 16, 32, 64] {
            let y = fixed_steps(f, V::<2>::new(1.0, 0.0), n, true);
            errs.push((y - reference).amax());
        }
        for w in errs.windows(2) {
            let order = (w[0] / w[1]).log2();
            assert!(
                (2.7..3.5).contains(&order),
                "observed order {order}, errors {errs:?}"
            );
        }
    }

    /// Prothero-Robinson y' = lambda*(y - g) + g', g = sin t, lambda = -1e6: large steps
    /// (h*|lambda| = 1e5) stay stable and accurate (stiffly accurate, L-stable).
    #[test]
    fn prothero_robinson_stiff() {
        let lam = -1e6;
        let f = move |t: f64, y: &V<1>| V::<1>::new(lam * (y[0] - t.sin()) + t.cos());
        let worst = [10, 20, 40]
            .map(|n| (fixed_steps(f, V::<1>::new(0.0), n, false)[0] - 1f64.sin()).abs())
            .into_iter()
            .fold(0.0, f64::max);
        within("Prothero-Robinson: error at t = 1, worst of 3", worst, 3e-7);
    }

    /// Van der Pol, mu = 1000, over one relaxation period: the adaptive stepper finishes
    /// in a bounded number of steps and agrees with itself at a tighter tolerance.
    #[test]
    fn van_der_pol_stiff() {
        let mu = 1000.0;
        let run = |rtol: f64| {
            let tol = Tolerances {
                rtol,
                atol: V::<2>::repeat(rtol),
            };
            let mut r = Rosenbrock::<2, 2>::new(tol, 100.0);
            let mut f =
                |_t: f64, y: &V<2>| V::<2>::new(y[1], mu * (1.0 - y[0] * y[0]) * y[1] - y[0]);
            let mut jac = |f: &mut _, t, y: &V<2>, f0: &V<2>| fd(f, t, y, f0);
            let (mut t, mut y) = (0.0, V::<2>::new(2.0, 0.0));
            let mut largest: f64 = 0.0;
            while t < 3000.0 {
                let s = r.step(&mut f, &mut jac, t, &y, 3000.0).unwrap();
                largest = largest.max(s.eval(s.t0 + 0.5 * s.h)[0].abs());
                t = s.t1();
                y = s.y1;
            }
            // The dense output stays between the step's ends' neighbourhood.
            plausible(
                "Van der Pol: |y_0| at mid-steps, largest",
                largest,
                0.0,
                2.1,
            );
            (y, r.accepted + r.rejected)
        };
        let (y6, n6) = run(1e-6);
        let (y8, n8) = run(1e-8);
        assert!(n6 < 5_000 && n8 < 20_000, "steps {n6}, {n8}");
        close_over(
            "Van der Pol: y_0 at rtol 1e-6 against 1e-8",
            y6[0],
            y8[0],
            2.0,
            3e-4,
        );
        plausible("Van der Pol: |y_0| at the end", y8[0].abs(), 0.0, 2.1);
    }

    /// The split solve (LU of the dynamic block, quadrature rows explicit) gives the full
    /// solve's step: y' = -y^2 with the quadrature e' = y^2 (so y + e stays 1).
    #[test]
    fn quadrature_split_matches_full_solve() {
        let mut f = |_t: f64, y: &V<2>| V::<2>::new(-y[0] * y[0], y[0] * y[0]);
        let y0 = V::<2>::new(1.0, 0.0);
        let f0 = f(0.0, &y0);
        let tol = Tolerances {
            rtol: 1e-6,
            atol: V::<2>::repeat(1e-6),
        };
        let jf = fd(&mut f, 0.0, &y0, &f0);
        let js = fd_jacobian::<2, 1, _>(&mut f, 0.0, &y0, &f0, &V::<2>::repeat(1e-3), &[true]);
        let z = V::<2>::zeros();
        let (mut rf, mut rs) = (
            Rosenbrock::<2, 2>::new(tol, 1.0),
            Rosenbrock::<2, 1>::new(tol, 1.0),
        );
        let full = attempt!(rf, 2, &mut f, &y0, &f0, &jf, &z).unwrap();
        let split = attempt!(rs, 1, &mut f, &y0, &f0, &js, &z).unwrap();
        within(
            "split against full solve: y1",
            (full.0 - split.0).amax(),
            2e-15,
        );
        close("y + e after the step", split.0[0] + split.0[1], 1.0, 2e-15);
        // RODAS3's local error: measured 2.4e-11.
        close(
            "y after one step of 0.1 against 1/1.1",
            split.0[0],
            1.0 / 1.1,
            3e-10,
        );
    }

    /// An inert state (zero row and column: held constant) left out of the LU gives the
    /// full LU's steps bit for bit: y0' = -y0^2 + y1 (a coupled pair), T inert, e' = y0.
    #[test]
    fn reduced_block_is_bit_identical_with_an_inert_state() {
        let f = |_t: f64, y: &V<4>| V::<4>::new(-y[0] * y[0] + y[1], -y[1] - y[0], 0.0, y[0]);
        let tol = Tolerances {
            rtol: 1e-6,
            atol: V::<4>::repeat(1e-6),
        };
        let run = |reduced: bool| {
            let mut r = Rosenbrock::<4, 3, 3, 2>::new(tol, 1.0);
            r.reduced = reduced;
            let mut f = f;
            let mut jac = |f: &mut _, t: f64, y: &V<4>, f0: &V<4>| {
                fd_jacobian::<4, 3, _>(f, t, y, f0, &V::<4>::repeat(1e-3), &[true, true, false])
            };
            let (mut t, mut y) = (0.0, V::<4>::new(1.0, 0.5, 300.0, 0.0));
            let mut ys = vec![];
            while t < 2.0 {
                let st = r.step(&mut f, &mut jac, t, &y, 2.0).unwrap();
                (t, y) = (st.t1(), st.y1);
                ys.push((t.to_bits(), y.map(f64::to_bits)));
            }
            ys
        };
        let (full, reduced) = (run(false), run(true));
        assert!(full.len() > 5);
        assert_eq!(full, reduced);
    }

    /// Passive states solved after the LU give the full solve's step: y0' = -y0^2 (the
    /// block), z' = vb, vb' = y0^2 (passive: vb read only by z's row), e' = y0 (a
    /// quadrature), with L = 1 of D = 3 columns against the full 4 x 4 LU.
    #[test]
    fn passive_split_matches_full_solve() {
        let mut f = |_t: f64, y: &V<4>| V::<4>::new(-y[0] * y[0], y[2], y[0] * y[0], y[0]);
        let y0 = V::<4>::new(1.0, 0.3, -0.2, 0.0);
        let f0 = f(0.0, &y0);
        let tol = Tolerances {
            rtol: 1e-6,
            atol: V::<4>::repeat(1e-6),
        };
        let jf = fd(&mut f, 0.0, &y0, &f0);
        let js = fd_jacobian::<4, 3, _>(&mut f, 0.0, &y0, &f0, &V::<4>::repeat(1e-3), &[true; 3]);
        assert!(passive_structure::<4, 3, 1>(&js.data.0));
        assert!(
            !passive_structure::<4, 3, 2>(&js.data.0),
            "z's row reads vb"
        );
        let z = V::<4>::zeros();
        let mut rf = Rosenbrock::<4, 4>::new(tol, 1.0);
        let mut rs = Rosenbrock::<4, 3, 1>::new(tol, 1.0);
        let full = attempt!(rf, 4, &mut f, &y0, &f0, &jf, &z).unwrap();
        let split = attempt!(rs, 1, &mut f, &y0, &f0, &js, &z).unwrap();
        within(
            "passive split against full solve: y1",
            (full.0 - split.0).amax(),
            2e-15,
        );
        within(
            "passive split against full solve: error",
            (full.1 - split.1).amax(),
            2e-15,
        );
        // y0 = 1/(1 + t), vb = vb0 + t/(1 + t) and z = z0 + vb0*t + t - ln(1 + t).
        let t = 0.1f64;
        let z_exact = 0.3 - 0.2 * t + t - (1.0 + t).ln();
        // Measured 2.3e-5.
        close("z after one step of 0.1", split.0[1], z_exact, 3e-4);
    }

    /// The small LU agrees with nalgebra's on a pivoting-heavy 7 x 7 system.
    #[test]
    fn lu_solves() {
        let m = SMatrix::<f64, 7, 7>::from_fn(|i, j| {
            if i == j {
                1e-3 * (i + 1) as f64
            } else {
                ((i * 7 + j) as f64 * 0.37).sin()
            }
        });
        let b = SVector::<f64, 7>::from_fn(|i, _| (i as f64).cos());
        let x = Lu::new(m).unwrap().solve(b);
        within("LU: residual m*x - b", (m * x - b).amax() / b.amax(), 1e-14);
        let x_ref = m.lu().solve(&b).unwrap();
        within(
            "LU against nalgebra's (of |x|)",
            (x - x_ref).amax() / x_ref.amax(),
            2e-15,
        );
        assert!(Lu::new(SMatrix::<f64, 7, 7>::zeros()).is_none());
    }

    /// The dense output is third order: the mid-step error of the harmonic oscillator
    /// shrinks ~16x per halving of h (local error O(h^4)).
    #[test]
    fn dense_output_order() {
        let mut errs = vec![];
        for h in [0.1, 0.05, 0.025] {
            let y0 = V::<2>::new(1.0, 0.0);
            let y1 = V::<2>::new(f64::cos(h), -f64::sin(h));
            let s = RosStep {
                t0: 0.0,
                h,
                y0,
                y1,
                f0: V::<2>::new(0.0, -1.0),
                f1: V::<2>::new(-f64::sin(h), -f64::cos(h)),
            };
            errs.push((s.eval(0.5 * h)[0] - f64::cos(0.5 * h)).abs());
        }
        for w in errs.windows(2) {
            assert!(w[0] / w[1] > 12.0, "{errs:?}");
        }
    }
}
