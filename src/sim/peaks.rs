//! Peaks on the dense output: the one place maxima are found, so they do not depend on
//! whether (or how finely) a trace is sampled.

use std::cell::Cell;

use nalgebra::SVector;

use super::hybrid::{peak, Peaks};
use crate::numerics::stepper::DenseStep;

/// Raises `peaks` to the maxima of `q(t)` over [t0, t_end] of one step.
///
/// A maximum inside the step shows as a midpoint above both ends, or as an end whose
/// value rises on the way in (a maximum between that end and the midpoint, which the
/// midpoint alone misses). Brent's parabolic search locates it on that half of the step
/// (or on the whole step when the midpoint is highest), to 1e-4 of the step, starting from
/// the point already evaluated there. The slope at an end is only probed when that end is
/// at or above the peak so far: a maximum near the end of a step must then be the new
/// peak. Every point evaluated raises all the slots. `qa` (if known) and `qb` are the
/// quantities at the step's start and at `t_end`.
///
/// The caller searches only the steps [`needs_search`] picks: with the quantities' time
/// derivatives at both ends (the step uncut), a step where no slot may have a maximum
/// inside ([`interior_maximum`]) has every slot's maximum over it at an end, which the
/// caller raises. The probes this saves are most of the search's cost (on DOPRI5, a
/// midpoint in each of the paper jump's 34 steps, where 3 steps hold a maximum).
pub fn search_step<const N: usize, S: DenseStep<N>>(
    step: &S,
    t_end: f64,
    peaks: &mut Peaks,
    qa: Option<Peaks>,
    qb: Peaks,
    q: impl Fn(&SVector<f64, N>) -> Peaks,
) {
    let seen = Cell::new(*peaks);
    let at = |t: f64| {
        let v = q(&step.eval(t));
        let mut p = seen.get();
        raise(&mut p, &v);
        seen.set(p);
        v
    };
    let (a, b) = (step.t0(), t_end);
    let m = 0.5 * (a + b);
    let eps = 1e-6 * (b - a);
    let qa = qa.unwrap_or_else(|| q(step.y0()));
    let qm = at(m);
    let so_far = *peaks;
    let (mut qa_in, mut qb_in) = (None, None);
    // Slots searched so far with their bracket: a slot with the same values at the three
    // points is the same function there (p_gas = p_a while the accumulator holds oil),
    // and the point found for it has raised this slot too.
    let mut searched: [Option<(f64, f64, [f64; 3])>; peak::COUNT] = [None; peak::COUNT];
    for k in 0..peak::COUNT {
        // The bracket and the evaluated point inside it to start from.
        let bracket = if qm[k] > qa[k].max(qb[k]) {
            Some((a, b, m, qm[k]))
        } else if qb[k] > qa[k] && qb[k] >= so_far[k] && !rising_into_end(qa[k], qm[k], qb[k]) {
            let q_in = *qb_in.get_or_insert_with(|| at(b - eps));
            (q_in[k] > qb[k]).then_some((m, b, b - eps, q_in[k]))
        } else if qa[k] > qb[k] && qa[k] >= so_far[k] {
            let q_in = *qa_in.get_or_insert_with(|| at(a + eps));
            (q_in[k] > qa[k]).then_some((a, m, a + eps, q_in[k]))
        } else {
            None
        };
        if let Some((lo, hi, x0, f0)) = bracket {
            let key = (lo, hi, [qa[k], qm[k], qb[k]]);
            if searched[..k].contains(&Some(key)) {
                continue;
            }
            searched[k] = Some(key);
            crate::numerics::search::brent_max(|tt| at(tt)[k], lo, hi, x0, f0, 1e-4 * (b - a));
        }
    }
    *peaks = seen.get();
}

/// Whether a step is searched with [`search_step`] (and so needs its dense output):
/// always, unless the rates at both ends show no slot with a maximum inside.
#[inline]
pub fn needs_search(qa: Option<&Peaks>, qb: &Peaks, rates: Option<&(Peaks, Peaks)>) -> bool {
    match (qa, rates) {
        (Some(qa), Some((ra, rb))) => {
            (0..peak::COUNT).any(|k| interior_maximum(qa[k], qb[k], ra[k], rb[k]))
        }
        _ => true,
    }
}

/// Whether q still rises steeply into the step's end: the parabola through q at the
/// start, the midpoint and the end has a slope there of more than half the secant's over
/// the second half (3 q_b - 4 q_m + q_a > q_b - q_m, in units of the step). That slope
/// differs from q's own by q^(3)/12 over the step, so q can only turn down before the end
/// if its third derivative over one step is about six times its first; the error
/// control's steps are far shorter. The end probe is then skipped: before, it ran in
/// nearly every step and found a maximum in 0-8 of them per run (paper jump 0 of 34,
/// compressible 1 of 489, five compressible hops 8 of 4498), none of them skipped now.
#[inline]
fn rising_into_end(qa: f64, qm: f64, qb: f64) -> bool {
    let half = 2.0 * (qb - qm);
    half > 0.0 && 3.0 * qb - 4.0 * qm + qa > 0.5 * half
}

/// Whether q, with values qa, qb and slopes ra, rb at a step's ends, has a maximum inside
/// the step: it rises out of the start and falls into the end, or it rises out of the
/// start and still ends lower, or it ends higher and falls into the end. A smooth q
/// with none of these has at most a minimum inside (or a maximum and a minimum beside
/// each other, which needs a third derivative far larger than the step control allows;
/// see [`rising_into_end`]).
#[inline]
pub fn interior_maximum(qa: f64, qb: f64, ra: f64, rb: f64) -> bool {
    (ra > 0.0 && (rb < 0.0 || qa > qb)) || (rb < 0.0 && qb > qa)
}

/// Test support: how far `r` are from the derivatives of `q` at y along `f` (central
/// differences over 1 ns: the worst [`fd_error`]), for the slots `q` tracks there, and how
/// many of them were not 0.
#[cfg(test)]
pub(crate) fn rate_errors<const N: usize>(
    q: impl Fn(&SVector<f64, N>) -> Peaks,
    y: &SVector<f64, N>,
    f: &SVector<f64, N>,
    r: &Peaks,
) -> (f64, usize) {
    let (q0, dt) = (q(y), 1e-9);
    let (qp, qm) = (q(&(y + f * dt)), q(&(y - f * dt)));
    let (mut worst, mut nonzero) = (0.0f64, 0);
    for k in (0..peak::COUNT).filter(|&k| q0[k].is_finite()) {
        let fd = (qp[k] - qm[k]) / (2.0 * dt);
        let noise = 1e3 * f64::EPSILON * q0[k].abs() / dt;
        worst = worst.max(fd_error(fd, r[k], noise));
        nonzero += usize::from(r[k] != 0.0);
    }
    (worst, nonzero)
}

/// Test support: the relative error of an analytic derivative against its central
/// difference `fd`, beyond the difference's round-off `noise` (0 within it).
#[cfg(test)]
pub(crate) fn fd_error(fd: f64, analytic: f64, noise: f64) -> f64 {
    let excess = (fd - analytic).abs() - noise;
    if excess <= 0.0 {
        0.0
    } else {
        excess / fd.abs().max(analytic.abs())
    }
}

/// Raises `peaks` to the quantities at one point.
pub fn raise(peaks: &mut Peaks, v: &Peaks) {
    for (p, x) in peaks.iter_mut().zip(v) {
        *p = p.max(*x);
    }
}
