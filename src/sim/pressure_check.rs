//! What a run's pressures say about the actuator: the cavitation rule on a sample, and
//! the levels of the supply and peak pressures against the rated pressure. The node's
//! `/diagnostics` reports these findings.

use super::outcome::Sample;

/// Above this share of the rated pressure a pressure is a warning.
pub const PRESSURE_WARN_SHARE: f64 = 0.9;

/// How serious a finding is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Level {
    Warn,
    Error,
}

/// Whether chamber A cavitates in `s`: at the tank pressure (the cavitation floor) while
/// the piston pushes and moves out.
pub fn cavitating(s: &Sample) -> bool {
    s.in_contact && s.velocity > 0.0 && s.p_a <= s.p_tank
}

/// A pressure `p` against the rating `rated` (Pa): an error above it, a warning above
/// [`PRESSURE_WARN_SHARE`] of it, nothing otherwise.
pub fn pressure_level(p: f64, rated: f64) -> Option<Level> {
    if p > rated {
        Some(Level::Error)
    } else if p > PRESSURE_WARN_SHARE * rated {
        Some(Level::Warn)
    } else {
        None
    }
}

/// The findings on the supply pressure, the last run's peak pressure (Pa) and its
/// cavitating samples, against the rated pressure, in that order: each a level and
/// what is wrong.
pub fn pressure_findings(
    supply: f64,
    rated: f64,
    peak: f64,
    cavitation_samples: u32,
) -> Vec<(Level, String)> {
    let bar = |p: f64| format!("{:.2} bar", p / 1e5);
    let mut out = Vec::new();
    for (what, p) in [("supply pressure", supply), ("peak pressure", peak)] {
        match pressure_level(p, rated) {
            Some(Level::Error) => out.push((
                Level::Error,
                format!("{what} {} above the rated {}", bar(p), bar(rated)),
            )),
            Some(Level::Warn) => out.push((
                Level::Warn,
                format!("{what} {} above 90 % of the rated {}", bar(p), bar(rated)),
            )),
            None => {}
        }
    }
    if cavitation_samples > 0 {
        out.push((
            Level::Warn,
            format!("chamber A cavitated in the last run ({cavitation_samples} samples)"),
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn levels_follow_the_rating() {
        let rated = 3.5e7;
        assert_eq!(pressure_level(2.1e7, rated), None);
        // 90 % of 350 bar is 315 bar.
        assert_eq!(pressure_level(3.15e7, rated), None);
        assert_eq!(pressure_level(3.2e7, rated), Some(Level::Warn));
        assert_eq!(pressure_level(3.5e7, rated), Some(Level::Warn));
        assert_eq!(pressure_level(3.6e7, rated), Some(Level::Error));
    }

    #[test]
    fn findings_name_what_is_wrong() {
        assert!(pressure_findings(2.1e7, 3.5e7, 0.0, 0).is_empty());
        let f = pressure_findings(3.6e7, 3.5e7, 3.2e7, 2);
        assert_eq!(
            f,
            vec![
                (
                    Level::Error,
                    "supply pressure 360.00 bar above the rated 350.00 bar".to_string()
                ),
                (
                    Level::Warn,
                    "peak pressure 320.00 bar above 90 % of the rated 350.00 bar".to_string()
                ),
                (
                    Level::Warn,
                    "chamber A cavitated in the last run (2 samples)".to_string()
                ),
            ]
        );
    }

    #[test]
    fn cavitation_is_chamber_a_at_tank_while_pushing_out() {
        let s = Sample {
            p_a: 0.0,
            p_tank: 0.0,
            velocity: 0.5,
            in_contact: true,
            ..Sample::default()
        };
        assert!(cavitating(&s));
        assert!(!cavitating(&Sample { p_a: 1e5, ..s }));
        // Retracting, or in flight: the floor is not a cavitating push.
        assert!(!cavitating(&Sample {
            velocity: -0.5,
            ..s
        }));
        assert!(!cavitating(&Sample { velocity: 0.0, ..s }));
        assert!(!cavitating(&Sample {
            in_contact: false,
            ..s
        }));
    }

    #[test]
    fn a_real_jump_does_not_cavitate_at_the_paper_settings() {
        // The paper's jump with its accumulator: chamber A stays above the tank
        // pressure throughout the push.
        let s = crate::params::table::Settings::default();
        let opts = crate::sim::options::SimOptions {
            sample_rate: Some(1000.0),
            ..crate::sim::options::SimOptions::default()
        };
        let r = crate::scenario::jump::simulate(&s.actuator, &opts).unwrap();
        assert!(r.trace.len() > 10);
        assert_eq!(r.trace.iter().filter(|x| cavitating(&x.sample)).count(), 0);
    }
}
