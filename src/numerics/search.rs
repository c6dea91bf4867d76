//! Bounded 1-D maximisation: golden-section search, Brent's parabolic search for smooth
//! functions, and a scan that brackets the best of a function with more than one hump
//! before the golden section narrows it.

/// Where f is largest on [a, b], f smooth and unimodal there, by Brent's method
/// (parabolic interpolation through the three best points, golden-section steps when the
/// parabola is not trustworthy; Brent, "Algorithms for Minimization without Derivatives",
/// 1973, ch. 5, `localmin`). It starts from an interior point `x0` whose value `f0` the
/// caller knows, and stops when x is within `tol` (absolute) of the maximum's bracket
/// midpoint. On a smooth maximum it needs 4-8 evaluations where the golden section needs
/// ~20 for the same `tol`. Returns the best point and its value.
pub fn brent_max<F: Fn(f64) -> f64>(
    f: F,
    a: f64,
    b: f64,
    x0: f64,
    f0: f64,
    tol: f64,
) -> (f64, f64) {
    // Brent's minimisation of -f, in his variable names: x the best point, w the second
    // best, v the previous w; [a, b] the bracket; d the last step, e the one before.
    let cgold = 0.5 * (3.0 - 5f64.sqrt());
    let (mut a, mut b) = (a.min(b), a.max(b));
    let (mut x, mut w, mut v) = (x0, x0, x0);
    let (mut fx, mut fw, mut fv) = (-f0, -f0, -f0);
    let (mut d, mut e): (f64, f64) = (0.0, 0.0);
    let tol = tol.max(f64::MIN_POSITIVE);
    loop {
        let xm = 0.5 * (a + b);
        let tol1 = 1e-15 * x.abs() + tol / 3.0;
        let tol2 = 2.0 * tol1;
        if (x - xm).abs() <= tol2 - 0.5 * (b - a) {
            return (x, -fx);
        }
        let mut golden = true;
        if e.abs() > tol1 {
            // Parabola through (v, fv), (w, fw), (x, fx): its vertex is x + p/q.
            let r = (x - w) * (fx - fv);
            let mut q = (x - v) * (fx - fw);
            let mut p = (x - v) * q - (x - w) * r;
            q = 2.0 * (q - r);
            if q > 0.0 {
                p = -p;
            }
            q = q.abs();
            let etemp = e;
            e = d;
            // Accept the vertex only inside the bracket and for a step under half the one
            // before last (else the parabola is creeping and golden steps are surer).
            if p.abs() < (0.5 * q * etemp).abs() && p > q * (a - x) && p < q * (b - x) {
                d = p / q;
                let u = x + d;
                if u - a < tol2 || b - u < tol2 {
                    d = tol1.copysign(xm - x);
                }
                golden = false;
            }
        }
        if golden {
            e = if x >= xm { a - x } else { b - x };
            d = cgold * e;
        }
        // Never a step below tol1: two points closer than that carry no information.
        let u = if d.abs() >= tol1 {
            x + d
        } else {
            x + tol1.copysign(d)
        };
        let fu = -f(u);
        if fu <= fx {
            if u >= x {
                a = x;
            } else {
                b = x;
            }
            (v, fv) = (w, fw);
            (w, fw) = (x, fx);
            (x, fx) = (u, fu);
        } else {
            if u < x {
                a = u;
            } else {
                b = u;
            }
            if fu <= fw || w == x {
                (v, fv) = (w, fw);
                (w, fw) = (u, fu);
            } else if fu <= fv || v == x || v == w {
                (v, fv) = (u, fu);
            }
        }
    }
}

/// Golden-section search on [a, b]; returns the best point seen, its value and the
/// number of evaluations.
fn golden<E, F: FnMut(f64) -> Result<f64, E>>(
    mut f: F,
    mut a: f64,
    mut b: f64,
    tol: f64,
) -> Result<(f64, f64, usize), E> {
    let r = (5f64.sqrt() - 1.0) / 2.0;
    let mut c = b - r * (b - a);
    let mut d = a + r * (b - a);
    let (mut fc, mut fd) = (f(c)?, f(d)?);
    let mut n = 2;
    while b - a > tol {
        if fc > fd {
            b = d;
            d = c;
            fd = fc;
            c = b - r * (b - a);
            fc = f(c)?;
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + r * (b - a);
            fd = f(d)?;
        }
        n += 1;
    }
    Ok(if fc > fd { (c, fc, n) } else { (d, fd, n) })
}

