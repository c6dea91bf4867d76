//! What both steppers share: the error tolerances, the scaled error norm, Hairer's
//! starting step, and the uniform sample grid laid over accepted steps.

use nalgebra::SVector;

use super::stepper::{StageFn, StepFailure};

type V<const N: usize> = SVector<f64, N>;

/// Mixed error tolerance: component i is accepted when its error is below
/// `atol[i] + rtol*|y_i|`. A component with `atol[i] = +inf` is not error-controlled at
/// all: it is left out of the norms and of their component count, so that a model's inert
/// states (held at a constant while an effect is off) leave the step control exactly as
/// it is without them.
#[derive(Debug, Clone, Copy)]
pub struct Tolerances<const N: usize> {
    pub rtol: f64,
    pub atol: V<N>,
}

impl<const N: usize> Tolerances<N> {
    /// Whether component i is error-controlled (its `atol` is finite).
    #[inline]
    fn controlled(&self, i: usize) -> bool {
        self.atol[i] != f64::INFINITY
    }

    /// The number of error-controlled components (N unless some `atol` is +inf), at least 1.
    #[inline]
    pub fn controlled_count(&self) -> usize {
        (0..N).filter(|&i| self.controlled(i)).count().max(1)
    }

    /// RMS of the error estimate `e` over the controlled components, each scaled by
    /// `atol[i] + rtol*max(|y0_i|, |y1_i|)`; a step is accepted when this is <= 1.
    #[inline(never)]
    pub fn err_norm(&self, y0: &V<N>, y1: &V<N>, e: &V<N>) -> f64 {
        // Branch-free, so the scaling vectorizes: the ratios first, then their squares
        // summed in index order; an uncontrolled component adds exactly +0. (Not inlined:
        // inlined, it moves the steppers' own inlining around.)
        // The ratios into an array by a plain loop (`array::from_fn`'s closure is not
        // always inlined here), the controlled components counted in the same pass.
        let mut r = [0.0; N];
        let mut n = 0u32;
        for i in 0..N {
            // max(|y0_i|, |y1_i|) as a plain select: the same as `f64::max` unless y0_i
            // is NaN (y0 is an accepted state), and without its NaN fix-ups, which kept
            // this from vectorizing.
            let (a, b) = (y0[i].abs(), y1[i].abs());
            let sc = self.atol[i] + self.rtol * if a < b { b } else { a };
            // +0 for an uncontrolled component by a mask, not a branch.
            let c = self.controlled(i);
            let keep = 0u64.wrapping_sub(u64::from(c));
            r[i] = f64::from_bits((e[i] / sc).to_bits() & keep);
            n += u32::from(c);
        }
        let mut s = 0.0;
        for x in r {
            s += x * x;
        }
        (s / f64::from(n.max(1))).sqrt()
    }

    /// The mean squares of two error estimates `a` and `b` over the controlled components,
    /// scaled as in [`Tolerances::err_norm`] (the scales formed once): DOP853's 5th- and
    /// 3rd-order estimates.
    #[inline]
    pub fn err_mean_squares(&self, y0: &V<N>, y1: &V<N>, a: &V<N>, b: &V<N>) -> (f64, f64) {
        let (mut sa, mut sb) = (0.0, 0.0);
        for i in 0..N {
            let (p, q) = (y0[i].abs(), y1[i].abs());
            let sc = self.atol[i] + self.rtol * if p < q { q } else { p };
            let keep = 0u64.wrapping_sub(u64::from(self.controlled(i)));
            let ra = f64::from_bits((a[i] / sc).to_bits() & keep);
            let rb = f64::from_bits((b[i] / sc).to_bits() & keep);
            sa += ra * ra;
            sb += rb * rb;
        }
        let n = self.controlled_count() as f64;
        (sa / n, sb / n)
    }

