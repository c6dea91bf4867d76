//! Accuracy assertions that know their bound and record the error they achieved.
//!
//! Every accuracy assertion of the Rust tests goes through [`within`] (or [`close`],
//! [`close_over`], which compute the error first). Each call
//! - fails when the error is above its bound (or not finite);
//! - fails when the bound is more than [`STALE_RATIO`] times the error achieved: a bound
//!   that loose no longer tests what it claims (it was set before a better stepper, or at
//!   the level of a physics change). Errors below one ulp count as one ulp
//!   (`f64::EPSILON`), so an exact result needs a bound of at most 100 ulp;
//! - appends one line (test, what, achieved, bound, ratio) to
//!   `<target>/accuracy/<test binary>.tsv`, which `tests/accuracy_report.py` turns into the
//!   report. With `HOPPER_ACCURACY_VERBOSE=1` (and `--nocapture`) each test also prints one
//!   line: its assertion count and its loosest bound/achieved ratio.
//!
//! Checks that are meant to be wide (a plausibility range, a physical limit) say so in
//! their name: [`plausible`]. They are recorded as such and exempt from the stale rule.
//!
//! The same file is the lib's `#[cfg(test)] mod accuracy` (`src/lib.rs`) and the
//! integration tests' `common::accuracy`.

use std::cell::RefCell;
use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::PathBuf;
use std::sync::{Mutex, OnceLock};

/// A bound more than this many times the error achieved is stale.
pub const STALE_RATIO: f64 = 100.0;

/// `achieved`, a dimensionless error (relative, or over a stated scale), is at most
/// `bound`, and `bound` at most [`STALE_RATIO`] times `achieved`.
#[track_caller]
pub fn within(what: &str, achieved: f64, bound: f64) {
    let ratio = bound / achieved.max(f64::EPSILON);
    record(what, achieved, bound, Kind::Accuracy);
    assert!(
        achieved <= bound,
        "{what}: error {achieved:.3e} is above its bound {bound:.1e}"
    );
    assert!(
        ratio <= STALE_RATIO,
        "{what}: bound {bound:.1e} is {ratio:.0}x the error achieved ({achieved:.2e}): a stale \
         bound (over {STALE_RATIO}x); set it about 10x the error"
    );
}

/// The relative error |value - reference| / |reference| is within `bound`.
#[track_caller]
pub fn close(what: &str, value: f64, reference: f64, bound: f64) {
    within(what, rel_err(value, reference), bound);
}

/// |value - reference| / scale is within `bound`: for quantities that cross zero, over a
/// scale that says what "small" means (the stroke, the supply pressure...).
#[track_caller]
pub fn close_over(what: &str, value: f64, reference: f64, scale: f64, bound: f64) {
    within(what, (value - reference).abs() / scale, bound);
}

/// |value - reference| / |reference|; NaN for a NaN on either side (which fails `within`).
pub fn rel_err(value: f64, reference: f64) -> f64 {
    let e = (value - reference).abs() / reference.abs();
    if value == reference {
        0.0
    } else {
        e
    }
}

/// A wide check on purpose: `value` lies in `[lo, hi]` (a plausibility range or a
/// physical limit, not an accuracy). Recorded, exempt from the stale rule.
#[track_caller]
pub fn plausible(what: &str, value: f64, lo: f64, hi: f64) {
    record(what, value, hi, Kind::Plausible);
    assert!(
        (lo..=hi).contains(&value),
        "{what}: {value:e} is outside its plausible range [{lo:e}, {hi:e}]"
    );
}

#[derive(Clone, Copy, PartialEq)]
enum Kind {
    Accuracy,
    Plausible,
}

/// The loosest assertion of the running test (thread), printed when the thread ends.
struct TestSummary {
    test: String,
    count: usize,
    loosest: Option<(f64, String)>,
}

impl Drop for TestSummary {
    fn drop(&mut self) {
        if self.count == 0 || std::env::var_os("HOPPER_ACCURACY_VERBOSE").is_none() {
            return;
        }
        let loosest = match &self.loosest {
            Some((r, what)) => format!("loosest bound {r:.1}x the error ({what})"),
            None => "plausibility checks only".to_string(),
        };
        eprintln!(
            "accuracy: {}: {} assertions, {loosest}",
            self.test, self.count
        );
    }
}

thread_local! {
    static SUMMARY: RefCell<TestSummary> = RefCell::new(TestSummary {
        test: test_name(),
        count: 0,
        loosest: None,
    });
}

/// libtest names each test's thread after the test.
fn test_name() -> String {
    std::thread::current()
        .name()
        .unwrap_or("unnamed")
        .to_string()
}

fn record(what: &str, achieved: f64, bound: f64, kind: Kind) {
    let ratio = bound / achieved.max(f64::EPSILON);
    SUMMARY.with(|s| {
        let mut s = s.borrow_mut();
        s.count += 1;
        if kind == Kind::Accuracy && s.loosest.as_ref().is_none_or(|(r, _)| ratio > *r) {
            s.loosest = Some((ratio, what.to_string()));
        }
    });
    let kind = match kind {
        Kind::Accuracy => "accuracy",
        Kind::Plausible => "plausible",
    };
    let line = format!(
        "{}\t{}\t{kind}\t{achieved:e}\t{bound:e}\t{ratio:.3}\n",
        test_name(),
        what.replace(['\t', '\n'], " ")
    );
    if let Some(f) = report_file() {
        let _ = f.lock().map(|mut f| f.write_all(line.as_bytes()));
    }
}

/// `<target>/accuracy/<binary>.tsv`, truncated at this process's first record: the test
/// binary runs from `<target>/<profile>/deps/`.
fn report_file() -> Option<&'static Mutex<File>> {
    static FILE: OnceLock<Option<Mutex<File>>> = OnceLock::new();
    FILE.get_or_init(|| {
        let exe = std::env::current_exe().ok()?;
        let target = exe.parent()?.parent()?.parent()?;
        let stem = exe.file_stem()?.to_string_lossy();
        // `physics-0123abcd` -> `physics`: one file per test binary, kept across rebuilds.
        let name = stem.rsplit_once('-').map_or(&*stem, |(n, _)| n).to_string();
        let dir: PathBuf = target.join("accuracy");
        std::fs::create_dir_all(&dir).ok()?;
        let file = OpenOptions::new()
            .create(true)
            .write(true)
            .truncate(true)
            .open(dir.join(format!("{name}.tsv")))
            .ok()?;
        Some(Mutex::new(file))
    })
    .as_ref()
}