/// Maximises f over [lo, hi]: `n` evenly spaced points find the best, and golden-section
/// search narrows the bracket around it to `tol`. Returns (x, f(x), evaluations).
/// -inf marks points that do not qualify; an error from f ends the search.
pub fn scan_golden_max<E, F: FnMut(f64) -> Result<f64, E>>(
    mut f: F,
    lo: f64,
    hi: f64,
    n: usize,
    tol: f64,
) -> Result<(f64, f64, usize), E> {
    let n = n.max(3);
    let grid: Vec<f64> = (0..n)
        .map(|k| lo + (hi - lo) * k as f64 / (n - 1) as f64)
        .collect();
    let mut best = (0usize, f64::NEG_INFINITY);
    for (k, &x) in grid.iter().enumerate() {
        let v = f(x)?;
        if v > best.1 {
            best = (k, v);
        }
    }
    let (a, b) = (
        grid[best.0.saturating_sub(1)],
        grid[(best.0 + 1).min(n - 1)],
    );
    let (x, v, m) = golden(&mut f, a, b, tol)?;
    // The scan's best point can beat the bracket's (next to a feasibility edge).
    Ok(if best.1 > v {
        (grid[best.0], best.1, n + m)
    } else {
        (x, v, n + m)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::accuracy::{close_over, within};

    #[test]
    fn finds_maxima() {
        let g = |f: fn(f64) -> f64| golden(|x| Ok::<f64, ()>(f(x)), 0.0, 1.0, 1e-9).unwrap().0;
        let x = g(|x| -(x - 0.3) * (x - 0.3));
        close_over("golden section: a parabola's vertex", x, 0.3, 1.0, 4e-10);
        // At either end of the interval too.
        let x = g(|x| x);
        assert!(x <= 1.0, "{x}");
        within("golden section: a maximum at the upper end", 1.0 - x, 1e-9);
        let x = g(|x| -x);
        assert!((0.0..1e-9).contains(&x), "{x}");
        // Two humps: the scan finds the higher one.
        let f = |x: f64| -> Result<f64, ()> {
            Ok((-(x - 1.0).powi(2)).exp() + 2.0 * (-(x - 4.0).powi(2)).exp())
        };
        let (x, v, n) = scan_golden_max(f, 0.0, 5.0, 11, 1e-6).unwrap();
        // The higher hump's top, to the bracket (the other hump shifts it off 4 by 2e-4).
        assert!(v > 2.0 && n > 11, "{x} {v} {n}");
        close_over("scan: the higher hump's top", x, 4.0, 1.0, 1e-3);
        // A maximum to the search's tolerance: nothing higher a little way either side.
        let step = 2e-6;
        let nearby = f(x - step).unwrap().max(f(x + step).unwrap());
        assert!(v >= nearby, "{x}");
        assert_eq!(v, f(x).unwrap());
        // Errors propagate.
        assert!(scan_golden_max(|_| Err::<f64, _>("no"), 0.0, 1.0, 5, 1e-3).is_err());
    }

    /// Brent's search on smooth maxima: to its tolerance, in far fewer evaluations than
    /// the golden section, from any interior start, and at a maximum on the bracket's edge.
    #[test]
    fn brent_finds_smooth_maxima_in_few_evaluations() {
        let count = |f: &dyn Fn(f64) -> f64, a: f64, b: f64, x0: f64, tol: f64| {
            let calls = std::cell::Cell::new(0);
            let (x, v) = brent_max(
                |x| {
                    calls.set(calls.get() + 1);
                    f(x)
                },
                a,
                b,
                x0,
                f(x0),
                tol,
            );
            assert_eq!(v, f(x), "the value returned is f at the point returned");
            (x, calls.get())
        };
        // A parabola: the first parabolic step lands on its vertex.
        let (x, n) = count(&|x| -(x - 0.3) * (x - 0.3), 0.0, 1.0, 0.5, 1e-6);
        assert!(n <= 6, "{x} {n}");
        close_over("Brent: a parabola's vertex", x, 0.3, 1.0, 2e-15);
        // A smooth asymmetric hump (like a pressure peak on a step): superlinear.
        let hump = |x: f64| x.powi(2) * (-3.0 * x).exp();
        let (x, n) = count(&hump, 0.0, 1.5, 0.75, 1e-8);
        assert!(n <= 12, "{x} {n}");
        close_over("Brent: an asymmetric hump's top", x, 2.0 / 3.0, 1.0, 3e-8);
        let (_, _, golden_n) = golden(|x| Ok::<f64, ()>(hump(x)), 0.0, 1.5, 1e-8).unwrap();
        assert!(golden_n >= 2 * n, "golden {golden_n}, brent {n}");
        // Starting next to the edge, and with the maximum at the edge itself.
        let (x, _) = count(&hump, 0.6, 1.0, 0.99, 1e-8);
        close_over(
            "Brent: the hump from next to the edge",
            x,
            2.0 / 3.0,
            1.0,
            1.2e-9,
        );
        let (x, _) = count(&|x| x, 0.0, 1.0, 0.5, 1e-6);
        assert!(x <= 1.0, "{x}");
        within("Brent: a maximum at the upper end", 1.0 - x, 2e-6);
        let (x, _) = count(&|x| -x, 0.0, 1.0, 0.5, 1e-6);
        assert!((0.0..2e-6).contains(&x), "{x}");
        // A bracket given upside down is the same bracket.
        let (x, _) = count(&|x| -(x - 0.3) * (x - 0.3), 1.0, 0.0, 0.5, 1e-6);
        close_over("Brent: a bracket upside down", x, 0.3, 1.0, 2e-15);
    }

    #[test]
    fn golden_section_shrinks_by_the_golden_ratio() {
        // Each evaluation after the first two shrinks the bracket by r = 0.618..., so a
        // bracket of 1 reaches 1e-6 after 2 + ceil(ln(1e-6)/ln(r)) = 2 + 29 evaluations.
        let mut calls = 0;
        let (x, v, n) = golden(
            |x| {
                calls += 1;
                Ok::<f64, ()>(-(x - 0.3f64).powi(2))
            },
            0.0,
            1.0,
            1e-6,
        )
        .unwrap();
        assert_eq!((n, calls), (31, 31));
        close_over("golden section to 1e-6: the vertex", x, 0.3, 1.0, 1e-6);
        assert_eq!(v, -(x - 0.3f64).powi(2));
    }

    #[test]
    fn scan_brackets_around_its_best_point_and_keeps_it_when_better() {
        // The best grid point of 0..=10 (step 1) is 7; the bracket is [6, 8].
        let mut seen = Vec::new();
        let (x, _, n) = scan_golden_max(
            |x| {
                seen.push(x);
                Ok::<f64, ()>(-(x - 7.2f64).powi(2))
            },
            0.0,
            10.0,
            11,
            1e-3,
        )
        .unwrap();
        close_over("scan: the maximum at 7.2", x, 7.2, 1.0, 1e-3);
        assert_eq!(n, seen.len());
        assert!(seen[11..].iter().all(|&t| (6.0..=8.0).contains(&t)));
        // Next to a feasibility edge (-inf beyond 3): the grid point at the edge, the true
        // maximum, beats what the golden section finds below it, and is kept.
        let mut calls = 0;
        let (x, v, n) = scan_golden_max(
            |x| {
                calls += 1;
                Ok::<f64, ()>(if x <= 3.0 { x } else { f64::NEG_INFINITY })
            },
            0.0,
            10.0,
            11,
            1e-3,
        )
        .unwrap();
        assert_eq!((x, v), (3.0, 3.0));
        assert_eq!(n, calls);
        // The best grid point at the upper end: the bracket is the last grid interval.
        let (x, _, _) = scan_golden_max(Ok::<f64, ()>, 0.0, 10.0, 11, 1e-3).unwrap();
        assert!(x <= 10.0, "{x}");
        close_over("scan: a maximum at the upper end", x, 10.0, 1.0, 2e-15);
        // On a plateau the scan keeps the first (lowest) of the equal points: the
        // optimiser's energy is flat for every precharge at or above supply, and the lowest
        // of those is the one to report.
        let (x, v, _) =
            scan_golden_max(|x| Ok::<f64, ()>(x.min(3.0)), 0.0, 10.0, 11, 1e-3).unwrap();
        assert!((3.0 - 1e-3..=4.0).contains(&x) && v == 3.0, "{x} {v}");
        // n below 3 is raised to 3.
        let (_, _, n) = scan_golden_max(|x| Ok::<f64, ()>(-x * x), -1.0, 1.0, 1, 1.0).unwrap();
        assert!(n >= 3);
    }
}
