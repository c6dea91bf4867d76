//! Root finding for event location on a step's dense output.

#[cfg(test)]
mod brent_tests;

/// Brent's method (zeroin): a root of g in [a, b] where g(a) and g(b) differ in sign,
/// to an absolute tolerance `xtol` in the argument.
pub fn find_root<G: FnMut(f64) -> f64>(mut g: G, a: f64, b: f64, xtol: f64) -> f64 {
    let (mut a, mut b) = (a, b);
    let (mut fa, mut fb) = (g(a), g(b));
    if fa == 0.0 {
        return a;
    }
    if fb == 0.0 {
        return b;
    }
    debug_assert!(fa.signum() != fb.signum(), "root not bracketed");
    let (mut c, mut fc) = (a, fa);
    let mut d = b - a;
    let mut e = d;
    for _ in 0..200 {
        if fb.signum() == fc.signum() {
            c = a;
            fc = fa;
            d = b - a;
            e = d;
        }
        if fc.abs() < fb.abs() {
            a = b;
            b = c;
            c = a;
            fa = fb;
            fb = fc;
            fc = fa;
        }
        let tol = 2.0 * f64::EPSILON * b.abs() + 0.5 * xtol;
        let m = 0.5 * (c - b);
        if m.abs() <= tol || fb == 0.0 {
            return b;
        }
        if e.abs() >= tol && fa.abs() > fb.abs() {
            let s = fb / fa;
            let (mut p, mut q);
            if a == c {
                p = 2.0 * m * s;
                q = 1.0 - s;
            } else {
                let qa = fa / fc;
                let r = fb / fc;
                p = s * (2.0 * m * qa * (qa - r) - (b - a) * (r - 1.0));
                q = (qa - 1.0) * (r - 1.0) * (s - 1.0);
            }
            if p > 0.0 {
                q = -q;
            } else {
                p = -p;
            }
            if 2.0 * p < (3.0 * m * q - (tol * q).abs()).min((e * q).abs()) {
                e = d;
                d = p / q;
            } else {
                d = m;
                e = m;
            }
        } else {
            d = m;
            e = m;
        }
        a = b;
        fa = fb;
        b += if d.abs() > tol { d } else { tol.copysign(m) };
        fb = g(b);
    }
    b
}

/// Whether [`earliest_crossing`] looks inside the step (and so needs its dense output):
/// some function is at or above 0 at the start and at or below 0 at the end.
#[inline]
pub fn crossing_possible<const K: usize>(g0: &[f64; K], g1: &[f64; K]) -> bool {
    g0.iter().zip(g1).any(|(a, b)| !(*a < 0.0 || *b > 0.0))
}