    /// Hairer's starting step (Solving ODEs I, II.4) from (t, y) with f0 = f(t, y), for a
    /// method whose local error goes as h^`error_power` (DOPRI5: 5, DOP853: 8, RODAS3: 4). Costs one
    /// evaluation of `f`.
    pub fn initial_step<F: StageFn<N>>(
        &self,
        error_power: u32,
        max_step: f64,
        f: &mut F,
        t: f64,
        y: &V<N>,
        f0: &V<N>,
    ) -> f64 {
        let sc = |i: usize| self.atol[i] + self.rtol * y[i].abs();
        let n = self.controlled_count() as f64;
        let (mut d0, mut d1) = (0.0, 0.0);
        for i in (0..N).filter(|&i| self.controlled(i)) {
            d0 += (y[i] / sc(i)).powi(2);
            d1 += (f0[i] / sc(i)).powi(2);
        }
        let (d0, d1) = ((d0 / n).sqrt(), (d1 / n).sqrt());
        let h0 = if d0 < 1e-5 || d1 < 1e-5 {
            1e-6
        } else {
            0.01 * d0 / d1
        };
        let h0 = h0.min(max_step);
        let f1 = f.stage(t + h0, &(y + f0 * h0));
        let mut d2 = 0.0;
        for i in (0..N).filter(|&i| self.controlled(i)) {
            d2 += ((f1[i] - f0[i]) / sc(i)).powi(2);
        }
        let d2 = (d2 / n).sqrt() / h0;
        let h1 = if d1.max(d2) <= 1e-15 {
            (h0 * 1e-3).max(1e-6)
        } else {
            (0.01 / d1.max(d2)).powf(1.0 / f64::from(error_power))
        };
        (100.0 * h0).min(h1).min(max_step)
    }
}

/// The step an attempt from t takes: `h`, or cut to end exactly at `t_end` (then `true`:
/// the interval's last step); a failure when `h` has fallen below `min_step` short of the
/// end. The same for every stepper.
#[inline]
pub fn attempt_size(t: f64, h: f64, t_end: f64, min_step: f64) -> Result<(f64, bool), StepFailure> {
    if t + h >= t_end {
        return Ok((t_end - t, true));
    }
    if h < min_step {
        return Err(StepFailure { t, h });
    }
    Ok((h, false))
}

/// Sample times k*dt, k = 1, 2, ... (t = 0 is sampled before the first step), handed out
/// step by step so a trace is uniform whatever steps the integrator takes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SampleGrid {
    dt: f64,
    next: u64,
}

impl SampleGrid {
    /// A grid at `rate` (Hz), or none.
    pub fn new(rate: Option<f64>) -> Option<Self> {
        rate.map(|r| SampleGrid {
            dt: 1.0 / r,
            next: 1,
        })
    }

    /// Whether a grid time not yet handed out lies at or before `t_end`.
    #[inline]
    pub fn due(&self, t_end: f64) -> bool {
        self.next as f64 * self.dt <= t_end
    }

