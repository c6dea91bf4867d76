//! Bounded 1-D maximisation: golden-section search, and a scan that brackets the best of
//! a function with more than one hump before the golden section narrows it.

/// Where f is largest on [a, b] (f unimodal there), to a bracket of width `tol`.
pub fn golden_max<F: Fn(f64) -> f64>(f: F, a: f64, b: f64, tol: f64) -> f64 {
    let Ok((x, _, _)) = golden(|x| Ok::<_, std::convert::Infallible>(f(x)), a, b, tol);
    x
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

    #[test]
    fn finds_maxima() {
        let x = golden_max(|x| -(x - 0.3) * (x - 0.3), 0.0, 1.0, 1e-9);
        assert!((x - 0.3).abs() < 1e-8);
        // At either end of the interval too.
        let x = golden_max(|x| x, 0.0, 1.0, 1e-9);
        assert!(x > 1.0 - 1e-9 && x <= 1.0, "{x}");
        let x = golden_max(|x| -x, 0.0, 1.0, 1e-9);
        assert!((0.0..1e-9).contains(&x), "{x}");
        // Two humps: the scan finds the higher one.
        let f = |x: f64| -> Result<f64, ()> {
            Ok((-(x - 1.0).powi(2)).exp() + 2.0 * (-(x - 4.0).powi(2)).exp())
        };
        let (x, v, n) = scan_golden_max(f, 0.0, 5.0, 11, 1e-6).unwrap();
        // The higher hump's top, to the bracket (the other hump shifts it off 4 by 2e-4).
        assert!((x - 4.0).abs() < 1e-3 && v > 2.0 && n > 11, "{x} {v} {n}");
        assert!(
            v >= f(x - 2e-6).unwrap() && v >= f(x + 2e-6).unwrap(),
            "{x}"
        );
        assert_eq!(v, f(x).unwrap());
        // Errors propagate.
        assert!(scan_golden_max(|_| Err::<f64, _>("no"), 0.0, 1.0, 5, 1e-3).is_err());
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
        assert!((x - 0.3).abs() < 1e-6, "{x}");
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
        assert!((x - 7.2).abs() < 1e-3, "{x}");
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
        assert!(x > 10.0 - 1e-3 && x <= 10.0, "{x}");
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
