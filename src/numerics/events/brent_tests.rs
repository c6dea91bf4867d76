//! `find_root` against Brent's zeroin as published (R. P. Brent, "Algorithms for
//! Minimization without Derivatives", 1973, ch. 4; netlib `zeroin.f`), transliterated here
//! with a counter on each of its decisions, over brackets built to trip every safeguard:
//! the bisection when the step before last was already small, the rejection of an
//! interpolated step that leaves the inner 3/4 of the bracket or does not halve the step
//! before last, the minimum step `tol`, and the swap that keeps the best point in `b`
//! (on a tie too). Both must evaluate g at the same points, bit for bit: a decision taken
//! differently shows as a different point.

use super::find_root;

/// How often each of zeroin's decisions was taken.
#[derive(Default, Debug, Clone, Copy)]
struct Decisions {
    swap: usize,
    secant: usize,
    inverse_quadratic: usize,
    bisect_small_step_before: usize,
    reject_outside_three_quarters: usize,
    reject_not_halving: usize,
    accept_interpolation: usize,
    minimum_step: usize,
    new_bracket: usize,
}

/// netlib zeroin.f (Brent 1973), statement labels in the comments, xtol as its `tol`.
fn zeroin(g: &mut dyn FnMut(f64) -> f64, ax: f64, bx: f64, tol: f64, n: &mut Decisions) -> f64 {
    let eps = f64::EPSILON;
    let (mut a, mut b) = (ax, bx);
    let (mut fa, mut fb) = (g(a), g(b));
    if fa == 0.0 {
        return a;
    }
    if fb == 0.0 {
        return b;
    }
    let (mut c, mut fc, mut d, mut e);
    // 20: a new bracket [b, c].
    c = a;
    fc = fa;
    d = b - a;
    e = d;
    for _ in 0..200 {
        // 30: b is the best point.
        if fc.abs() < fb.abs() {
            n.swap += 1;
            a = b;
            b = c;
            c = a;
            fa = fb;
            fb = fc;
            fc = fa;
        }
        // 40: convergence test.
        let tol1 = 2.0 * eps * b.abs() + 0.5 * tol;
        let xm = 0.5 * (c - b);
        if xm.abs() <= tol1 || fb == 0.0 {
            return b;
        }
        if e.abs() >= tol1 && fa.abs() > fb.abs() {
            // 50: interpolate.
            let s = fb / fa;
            let (mut p, mut q);
            if a == c {
                n.secant += 1;
                p = 2.0 * xm * s;
                q = 1.0 - s;
            } else {
                // 60
                n.inverse_quadratic += 1;
                let qa = fa / fc;
                let r = fb / fc;
                p = s * (2.0 * xm * qa * (qa - r) - (b - a) * (r - 1.0));
                q = (qa - 1.0) * (r - 1.0) * (s - 1.0);
            }
            // 70, 80
            if p > 0.0 {
                q = -q;
            } else {
                p = -p;
            }
            // 90
            let s = e;
            e = d;
            if 2.0 * p >= 3.0 * xm * q - (tol1 * q).abs() {
                n.reject_outside_three_quarters += 1;
                d = xm;
                e = d;
            } else if p >= (0.5 * s * q).abs() {
                n.reject_not_halving += 1;
                d = xm;
                e = d;
            } else {
                n.accept_interpolation += 1;
                d = p / q;
            }
        } else {
            n.bisect_small_step_before += 1;
            d = xm;
            e = d;
        }
        // 110
        a = b;
        fa = fb;
        if d.abs() > tol1 {
            b += d;
        } else {
            n.minimum_step += 1;
            b += tol1.copysign(xm);
        }
        fb = g(b);
        if fb * (fc / fc.abs()) > 0.0 {
            n.new_bracket += 1;
            c = a;
            fc = fa;
            d = b - a;
            e = d;
        }
    }
    b
}