    /// Calls `f(t)` for every grid time not yet handed out up to and including `t_end`.
    #[inline]
    pub fn until(&mut self, t_end: f64, mut f: impl FnMut(f64)) {
        loop {
            let ts = self.next as f64 * self.dt;
            if ts > t_end {
                return;
            }
            f(ts);
            self.next += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::accuracy::{close, rel_err, within};

    /// DOP853's two mean squares, formed in one pass, against `err_norm` squared for each
    /// estimate alone, written out: the scale is atol + rtol*max(|y0|, |y1|) (components
    /// where either end is the larger), and an uncontrolled component (atol = inf) counts
    /// neither in the sums nor in their number.
    #[test]
    fn err_mean_squares_are_err_norms_squared() {
        let tol = Tolerances {
            rtol: 1e-3,
            atol: V::<4>::new(1e-6, 2e-5, f64::INFINITY, 3e-4),
        };
        let y0 = V::<4>::new(0.5, -2.0, 7.0, 0.01);
        let y1 = V::<4>::new(-1.5, 1.0, -9.0, 0.02);
        let a = V::<4>::new(3e-4, -1e-3, 5.0, 2e-5);
        let b = V::<4>::new(-2e-3, 4e-4, -1.0, 7e-5);
        let (ma, mb) = tol.err_mean_squares(&y0, &y1, &a, &b);
        let by_hand = |e: &V<4>| {
            let sc = [
                1e-6 + 1e-3 * 1.5,
                2e-5 + 1e-3 * 2.0,
                0.0,
                3e-4 + 1e-3 * 0.02,
            ];
            [0, 1, 3]
                .iter()
                .map(|&i| (e[i] / sc[i]).powi(2))
                .sum::<f64>()
                / 3.0
        };
        let (mut norm, mut hand): (f64, f64) = (0.0, 0.0);
        for (m, e) in [(ma, &a), (mb, &b)] {
            let n = tol.err_norm(&y0, &y1, e);
            norm = norm.max(rel_err(m, n * n));
            hand = hand.max(rel_err(m, by_hand(e)));
        }
        within("mean squares against err_norm^2 (relative)", norm, 2e-15);
        within(
            "mean squares against the sums by hand (relative)",
            hand,
            2e-15,
        );
    }

    #[test]
    fn grid_hands_out_each_time_once_in_order() {
        let mut g = SampleGrid::new(Some(1000.0)).unwrap();
        let mut got = Vec::new();
        for t_end in [0.0005, 0.0021, 0.0021, 0.004] {
            g.until(t_end, |t| got.push(t));
        }
        assert_eq!(got, vec![0.001, 0.002, 0.003, 0.004]);
        assert!(SampleGrid::new(None).is_none());
    }

    /// Hairer, Norsett & Wanner, Solving ODEs I, II.4 (the starting step), worked by hand
    /// for y' = -y, y0 = 1, rtol = atol = 1e-6 (sc = 2e-6), order p = 5:
    /// d0 = d1 = 5e5, h0 = 0.01*d0/d1 = 0.01; f(h0, y0 + h0*f0) = -0.99, so
    /// d2 = (0.01/2e-6)/0.01 = 5e5; h1 = (0.01/5e5)^(1/5) = 2e-8^(1/5); h = min(100*h0, h1).
    #[test]
    fn initial_step_is_hairers() {
        let tol = Tolerances::<1> {
            rtol: 1e-6,
            atol: V::<1>::new(1e-6),
        };
        let calls = std::cell::Cell::new(0);
        let mut f = |_t: f64, y: &V<1>| {
            calls.set(calls.get() + 1);
            -y
        };
        let y = V::<1>::new(1.0);
        let f0 = V::<1>::new(-1.0);
        let h = tol.initial_step(5, 1.0, &mut f, 0.0, &y, &f0);
        let want = 2e-8f64.powf(0.2);
        close("first step, y' = -y, p = 5", h, want, 2e-15);
        assert_eq!(calls.get(), 1, "one evaluation of f");
        // The order enters as the root: p = 4 gives 2e-8^(1/4).
        let h4 = tol.initial_step(4, 1.0, &mut f, 0.0, &y, &f0);
        close("first step, y' = -y, p = 4", h4, 2e-8f64.powf(0.25), 2e-15);
        // Capped by the largest step, and by 100*h0.
        assert_eq!(tol.initial_step(5, 1e-3, &mut f, 0.0, &y, &f0), 1e-3);
        // Nearly still, y' = -1e-12*y: d1 = 5e-7 < 1e-5, so h0 = 1e-6; d2 ~ 0 and
        // h1 = (0.01/5e-7)^(1/5) = 7.2, so 100*h0 = 1e-4 decides.
        let mut slow = |_t: f64, y: &V<1>| -y * 1e-12;
        let h = tol.initial_step(5, 1.0, &mut slow, 0.0, &y, &(-y * 1e-12));
        close("first step, nearly still: 100*h0", h, 1e-4, 2e-15);
        // Still, y' = -1e-22*y: d1 = 5e-17 <= 1e-15 as well, so h1 = max(1e-3*h0, 1e-6).
        let mut still = |_t: f64, y: &V<1>| -y * 1e-22;
        let h = tol.initial_step(5, 1.0, &mut still, 0.0, &y, &(-y * 1e-22));
        close("first step, still: 1e-6", h, 1e-6, 2e-15);
        // A large derivative: d0 = 5e5, d1 = 5e11, h0 = 1e-8; the curvature term d2 is tiny
        // next to d1 for y' = -1e6 (constant), so h1 = (0.01/5e11)^(1/5) and 100*h0 = 1e-6
        // caps it.
        let mut constant = |_t: f64, _y: &V<1>| V::<1>::new(-1e6);
        let h = tol.initial_step(5, 1.0, &mut constant, 0.0, &y, &V::<1>::new(-1e6));
        close("first step, a large derivative: 100*h0", h, 1e-6, 2e-15);
    }

    /// The same by hand for two components and a right-hand side that depends on t and is
    /// nonlinear in y, so that the RMS over N, the Euler trial point (t + h0, y + h0*f0)
    /// and the curvature estimate d2 all show: f(t, y) = (t - y0^2, 0) at y = (1, 1),
    /// rtol = atol = 1e-6 (sc = 2e-6 in both). d0 = 5e5, d1 = 5e5/sqrt(2), h0 = 0.01*sqrt(2);
    /// f1 - f0 = (3*h0 - h0^2, 0), so d2 = (3 - h0)/(2e-6*sqrt(2)) > d1 and
    /// h = h1 = (0.01/d2)^(1/5).
    #[test]
    fn initial_step_uses_the_rms_the_trial_point_and_the_curvature() {
        let tol = Tolerances::<2> {
            rtol: 1e-6,
            atol: V::<2>::new(1e-6, 1e-6),
        };
        let mut f = |t: f64, y: &V<2>| V::<2>::new(t - y[0] * y[0], 0.0);
        let y = V::<2>::new(1.0, 1.0);
        let f0 = f(0.0, &y);
        let h = tol.initial_step(5, 1.0, &mut f, 0.0, &y, &f0);
        let h0 = 0.01 * 2f64.sqrt();
        let d2 = (3.0 - h0) / (2e-6 * 2f64.sqrt());
        let want = (0.01 / d2).powf(0.2);
        close("first step, two components, t-dependent", h, want, 6e-15);
    }

    #[test]
    fn err_norm_is_the_scaled_rms() {
        let tol = Tolerances::<2> {
            rtol: 0.1,
            atol: V::<2>::new(1.0, 0.0),
        };
        let y0 = V::<2>::new(0.0, 10.0);
        let y1 = V::<2>::new(0.0, -20.0);
        // Scales 1 and 0.1*20 = 2: errors 1 and 2 are both at the limit.
        let e = V::<2>::new(1.0, 2.0);
        close(
            "errors at the limit: norm 1",
            tol.err_norm(&y0, &y1, &e),
            1.0,
            2e-15,
        );
    }

    #[test]
    fn infinite_atol_leaves_a_component_out() {
        // A third, uncontrolled component changes neither the norm nor the first step.
        let two = Tolerances::<2> {
            rtol: 0.1,
            atol: V::<2>::new(1.0, 0.0),
        };
        let three = Tolerances::<3> {
            rtol: 0.1,
            atol: V::<3>::new(1.0, 0.0, f64::INFINITY),
        };
        assert_eq!(three.controlled_count(), 2);
        let (y0, y1, e) = (
            V::<2>::new(0.0, 10.0),
            V::<2>::new(0.5, -20.0),
            V::<2>::new(0.7, 2.5),
        );
        let ext = |v: &V<2>, x: f64| V::<3>::new(v[0], v[1], x);
        assert_eq!(
            two.err_norm(&y0, &y1, &e),
            three.err_norm(&ext(&y0, 300.0), &ext(&y1, 300.0), &ext(&e, 5.0))
        );
        let mut f2 = |t: f64, y: &V<2>| V::<2>::new(t - y[0] * y[0], -y[1]);
        let mut f3 = |t: f64, y: &V<3>| V::<3>::new(t - y[0] * y[0], -y[1], 0.0);
        let y = V::<2>::new(1.0, 2.0);
        let f20 = f2(0.0, &y);
        let h2 = two.initial_step(4, 1.0, &mut f2, 0.0, &y, &f20);
        let y3 = ext(&y, 0.0);
        let f30 = f3(0.0, &y3);
        let h3 = three.initial_step(4, 1.0, &mut f3, 0.0, &y3, &f30);
        assert_eq!(h2, h3);
    }
}
