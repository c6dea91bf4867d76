//! Log lines that can come in bursts (a live run's hops, unrecorded jumps), rate-limited
//! as rclcpp's `RCLCPP_INFO_THROTTLE` users expect: the first [`Throttle::burst`] lines of
//! each wall-clock second go out as they are, the rest are counted, and the next line
//! after that second says how many were held back.

use std::time::{Duration, Instant};

/// A per-second line budget.
#[derive(Debug, Clone)]
pub struct Throttle {
    burst: u32,
    window: Duration,
    started: Option<Instant>,
    sent: u32,
    held: u32,
}

impl Throttle {
    /// At most `burst` lines a second.
    pub fn new(burst: u32) -> Self {
        Throttle {
            burst,
            window: Duration::from_secs(1),
            started: None,
            sent: 0,
            held: 0,
        }
    }

    /// The line to log for `msg` at `now`, or `None` when it is held back (counted).
    pub fn line(&mut self, now: Instant, msg: &str) -> Option<String> {
        if self
            .started
            .is_none_or(|s| now.duration_since(s) >= self.window)
        {
            self.started = Some(now);
            self.sent = 0;
        }
        if self.sent >= self.burst {
            self.held += 1;
            return None;
        }
        self.sent += 1;
        Some(match std::mem::take(&mut self.held) {
            0 => msg.to_string(),
            n => format!("{msg} ({n} similar lines not logged before this one)"),
        })
    }

    /// Lines held back since the last one logged.
    pub fn held(&self) -> u32 {
        self.held
    }

    /// Once the second of held-back lines is over and no line has come since: the count,
    /// so that a burst that stops is still accounted for (`what` names the lines).
    pub fn flush(&mut self, now: Instant, what: &str) -> Option<String> {
        let over = self
            .started
            .is_some_and(|s| now.duration_since(s) >= self.window);
        if self.held == 0 || !over {
            return None;
        }
        let n = std::mem::take(&mut self.held);
        self.started = None;
        Some(format!(
            "{n} more {what} not logged (at most {} a second)",
            self.burst
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_burst_then_a_count() {
        let mut t = Throttle::new(3);
        let t0 = Instant::now();
        let ms = |k: u64| t0 + Duration::from_millis(k);
        let got: Vec<_> = (0..10)
            .map(|k| t.line(ms(k), &format!("hop {k}")))
            .collect();
        assert_eq!(got.iter().filter(|l| l.is_some()).count(), 3);
        assert_eq!(got[2].as_deref(), Some("hop 2"));
        assert_eq!(t.held(), 7);
        // The next second: the first line says what was held back.
        assert_eq!(
            t.line(ms(1000), "hop 10").as_deref(),
            Some("hop 10 (7 similar lines not logged before this one)")
        );
        assert_eq!(t.line(ms(1001), "hop 11").as_deref(), Some("hop 11"));
        assert_eq!(t.held(), 0);
    }

    #[test]
    fn a_burst_that_stops_is_counted_after_its_second() {
        let mut t = Throttle::new(2);
        let t0 = Instant::now();
        let ms = |k: u64| t0 + Duration::from_millis(k);
        for k in 0..5 {
            t.line(ms(k), "hop");
        }
        assert_eq!(t.flush(ms(500), "hop lines"), None);
        assert_eq!(
            t.flush(ms(1000), "hop lines").as_deref(),
            Some("3 more hop lines not logged (at most 2 a second)")
        );
        assert_eq!(t.flush(ms(3000), "hop lines"), None);
        assert_eq!(t.line(ms(3001), "hop").as_deref(), Some("hop"));
    }
}