type Case = (&'static str, fn(f64) -> f64, f64, f64, f64);

/// Brackets that trip each safeguard: smooth roots (interpolation accepted), a triple and
/// a ninth-order root (interpolated steps that stall, so bisection), a step and a shelf
/// (interpolation useless), a symmetric bracket (a tie |g(a)| = |g(b)|, d = b - a = 2b),
/// and a wide xtol (the minimum step).
fn cases() -> Vec<Case> {
    vec![
        ("linear, symmetric (a tie)", |x| x, -1.0, 1.0, 1e-12),
        ("linear", |x| x - 0.3, 0.0, 1.0, 1e-12),
        (
            "cubic x^3 - 2x - 5",
            |x| x * x * x - 2.0 * x - 5.0,
            2.0,
            3.0,
            1e-12,
        ),
        ("exp(x) - 2", |x| x.exp() - 2.0, -4.0, 4.0, 1e-12),
        ("triple root", |x| (x - 0.7).powi(3), 0.0, 1.0, 1e-12),
        (
            "ninth-order root",
            |x| (x - 1.0 / 3.0).powi(9),
            0.0,
            1.0,
            1e-14,
        ),
        (
            "step",
            |x| if x < 0.37 { -1.0 } else { 1.0 },
            0.0,
            1.0,
            1e-12,
        ),
        ("shelf", |x| (1e4 * (x - 0.6)).atan(), 0.0, 1.0, 1e-12),
        ("near-step cubic root", |x| x.cbrt() - 0.1, -1.0, 2.0, 1e-12),
        ("wide xtol", |x| x * x - 0.2, 0.0, 1.0, 0.05),
        (
            "exact root at a bisection point",
            |x| x - 0.5,
            0.0,
            1.0,
            1e-12,
        ),
        ("reversed bracket", |x| 0.3 - x, 1.0, 0.0, 1e-12),
        ("tiny values", |x| 1e-300 * (x - 0.25), 0.0, 1.0, 1e-12),
    ]
}

/// Every point g was evaluated at.
fn trace(mut run: impl FnMut(&mut dyn FnMut(f64) -> f64) -> f64, g: fn(f64) -> f64) -> Vec<u64> {
    let mut xs = vec![];
    let root = run(&mut |x| {
        xs.push(x.to_bits());
        g(x)
    });
    xs.push(root.to_bits());
    xs
}

#[test]
fn find_root_takes_zeroins_every_decision_on_brackets_that_trip_each_safeguard() {
    let mut total = Decisions::default();
    for (name, g, a, b, xtol) in cases() {
        let mut n = Decisions::default();
        let reference = trace(|f| zeroin(f, a, b, xtol, &mut n), g);
        let ours = trace(|f| find_root(f, a, b, xtol), g);
        assert_eq!(
            ours, reference,
            "{name}: the evaluation points differ ({n:?})"
        );
        // The root is a sign change of g within the tolerance (or an exact zero).
        let root = f64::from_bits(*ours.last().unwrap());
        let tol = 4.0 * f64::EPSILON * root.abs() + xtol;
        let (lo, hi) = (g(root - tol), g(root + tol));
        assert!(
            g(root) == 0.0 || lo.signum() != hi.signum(),
            "{name}: {root} is not within {tol:e} of a sign change"
        );
        for (t, c) in [
            (&mut total.swap, n.swap),
            (&mut total.secant, n.secant),
            (&mut total.inverse_quadratic, n.inverse_quadratic),
            (
                &mut total.bisect_small_step_before,
                n.bisect_small_step_before,
            ),
            (
                &mut total.reject_outside_three_quarters,
                n.reject_outside_three_quarters,
            ),
            (&mut total.reject_not_halving, n.reject_not_halving),
            (&mut total.accept_interpolation, n.accept_interpolation),
            (&mut total.minimum_step, n.minimum_step),
            (&mut total.new_bracket, n.new_bracket),
        ] {
            *t += c;
        }
    }
    // Each decision was taken on some bracket: the comparison above covers it.
    let t = total;
    for (what, count) in [
        ("swap", t.swap),
        ("secant", t.secant),
        ("inverse quadratic", t.inverse_quadratic),
        ("bisection after a small step", t.bisect_small_step_before),
        (
            "rejected: outside 3/4 of the bracket",
            t.reject_outside_three_quarters,
        ),
        (
            "rejected: not halving the step before last",
            t.reject_not_halving,
        ),
        ("accepted interpolation", t.accept_interpolation),
        ("minimum step", t.minimum_step),
        ("new bracket", t.new_bracket),
    ] {
        assert!(
            count > 0,
            "no bracket takes zeroin's '{what}' decision: {t:?}"
        );
    }
}

#[test]
fn a_tie_between_the_ends_keeps_b() {
    // |g(a)| = |g(b)|: zeroin interpolates only when |g(a)| > |g(b)|, so the first step
    // bisects, to 0: the root at once.
    let mut xs = vec![];
    let root = find_root(
        |x| {
            xs.push(x);
            x
        },
        -1.0,
        1.0,
        1e-12,
    );
    assert_eq!(root, 0.0);
    assert_eq!(xs, vec![-1.0, 1.0, 0.0]);
}
