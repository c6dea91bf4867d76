//! `/diagnostics` (diagnostic_msgs/msg/DiagnosticArray, 1 Hz): the actuator's status from
//! the settings, the last run's pressures, the refusals and the live run's watchdog.

use std::sync::atomic::{AtomicU32, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use ros2_client::{MessageTypeName, Publisher, QosProfile};

use super::common::Common;
use super::endpoints::command_qos;
use crate::interfaces::messages::*;
use crate::sim::outcome::HopSample;
use crate::sim::pressure_check;

/// What `/diagnostics` reports beside the settings: refusals (of `~/jump` and `~/hop`)
/// and the last run.
#[derive(Default)]
pub struct Stats {
    refused: AtomicU32,
    last_refusal: Mutex<String>,
    last_run: Mutex<Option<RunStats>>,
}

impl Stats {
    /// A command or goal refused for `reason`.
    pub fn count_refusal(&self, reason: &str) {
        self.refused.fetch_add(1, Ordering::SeqCst);
        *self.last_refusal.lock().unwrap_or_else(|p| p.into_inner()) = reason.to_string();
    }

    /// The published part of the last run.
    pub fn set_last_run(&self, stats: RunStats) {
        *self.last_run.lock().unwrap_or_else(|p| p.into_inner()) = Some(stats);
    }
}

/// `/diagnostics`: as diagnostic_updater publishes it (reliable, volatile, keep_last 10).
fn diagnostics_qos() -> QosProfile {
    command_qos()
}

/// The `/diagnostics` publisher and what it reports.
pub struct Diagnostics {
    common: Arc<Common>,
    stats: Arc<Stats>,
    diagnostics: Publisher<DiagnosticArray>,
}

impl Diagnostics {
    pub fn new(
        node: &mut ros2_client::Node,
        common: Arc<Common>,
        stats: Arc<Stats>,
    ) -> Result<Self, String> {
        let err = |what: &str, e: &dyn std::fmt::Display| format!("cannot create {what}: {e}");
        let n = ros2_client::Name::new("/", "diagnostics").map_err(|e| err("/diagnostics", &e))?;
        let t = node
            .create_topic(
                &n,
                MessageTypeName::new("diagnostic_msgs", "DiagnosticArray"),
                &diagnostics_qos(),
            )
            .map_err(|e| err("/diagnostics", &e))?;
        let diagnostics = node
            .create_publisher(&t, None)
            .map_err(|e| err("/diagnostics", &e))?;
        Ok(Diagnostics {
            common,
            stats,
            diagnostics,
        })
    }

    /// `/diagnostics` once a second.
    pub async fn serve(&self) {
        let mut tick = tokio::time::interval(Duration::from_secs(1));
        tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
        loop {
            tick.tick().await;
            let msg = DiagnosticArray {
                header: self.common.header(),
                status: vec![self.status()],
            };
            if let Err(e) = self.diagnostics.async_publish(msg).await {
                self.common
                    .log()
                    .warn(&format!("cannot publish /diagnostics: {e:?}"));
            }
        }
    }

    /// The actuator's status now.
    fn status(&self) -> DiagnosticStatus {
        let common = &self.common;
        let settings = common.snapshot();
        let stats = &self.stats;
        let last = *stats.last_run.lock().unwrap_or_else(|p| p.into_inner());
        let last_refusal = stats
            .last_refusal
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .clone();
        let watchdog = common.watchdog_state();
        let input = DiagnosticInput {
            supply_pressure: settings.actuator.supply_pressure,
            rated_pressure: settings.node.rated_pressure,
            last,
            jumps_run: common.jumps_done(),
            refused: stats.refused.load(Ordering::SeqCst),
            last_refusal,
            watchdog,
            running: common.is_busy(),
        };
        let mut status = input.status();
        let identity = common.identity();
        status.name = format!("{}: hydraulic actuator", identity.name);
        status.hardware_id = format!("{} (simulated)", identity.fully_qualified_name());
        status
    }
}

/// The pressures of the last run's published part.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct RunStats {
    pub jump_id: u32,
    /// Pa: the largest chamber A, chamber B and gas pressure (samples and the hops'
    /// peaks on the dense output).
    pub peak_pressure: f64,
    /// Samples where chamber A is at the tank pressure (the cavitation floor) while the
    /// piston pushes and moves out.
    pub cavitation_samples: u32,
    pub stopped: bool,
}

impl RunStats {
    /// Takes one published sample.
    pub fn sample(&mut self, s: &HopSample) {
        let x = &s.sample;
        self.peak_pressure = self.peak_pressure.max(x.p_a).max(x.p_b).max(x.p_gas);
        if pressure_check::cavitating(x) {
            self.cavitation_samples += 1;
        }
    }
    /// Takes one hop's result (its peaks).
    pub fn hop(&mut self, r: &JumpResult) {
        self.peak_pressure = self
            .peak_pressure
            .max(r.peak_chamber_a_pressure)
            .max(r.peak_chamber_b_pressure)
            .max(r.peak_gas_pressure);
    }
}

