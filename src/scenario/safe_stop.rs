//! Where a safe stop asked for during a run's replay takes over. The node publishes a
//! run's samples on a clock; a stop (a cancelled goal, `~/stop`) between two samples
//! replaces the rest of the run by its safe stop ([`super::actuator::Actuator::stop`])
//! from the simulated time reached, and the replay goes on in the stopped run after the
//! last sample out (the two runs' traces are the same before the stop).

use crate::sim::outcome::HopSample;

/// The simulated time the stop takes effect at (s since the run's start): the replay's
/// `clock` (`None`: an unpaced replay, which has reached what is out), never before
/// the last sample out (`published`; `None`: nothing out yet, 0).
pub fn stop_time(published: Option<f64>, clock: Option<f64>) -> f64 {
    let published = published.unwrap_or(0.0);
    clock.unwrap_or(published).max(published)
}

/// The index in the stopped run's `trace` to go on with: the first sample after the last
/// one out at `published` (s), or 0 when nothing is out.
pub fn resume_index(trace: &[HopSample], published: Option<f64>) -> usize {
    match published {
        None => 0,
        Some(t) => trace.partition_point(|s| s.sample.time <= t),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::accuracy::{close, within};
    use crate::params::leg::Orientation;
    use crate::params::table::Settings;
    use crate::scenario::actuator::{Actuator, JumpRequest, SimulatedActuator};

    #[test]
    fn the_stop_is_at_the_clock_never_before_what_is_out() {
        assert_eq!(stop_time(None, None), 0.0);
        assert_eq!(stop_time(None, Some(0.012)), 0.012);
        // Unpaced: where the replay is.
        assert_eq!(stop_time(Some(0.021), None), 0.021);
        // Paced: the clock runs ahead of the last sample out...
        assert_eq!(stop_time(Some(0.021), Some(0.0215)), 0.0215);
        // ...and a clock behind it cannot undo a published sample.
        assert_eq!(stop_time(Some(0.021), Some(0.02)), 0.021);
    }

    #[test]
    fn the_replay_goes_on_after_the_last_sample_out() {
        // Three 30 mm hops of the vertical leg sampled at 1 kHz, stopped in the first
        // push after its 30th sample went out: the body lifts off at the cutoff, flies
        // and lands on the closed valve.
        let act = SimulatedActuator::default();
        let mut s = Settings::default();
        s.leg.orientation = Orientation::Vertical;
        let req = JumpRequest::new(2, 0.03, 3, false, 1000.0).unwrap();
        let full = act.jump(&s, &req).unwrap();
        let out = full.trace[29].sample.time;
        close("the 30th sample's time", out, 0.029, 2e-15);
        let t_stop = stop_time(Some(out), None);
        let stopped = act.stop(&s, &req, &full, t_stop).unwrap();
        let k = resume_index(&stopped.trace, Some(out));
        // No sample twice, none skipped: the next one is the 1 ms grid's next point.
        assert_eq!(k, 30);
        assert!(stopped.trace.len() > k + 100, "{}", stopped.trace.len());
        close(
            "the next sample's time",
            stopped.trace[k].sample.time,
            0.030,
            2e-15,
        );
        // What went out is the stopped run's start too.
        let mut worst: f64 = 0.0;
        for (a, b) in full.trace[..k].iter().zip(&stopped.trace[..k]) {
            assert_eq!(a.sample.time, b.sample.time);
            worst = worst.max((a.sample.velocity - b.sample.velocity).abs());
        }
        within("the stopped run's trace until the stop (m/s)", worst, 1e-9);
        // Nothing out yet: from the start.
        assert_eq!(resume_index(&stopped.trace, None), 0);
    }
}
