//! The DDS layer's health, as the node reports it.
//!
//! - [`install_library_logger`]: the `log` records of the vendored RustDDS and ros2-client
//!   (and any other crate using `log`) go to stderr in the node's console format, at WARN
//!   and above unless `--log-level rustdds:=debug` (or `ros2_client:=...`) says otherwise.
//!   They are not sent to `/rosout`: they come from RustDDS's own threads, and a
//!   publication from there would go back through them.
//! - [`watch`]: RustDDS runs every socket in two background threads (its event loop and
//!   Discovery). If one ends while the node runs, the node can neither send nor receive
//!   anything; the watch returns a reason, the node logs it at ERROR and exits non-zero, so
//!   that a supervisor restarts it instead of a process that looks alive but is deaf.
//! - [`end_thread_hook`]: `HOPPER_TEST_END_DDS_THREAD=event_loop|discovery` ends that
//!   thread right after start-up, as a fatal error in it would: the test hook of the watch
//!   (tests/test_pause.py). Not for anything else.

use std::io::Write;
use std::time::Duration;

use rustdds::{ParticipantThread, ThreadLiveness};

use super::ros_args::{RosArgs, Severity};

/// The crates whose records have their own level (`--log-level CRATE:=LEVEL`), named as
/// their `log` targets begin. Records of other crates are shown at WARN and above.
const LIBRARY_LOGGERS: [&str; 2] = ["rustdds", "ros2_client"];

/// How often [`watch`] looks at the DDS threads: a dead participant is reported within
/// this, and a look is two atomic loads.
const WATCH_PERIOD: Duration = Duration::from_millis(100);

/// Env var of the test hook ([`end_thread_hook`]).
pub const END_THREAD_ENV: &str = "HOPPER_TEST_END_DDS_THREAD";

/// A `log` backend: `[LEVEL] [sec.nsec] [target.with.dots]: message` on stderr, as the
/// node's own lines (`super::common::Logger`) and rclcpp's console output.
struct LibraryLogger {
    /// (crate, least severe level shown), for [`LIBRARY_LOGGERS`].
    levels: Vec<(&'static str, log::LevelFilter)>,
    /// For every other crate.
    other: log::LevelFilter,
}

fn filter(severity: Severity) -> log::LevelFilter {
    match severity {
        Severity::Debug => log::LevelFilter::Trace,
        Severity::Info => log::LevelFilter::Info,
        Severity::Warn => log::LevelFilter::Warn,
        // `log` has no FATAL: nothing below it is shown.
        Severity::Error => log::LevelFilter::Error,
        Severity::Fatal => log::LevelFilter::Off,
    }
}

fn severity(level: log::Level) -> Severity {
    match level {
        log::Level::Error => Severity::Error,
        log::Level::Warn => Severity::Warn,
        log::Level::Info => Severity::Info,
        log::Level::Debug | log::Level::Trace => Severity::Debug,
    }
}

impl LibraryLogger {
    /// Levels from the command line: a named `--log-level rustdds:=LEVEL` sets that crate's
    /// level; otherwise WARN, or the catch-all `--log-level LEVEL` if that is stricter (a
    /// catch-all DEBUG does not open RustDDS's per-datagram debug lines).
    fn new(args: &RosArgs) -> Self {
        let mut catch_all = Severity::Warn;
        for (name, level) in &args.log_levels {
            if name.is_none() {
                catch_all = (*level).max(Severity::Warn);
            }
        }
        let levels = LIBRARY_LOGGERS
            .iter()
            .map(|&krate| {
                let named = args
                    .log_levels
                    .iter()
                    .rev()
                    .find(|(n, _)| n.as_deref() == Some(krate))
                    .map(|(_, l)| *l);
                (krate, filter(named.unwrap_or(catch_all)))
            })
            .collect();
        LibraryLogger {
            levels,
            other: filter(catch_all),
        }
    }

    fn level_for(&self, target: &str) -> log::LevelFilter {
        let krate = target.split("::").next().unwrap_or(target);
        self.levels
            .iter()
            .find(|(k, _)| *k == krate)
            .map_or(self.other, |(_, l)| *l)
    }

    fn max_level(&self) -> log::LevelFilter {
        self.levels
            .iter()
            .map(|(_, l)| *l)
            .fold(self.other, Ord::max)
    }

    fn line(record: &log::Record<'_>, now: Duration) -> String {
        format!(
            "[{}] [{}.{:09}] [{}]: {}",
            severity(record.level()).as_str(),
            now.as_secs(),
            now.subsec_nanos(),
            record.target().replace("::", "."),
            record.args()
        )
    }
}

impl log::Log for LibraryLogger {
    fn enabled(&self, metadata: &log::Metadata<'_>) -> bool {
        metadata.level() <= self.level_for(metadata.target())
    }