/// What one `/diagnostics` status is made of.
#[derive(Debug, Clone, PartialEq)]
pub struct DiagnosticInput {
    /// Pa
    pub supply_pressure: f64,
    /// Pa
    pub rated_pressure: f64,
    pub last: Option<RunStats>,
    pub jumps_run: u32,
    pub refused: u32,
    pub last_refusal: String,
    pub watchdog: &'static str,
    pub running: bool,
}

impl DiagnosticInput {
    /// Level, message and values: ERROR when the supply or the last run's peak pressure
    /// is above the rating, WARN above 90 % of it, when the last run cavitated or the
    /// watchdog has closed the valve; OK otherwise.
    pub fn status(&self) -> DiagnosticStatus {
        let rated = self.rated_pressure;
        let peak = self.last.map_or(0.0, |l| l.peak_pressure);
        let cavitation = self.last.map_or(0, |l| l.cavitation_samples);
        let mut level = DiagnosticStatus::OK;
        let mut why = Vec::new();
        let mut raise = |l: u8, what: String| {
            level = level.max(l);
            why.push(what);
        };
        for (l, what) in
            pressure_check::pressure_findings(self.supply_pressure, rated, peak, cavitation)
        {
            let l = match l {
                pressure_check::Level::Warn => DiagnosticStatus::WARN,
                pressure_check::Level::Error => DiagnosticStatus::ERROR,
            };
            raise(l, what);
        }
        if self.watchdog.starts_with("tripped") {
            raise(
                DiagnosticStatus::WARN,
                "watchdog: no ~/valve_command, valve closed".into(),
            );
        }
        let message = if why.is_empty() {
            if self.running {
                "OK: running".to_string()
            } else {
                "OK".to_string()
            }
        } else {
            why.join("; ")
        };
        let kv = |k: &str, v: String| KeyValue {
            key: k.to_string(),
            value: v,
        };
        DiagnosticStatus {
            level,
            name: String::new(),
            message,
            hardware_id: String::new(),
            values: vec![
                kv("supply_pressure [Pa]", format!("{}", self.supply_pressure)),
                kv("rated_pressure [Pa]", format!("{rated}")),
                kv(
                    "last_run_jump_id",
                    self.last.map_or("none".into(), |l| l.jump_id.to_string()),
                ),
                kv("last_run_peak_pressure [Pa]", format!("{peak}")),
                kv("last_run_cavitation_samples", cavitation.to_string()),
                kv(
                    "last_run_stopped",
                    self.last.is_some_and(|l| l.stopped).to_string(),
                ),
                kv("jumps_run", self.jumps_run.to_string()),
                kv("jumps_refused", self.refused.to_string()),
                kv("last_refusal", self.last_refusal.clone()),
                kv("watchdog", self.watchdog.to_string()),
                kv("running", self.running.to_string()),
            ],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn input() -> DiagnosticInput {
        DiagnosticInput {
            supply_pressure: 2.1e7,
            rated_pressure: 3.5e7,
            last: None,
            jumps_run: 0,
            refused: 0,
            last_refusal: String::new(),
            watchdog: "inactive",
            running: false,
        }
    }

    #[test]
    fn levels_follow_the_ratings() {
        let s = input().status();
        assert_eq!(s.level, DiagnosticStatus::OK);
        assert_eq!(s.message, "OK");
        let get = |s: &DiagnosticStatus, k: &str| {
            s.values
                .iter()
                .find(|v| v.key == k)
                .map(|v| v.value.clone())
                .unwrap()
        };
        assert_eq!(get(&s, "supply_pressure [Pa]"), "21000000");
        let mut i = input();
        i.last = Some(RunStats {
            jump_id: 3,
            peak_pressure: 3.2e7,
            ..RunStats::default()
        });
        let s = i.status();
        assert_eq!(s.level, DiagnosticStatus::WARN);
        assert!(
            s.message.contains("peak pressure 320.00 bar"),
            "{}",
            s.message
        );
        i.supply_pressure = 3.6e7;
        let s = i.status();
        assert_eq!(s.level, DiagnosticStatus::ERROR);
        assert!(s
            .message
            .contains("supply pressure 360.00 bar above the rated 350.00 bar"));
        let mut i = input();
        i.last = Some(RunStats {
            cavitation_samples: 2,
            ..RunStats::default()
        });
        assert_eq!(i.status().level, DiagnosticStatus::WARN);
        let mut i = input();
        i.watchdog = "tripped: valve closed";
        assert_eq!(i.status().level, DiagnosticStatus::WARN);
    }

    #[test]
    fn run_stats_take_samples_and_peaks() {
        let mut r = RunStats::default();
        let mut s = HopSample {
            sample: crate::sim::outcome::Sample::default(),
            phase: crate::sim::outcome::Phase::Stance,
            height: 0.0,
            body_velocity: 0.0,
        };
        s.sample.p_a = 1e7;
        s.sample.p_gas = 1.2e7;
        s.sample.in_contact = true;
        s.sample.velocity = 0.5;
        r.sample(&s);
        assert_eq!(r.peak_pressure, 1.2e7);
        assert_eq!(r.cavitation_samples, 0);
        s.sample.p_a = 0.0;
        r.sample(&s);
        assert_eq!(r.cavitation_samples, 1);
        r.hop(&JumpResult {
            peak_chamber_b_pressure: 2e7,
            ..Default::default()
        });
        assert_eq!(r.peak_pressure, 2e7);
    }
}
