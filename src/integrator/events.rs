//! Root finding for event location on a step's dense output.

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

    #[test]
    fn finds_roots_to_tolerance() {
        let r = find_root(|x| x * x - 2.0, 0.0, 2.0, 1e-14);
        assert!((r - 2f64.sqrt()).abs() < 1e-13);
        let r = find_root(|x| (x - 0.3).powi(3), 0.0, 1.0, 1e-12);
        assert!((r - 0.3).abs() < 1e-11);
        let r = find_root(|x| 1.0 - x.exp(), -1.0, 3.0, 1e-13);
        assert!(r.abs() < 1e-12);
    }
}
