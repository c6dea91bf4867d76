//! The mutation runs of `tests/mutants/summary.json`: read, checked (each run's counts add
//! up, its missed mutants are as many as it says) and rendered as docs/development.md's
//! `mutation score` region (tests/readme.rs).

use serde::Deserialize;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Summary {
    /// What the file is, for whoever edits it.
    #[allow(dead_code)]
    pub about: String,
    pub tool: String,
    /// How long a whole run takes, as the docs say it.
    pub duration: String,
    pub runs: Vec<MutationRun>,
    /// Said after the score.
    pub notes: String,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MutationRun {
    pub date: String,
    pub commit: Option<String>,
    /// The examined files, or else `scope` says what was examined.
    #[serde(default)]
    pub files: Vec<String>,
    pub scope: Option<String>,
    pub note: Option<String>,
    pub mutants: u32,
    /// `None` when the run's log did not split caught from unviable for these files:
    /// then `caught_or_unviable` and `unviable_at_most` bound them.
    pub caught: Option<u32>,
    pub caught_or_unviable: Option<u32>,
    /// Of the caught, those caught by cargo-mutants' timeout (the mutant never ends).
    pub timeout: Option<u32>,
    pub missed: u32,
    pub unviable: Option<u32>,
    pub unviable_at_most: Option<u32>,
    pub unviable_note: Option<String>,
    /// Counted in the score: the latest run of each file.
    pub in_score: bool,
    pub missed_mutants: Vec<Missed>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Missed {
    pub mutants: String,
    pub count: u32,
    pub reason: String,
}

impl MutationRun {
    /// (least, most) caught and viable mutants.
    fn caught_and_viable(&self) -> ((u32, u32), (u32, u32)) {
        match (self.caught, self.unviable) {
            (Some(c), Some(u)) => ((c, c), (self.mutants - u, self.mutants - u)),
            _ => {
                let both = self.caught_or_unviable.unwrap();
                let most = self.unviable_at_most.unwrap();
                ((both - most, both), (self.mutants - most, self.mutants))
            }
        }
    }
}

/// The summary, or what is wrong with its numbers.
pub fn read(text: &str) -> Result<Summary, String> {
    let s: Summary = serde_json::from_str(text).map_err(|e| e.to_string())?;
    for (i, r) in s.runs.iter().enumerate() {
        let at = |what: String| {
            format!(
                "tests/mutants/summary.json, run {} ({}): {what}",
                i + 1,
                r.date
            )
        };
        match (
            r.caught,
            r.unviable,
            r.caught_or_unviable,
            r.unviable_at_most,
        ) {
            (Some(c), Some(u), None, None) => {
                if c + r.missed + u != r.mutants {
                    return Err(at(format!(
                        "caught {c} + missed {} + unviable {u} != mutants {}",
                        r.missed, r.mutants
                    )));
                }
                if r.timeout.is_none_or(|t| t > c) {
                    return Err(at(format!(
                        "timeout {:?} must be at most caught {c}",
                        r.timeout
                    )));
                }
            }
            (None, None, Some(cu), Some(most)) => {
                if cu + r.missed != r.mutants || most > cu || r.unviable_note.is_none() {
                    return Err(at(format!(
                        "caught or unviable {cu} + missed {} != mutants {}, or unviable_at_most \
                         {most} above it, or no unviable_note",
                        r.missed, r.mutants
                    )));
                }
            }
            _ => {
                return Err(at(
                    "give caught and unviable, or caught_or_unviable, unviable_at_most and \
                     unviable_note"
                        .into(),
                ))
            }
        }
        if r.files.is_empty() == r.scope.is_none() {
            return Err(at("give either files or scope".into()));
        }
        let listed: u32 = r.missed_mutants.iter().map(|m| m.count).sum();
        if listed != r.missed {
            return Err(at(format!(
                "{listed} missed mutants listed, {} missed",
                r.missed
            )));
        }
    }
    Ok(s)
}

fn percent(caught: u32, viable: u32) -> String {
    format!("{:.1} %", 100.0 * caught as f64 / viable as f64)
}

fn run_label(r: &MutationRun) -> String {
    let mut out = r.date.clone();
    if let Some(c) = &r.commit {
        out += &format!(", commit {c}");
    }
    if let Some(n) = &r.note {
        out += &format!(", {n}");
    }
    out
}

fn table(s: &Summary) -> String {
    let mut out = String::from(
        "| files | run | mutants | caught (of them by timeout) | missed | unviable |\n\
         |---|---|---|---|---|---|\n",
    );
    for r in &s.runs {
        let files = match &r.scope {
            Some(scope) => scope.clone(),
            None => r
                .files
                .iter()
                .map(|f| format!("`{}`", f.rsplit('/').next().unwrap()))
                .collect::<Vec<_>>()
                .join(", "),
        };
        let (caught, unviable) = match (r.caught, r.unviable) {
            (Some(c), Some(u)) => (format!("{c} ({})", r.timeout.unwrap()), u.to_string()),
            _ => (
                format!("{} less the unviable", r.caught_or_unviable.unwrap()),
                r.unviable_note.clone().unwrap(),
            ),
        };
        out += &format!(
            "| {files} | {} | {} | {caught} | {} | {unviable} |\n",
            run_label(r),
            r.mutants,
            r.missed
        );
    }
    out
}

/// The score over the runs that count: exact over those that split caught from unviable,
/// then bounded with the others.
fn score(s: &Summary) -> String {
    let counted: Vec<&MutationRun> = s.runs.iter().filter(|r| r.in_score).collect();
    let (exact, bounded): (Vec<&MutationRun>, Vec<&MutationRun>) =
        counted.iter().partition(|r| r.caught.is_some());
    let dates = |runs: &[&MutationRun]| {
        let mut d: Vec<&str> = runs.iter().map(|r| r.date.as_str()).collect();
        d.dedup();
        d.join(", ")
    };
    let sum = |runs: &[&MutationRun]| {
        runs.iter()
            .fold(((0, 0), (0, 0)), |((c0, c1), (v0, v1)), r| {
                let ((a, b), (x, y)) = r.caught_and_viable();
                ((c0 + a, c1 + b), (v0 + x, v1 + y))
            })
    };
    let ((c, _), (v, _)) = sum(&exact);
    let mut out = format!(
        "The runs of {} ({} files): **{c} of {v} viable mutants caught ({})**",
        dates(&exact),
        exact.iter().map(|r| r.files.len()).sum::<usize>(),
        percent(c, v)
    );
    if !bounded.is_empty() {
        let ((c0, c1), (v0, v1)) = sum(&counted);
        let (p0, p1) = (percent(c0, v0), percent(c1, v1));
        let p = if p0 == p1 {
            p0
        } else {
            format!("{p0} to {p1}")
        };
        out += &format!(
            "; with the {} run's {} files, {c0}-{c1} of {v0}-{v1} viable ({p})",
            dates(&bounded),
            bounded.iter().map(|r| r.files.len()).sum::<usize>()
        );
    }
    let rest: Vec<&MutationRun> = s.runs.iter().filter(|r| !r.in_score).collect();
    if !rest.is_empty() {
        out += &format!(
            ". Not counted, as later runs cover their files or they examined part of them: \
             the run of {}",
            dates(&rest)
        );
    }
    out + "."
}

/// `text`'s words in lines of at most `width` characters (a longer word alone).
pub fn wrap(text: &str, width: usize) -> String {
    let mut lines: Vec<String> = vec![];
    for w in text.split_whitespace() {
        match lines.last_mut() {
            Some(l) if l.len() + 1 + w.len() <= width => {
                l.push(' ');
                l.push_str(w);
            }
            _ => lines.push(w.to_string()),
        }
    }
    lines.join("\n")
}

/// The `mutation score` region of docs/development.md.
pub fn render(s: &Summary) -> String {
    let mut out = format!("Runs ({}), by file:\n\n{}\n", s.tool, table(s));
    out += &wrap(
        &format!("{} {} The missed ones, and why:", score(s), s.notes),
        90,
    );
    out += "\n\n";
    for r in &s.runs {
        for m in &r.missed_mutants {
            let count = if m.count > 1 {
                format!("{} mutants, ", m.count)
            } else {
                String::new()
            };
            out += &format!("- `{}` ({count}{} run): {}\n", m.mutants, r.date, m.reason);
        }
    }
    out
}
