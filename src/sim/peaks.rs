//! Peaks on the dense output: the one place maxima are found, so they do not depend on
//! whether (or how finely) a trace is sampled.

use nalgebra::SVector;

use super::model::{peak, Peaks};
use crate::integrator::DenseStep;

/// Raises `peaks` to the maxima of `q(t)` over [t0, t_end] of one step.
///
/// A maximum inside the step shows as a midpoint above both ends, or as an end whose
/// value rises on the way in (a maximum between that end and the midpoint, which the
/// midpoint alone misses). Golden-section search locates it on that half of the step (or
/// on the whole step when the midpoint is highest), to 1e-4 of the step. The slope at an
/// end is only probed when that end is at or above the peak so far: a maximum near the
/// end of a step must then be the new peak. Every point evaluated also raises all the
/// other slots. `qa` (if known) and `qb` are the quantities at the step's start and at
/// `t_end`.
pub fn search_step<const N: usize, S: DenseStep<N>>(
    step: &S,
    t_end: f64,
    peaks: &mut Peaks,
    qa: Option<Peaks>,
    qb: Peaks,
    q: impl Fn(&SVector<f64, N>) -> Peaks,
) {
    let at = |t: f64| q(&step.eval(t));
    let (a, b) = (step.t0(), t_end);
    let eps = 1e-6 * (b - a);
    let qa = qa.unwrap_or_else(|| q(step.y0()));
    let qm = at(0.5 * (a + b));
    let so_far = *peaks;
    let (mut qa_in, mut qb_in) = (None, None);
    // Slots searched so far with their bracket: a slot with the same values at the three
    // points is the same function there (p_gas = p_a while the accumulator holds oil),
    // and the point found for it has raised this slot too.
    let mut searched: [Option<(f64, f64, [f64; 3])>; peak::COUNT] = [None; peak::COUNT];
    for k in 0..peak::COUNT {
        let bracket = if qm[k] > qa[k].max(qb[k]) {
            Some((a, b))
        } else if qb[k] > qa[k] && qb[k] >= so_far[k] {
            let q_in = *qb_in.get_or_insert_with(|| at(b - eps));
            (q_in[k] > qb[k]).then_some((0.5 * (a + b), b))
        } else if qa[k] > qb[k] && qa[k] >= so_far[k] {
            let q_in = *qa_in.get_or_insert_with(|| at(a + eps));
            (q_in[k] > qa[k]).then_some((a, 0.5 * (a + b)))
        } else {
            None
        };
        if let Some((lo, hi)) = bracket {
            let key = (lo, hi, [qa[k], qm[k], qb[k]]);
            if searched[..k].contains(&Some(key)) {
                continue;
            }
            searched[k] = Some(key);
            let tp = crate::search::golden_max(|tt| at(tt)[k], lo, hi, 1e-4 * (b - a));
            raise(peaks, &at(tp));
        }
    }
}

/// Raises `peaks` to the quantities at one point.
pub fn raise(peaks: &mut Peaks, v: &Peaks) {
    for (p, x) in peaks.iter_mut().zip(v) {
        *p = p.max(*x);
    }
}