/// The earliest crossing in (t0, t1] of any of K event functions from > 0 to <= 0, given
/// their values at both ends of a step and `g(t, i)` on its dense output. A function
/// that starts exactly at 0 (a phase that begins on its own boundary) is bracketed by
/// searching inward for a point where it is positive; if there is none, the crossing is
/// at t0.
pub fn earliest_crossing<const K: usize, G: FnMut(f64, usize) -> f64>(
    t0: f64,
    t1: f64,
    g0: &[f64; K],
    g1: &[f64; K],
    mut g: G,
    xtol: f64,
) -> Option<(f64, usize)> {
    let mut hit: Option<(f64, usize)> = None;
    for i in 0..K {
        if g0[i] < 0.0 || g1[i] > 0.0 {
            continue;
        }
        let mut a = t0;
        if g0[i] == 0.0 {
            let mut tm = t0 + 0.5 * (t1 - t0);
            a = f64::NAN;
            for _ in 0..60 {
                if g(tm, i) > 0.0 {
                    a = tm;
                    break;
                }
                tm = t0 + 0.5 * (tm - t0);
            }
        }
        let te = if a.is_nan() {
            t0
        } else {
            find_root(|t| g(t, i), a, t1, xtol)
        };
        if hit.is_none_or(|(th, _)| te < th) {
            hit = Some((te, i));
        }
    }
    hit
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::accuracy::close_over;

    /// find_root with a count of the evaluations it made.
    fn counted(g: impl Fn(f64) -> f64, a: f64, b: f64, xtol: f64) -> (f64, usize) {
        let mut n = 0;
        let r = find_root(
            |x| {
                n += 1;
                g(x)
            },
            a,
            b,
            xtol,
        );
        (r, n)
    }

    #[test]
    fn finds_roots_to_tolerance() {
        // Root errors over the bracket's length.
        let r = find_root(|x| x * x - 2.0, 0.0, 2.0, 1e-14);
        close_over("root of x^2 - 2", r, 2f64.sqrt(), 2.0, 2e-15);
        let r = find_root(|x| (x - 0.3).powi(3), 0.0, 1.0, 1e-12);
        close_over("triple root at 0.3", r, 0.3, 1.0, 5e-13);
        let r = find_root(|x| 1.0 - x.exp(), -1.0, 3.0, 1e-13);
        close_over("root of 1 - e^x", r, 0.0, 4.0, 2e-15);
        // Either bracket order, and a falling or a rising function.
        let r = find_root(|x| 2.0 - x * x, 2.0, 0.0, 1e-14);
        close_over(
            "root of 2 - x^2, bracket upside down",
            r,
            2f64.sqrt(),
            2.0,
            2e-15,
        );
    }

    #[test]
    fn converges_superlinearly_and_returns_exact_ends() {
        // Bisection alone needs log2(2/1e-14) = 47 evaluations; Brent's interpolation
        // steps get there in 7 to 12 on smooth functions. The bounds are the counts
        // measured today: a change to the method that costs one more evaluation shows.
        let mut smooth: f64 = 0.0;
        for (g, a, b, root, max_evals) in [
            (
                (|x: f64| x * x - 2.0) as fn(f64) -> f64,
                0.0,
                2.0,
                2f64.sqrt(),
                10,
            ),
            (|x: f64| x.exp() - 3.0, 0.0, 2.0, 3f64.ln(), 11),
            (|x: f64| (x - 0.7).sin() + 0.1 * (x - 0.7), 0.0, 2.0, 0.7, 7),
            (|x: f64| 1.0 / (x + 0.1) - 1.0, 0.0, 2.0, 0.9, 10),
            // Brackets away from 0, so that b - a is not b.
            (|x: f64| x * x - 2.0, 1.0, 3.0, 2f64.sqrt(), 9),
            (|x: f64| x.exp() - 3.0, 0.5, 4.0, 3f64.ln(), 11),
            (|x: f64| (x - 7.3).powi(3) + (x - 7.3), 5.0, 9.0, 7.3, 12),
        ] {
            let (r, n) = counted(g, a, b, 1e-14);
            smooth = smooth.max((r - root).abs());
            assert!(n <= max_evals, "{n} evaluations for the root at {root}");
        }
        close_over(
            "roots of smooth functions, worst of 7",
            smooth,
            0.0,
            1.0,
            2e-15,
        );
        // Functions on which inverse interpolation misbehaves, so that Brent's safeguards
        // (fall back to bisection when the interpolated step is too long or shrinks too
        // slowly) decide the count: a triple root, a near-step, a flat shelf. Bounds: the
        // counts measured today.
        let mut awkward: f64 = 0.0;
        for (g, root, max_evals) in [
            ((|x: f64| (x - 0.3).powi(3)) as fn(f64) -> f64, 0.3, 131),
            (|x: f64| (1e6 * (x - 0.3)).atan(), 0.3, 25),
            (
                |x: f64| (x - 0.3) * (1.0 + 1e8 * (x - 0.3).powi(2)),
                0.3,
                47,
            ),
        ] {
            let (r, n) = counted(g, 0.1, 2.0, 1e-13);
            awkward = awkward.max((r - root).abs());
            assert!(n <= max_evals, "{n} evaluations for the root at {root}");
        }
        close_over(
            "roots behind the safeguards, worst of 3",
            awkward,
            0.0,
            1.0,
            1.8e-14,
        );
        // A root at either end is returned as it is, after the two end evaluations.
        assert_eq!(counted(|x| x - 1.0, 1.0, 2.0, 1e-12), (1.0, 2));
        assert_eq!(counted(|x| x - 2.0, 1.0, 2.0, 1e-12), (2.0, 2));
        // A step function: the root is wherever it jumps, to the tolerance.
        let (r, _) = counted(|x| if x < 0.123 { 1.0 } else { -1.0 }, 0.0, 1.0, 1e-12);
        close_over("the jump of a step function", r, 0.123, 1.0, 5e-12);
    }

    #[test]
    fn earliest_crossing_picks_the_first_of_several() {
        // g0 falls through 0 at 0.6, g1 at 0.25, g2 never (stays > 0), g3 already < 0.
        let g = |t: f64, i: usize| match i {
            0 => 0.6 - t,
            1 => 0.25 - t,
            2 => 1.0 + t,
            _ => -1.0 - t,
        };
        let at = |t: f64| [g(t, 0), g(t, 1), g(t, 2), g(t, 3)];
        let (te, i) = earliest_crossing(0.0, 1.0, &at(0.0), &at(1.0), g, 1e-13).unwrap();
        assert_eq!(i, 1);
        close_over("earliest of several crossings", te, 0.25, 1.0, 2e-15);
        // Two crossing at the same instant: the first function has priority.
        let same = |t: f64, _: usize| 0.5 - t;
        let hit = earliest_crossing(0.0, 1.0, &[0.5, 0.5], &[-0.5, -0.5], same, 1e-13);
        assert_eq!(hit.map(|(_, i)| i), Some(0));
        // No crossing in the step: none.
        assert!(earliest_crossing(0.0, 0.2, &at(0.0), &at(0.2), g, 1e-13).is_none());
        // A crossing that lands exactly on the step's end counts; one that rises does not.
        let h = |t: f64, _: usize| 0.5 - t;
        let hit = earliest_crossing(0.0, 0.5, &[0.5], &[0.0], h, 1e-13);
        assert_eq!(hit, Some((0.5, 0)));
        let rising = |t: f64, _: usize| t - 0.5;
        assert!(earliest_crossing(0.0, 1.0, &[-0.5], &[0.5], rising, 1e-13).is_none());
    }

    #[test]
    fn a_phase_that_starts_on_its_boundary_is_bracketed_inward() {
        // Starts at 0, rises, falls through 0 again at 0.75: the crossing is at 0.75,
        // not at the start.
        let g = |t: f64, _: usize| t * (0.75 - t);
        let (te, _) = earliest_crossing(0.0, 1.0, &[0.0], &[g(1.0, 0)], g, 1e-13).unwrap();
        close_over(
            "crossing after a start on the boundary",
            te,
            0.75,
            1.0,
            2e-15,
        );
        // Positive only very close to the start: still found by halving inward.
        let near = |t: f64, _: usize| t * (1e-9 - t);
        let (te, _) = earliest_crossing(0.0, 1.0, &[0.0], &[near(1.0, 0)], near, 1e-16).unwrap();
        close_over("crossing 1 ns after the start", te, 1e-9, 1e-9, 1e-10);
        // The same away from t = 0, and the dense output is only asked inside the step: the
        // inward search halves towards t0, never past it.
        let seen = std::cell::RefCell::new(Vec::new());
        let g = |t: f64, _: usize| {
            seen.borrow_mut().push(t);
            (t - 0.5) * (1.25 - t)
        };
        let (te, _) = earliest_crossing(0.5, 2.0, &[0.0], &[-1.125], g, 1e-13).unwrap();
        close_over("crossing after a start at 0.5", te, 1.25, 1.0, 2e-15);
        let near = |t: f64, _: usize| {
            seen.borrow_mut().push(t);
            (t - 1.0) * (1.0 + 1e-9 - t)
        };
        let (te, _) = earliest_crossing(1.0, 2.0, &[0.0], &[-1.0], near, 1e-16).unwrap();
        close_over(
            "crossing 1 ns after a start at 1",
            te,
            1.0 + 1e-9,
            1e-9,
            2e-15,
        );
        let seen = seen.into_inner();
        assert!(
            seen.iter().all(|t| (0.5..=2.0).contains(t)),
            "evaluated outside the step: {seen:?}"
        );
        // Starts at 0 and never rises: the crossing is at the start.
        let down = |t: f64, _: usize| -t;
        assert_eq!(
            earliest_crossing(0.25, 1.0, &[0.0], &[-1.0], down, 1e-13),
            Some((0.25, 0))
        );
    }
}