    fn log(&self, record: &log::Record<'_>) {
        if !self.enabled(record.metadata()) {
            return;
        }
        let now = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .unwrap_or_default();
        // One write per line, so lines of different threads do not interleave; a closed
        // stderr loses the line and nothing else.
        let _ = writeln!(std::io::stderr().lock(), "{}", Self::line(record, now));
    }

    fn flush(&self) {
        let _ = std::io::stderr().flush();
    }
}

/// Installs the `log` backend of the libraries (once per process; a second call, or a
/// backend installed before, is left as it is). `--disable-stdout-logs` installs none.
pub fn install_library_logger(args: &RosArgs) {
    if !args.stdout_logs {
        return;
    }
    let logger = LibraryLogger::new(args);
    let max = logger.max_level();
    if log::set_boxed_logger(Box::new(logger)).is_ok() {
        log::set_max_level(max);
    }
}

/// Why the node cannot go on, if one of the participant's background threads has ended.
pub fn failure(liveness: &ThreadLiveness) -> Option<String> {
    let ended = liveness.ended();
    if ended.is_empty() {
        return None;
    }
    let names: Vec<String> = ended.iter().map(ToString::to_string).collect();
    Some(format!(
        "DDS has failed: {} ended (its error, if any, is logged above); the node can no \
         longer send or receive anything and exits so that it can be restarted",
        names.join(" and ")
    ))
}

/// Returns [`failure`] as soon as there is one; never while both threads run.
pub async fn watch(liveness: ThreadLiveness) -> String {
    let mut tick = tokio::time::interval(WATCH_PERIOD);
    tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    loop {
        tick.tick().await;
        if let Some(reason) = failure(&liveness) {
            return reason;
        }
    }
}

/// `error` (another part of the node has stopped) with its cause in front if that is a
/// DDS thread's end. The other part can see the end first: a thread's channels close
/// just before its flag does, so a failure is awaited for a few watch periods.
pub async fn explain(liveness: &ThreadLiveness, error: String) -> String {
    for _ in 0..5 {
        if let Some(reason) = failure(liveness) {
            return if error == reason {
                error
            } else {
                format!("{reason} ({error})")
            };
        }
        tokio::time::sleep(WATCH_PERIOD).await;
    }
    error
}

/// The test hook: the thread named by [`END_THREAD_ENV`], if set. An unknown name is an
/// error.
pub fn end_thread_hook() -> Result<Option<ParticipantThread>, String> {
    match std::env::var(END_THREAD_ENV) {
        Err(_) => Ok(None),
        Ok(v) => match v.as_str() {
            "event_loop" => Ok(Some(ParticipantThread::EventLoop)),
            "discovery" => Ok(Some(ParticipantThread::Discovery)),
            other => Err(format!(
                "{END_THREAD_ENV}={other}: expected event_loop or discovery"
            )),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(levels: &[&str]) -> RosArgs {
        let mut a = vec!["--ros-args".to_string()];
        for l in levels {
            a.push("--log-level".into());
            a.push((*l).into());
        }
        RosArgs::parse(a).unwrap()
    }

    #[test]
    fn libraries_warn_by_default_and_follow_named_levels() {
        use log::LevelFilter::*;
        let l = LibraryLogger::new(&args(&[]));
        assert_eq!(l.level_for("rustdds::rtps::dp_event_loop"), Warn);
        assert_eq!(l.level_for("ros2_client::node"), Warn);
        assert_eq!(l.level_for("mio::poll"), Warn);
        assert_eq!(l.max_level(), Warn);
        // A catch-all DEBUG leaves them at WARN; a stricter one applies.
        let l = LibraryLogger::new(&args(&["debug"]));
        assert_eq!(l.level_for("rustdds::discovery"), Warn);
        let l = LibraryLogger::new(&args(&["error"]));
        assert_eq!(l.level_for("rustdds::discovery"), Error);
        assert_eq!(l.level_for("mio"), Error);
        // A named level opens (or closes) that crate only; the last one wins.
        let l = LibraryLogger::new(&args(&[
            "rustdds:=info",
            "rustdds:=debug",
            "ros2_client:=fatal",
        ]));
        assert_eq!(l.level_for("rustdds::discovery"), Trace);
        assert_eq!(l.level_for("ros2_client"), Off);
        assert_eq!(l.level_for("rustdds_other"), Warn);
        assert_eq!(l.max_level(), Trace);
    }

    #[test]
    fn a_line_is_in_the_nodes_console_format() {
        let args = format_args!("dp_event_loop poll failed: {}", 4);
        let record = log::Record::builder()
            .level(log::Level::Error)
            .target("rustdds::rtps::dp_event_loop")
            .args(args)
            .build();
        assert_eq!(
            LibraryLogger::line(&record, Duration::new(1766400000, 5)),
            "[ERROR] [1766400000.000000005] [rustdds.rtps.dp_event_loop]: dp_event_loop poll failed: 4"
        );
    }
}
