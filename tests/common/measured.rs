//! Measured figures (benchmarks, network campaigns, agreement with an outside
//! reference): one JSON file per run of a command, `tests/measured/<record>.json`, and the
//! docs' `<!-- measured <record> <part> start -->` regions that quote it (tests/readme.rs).
//!
//! A record gives the command, the date, the conditions of the run and where its figures
//! come from, and per region (`part`) the region's numbers in the order the text has them,
//! each with a name: `["p50 (ms)", "1.80"]`. The region's numbers (as
//! [`figures_of`] reads them) must be exactly those, so a figure changes in
//! the record and the text follows (`UPDATE_README=1` rewrites them in place), and no
//! number in the region is without its named entry.

use std::collections::BTreeMap;
use std::path::Path;

use serde::Deserialize;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Record {
    /// What was run (the command line).
    pub command: String,
    /// When (YYYY-MM-DD), or the range of dates of the runs.
    pub date: String,
    /// The machine, its load, the rounds.
    pub conditions: String,
    /// Where the figures were taken from (the script's output, a transcription).
    pub source: String,
    /// Per region of the docs: its numbers, named, in order.
    pub regions: BTreeMap<String, Vec<(String, String)>>,
}

/// Every record of `dir`, by file stem.
pub fn load(dir: &Path) -> Result<BTreeMap<String, Record>, String> {
    let mut out = BTreeMap::new();
    let entries = std::fs::read_dir(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    for e in entries {
        let path = e.map_err(|e| e.to_string())?.path();
        if path.extension().is_none_or(|x| x != "json") {
            continue;
        }
        let text = std::fs::read_to_string(&path).map_err(|e| e.to_string())?;
        let r: Record =
            serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
        // A figure without its provenance is not a record.
        let date = r.date.as_bytes();
        let dated = date.len() == 10
            && date.iter().enumerate().all(|(i, c)| match i {
                4 | 7 => *c == b'-',
                _ => c.is_ascii_digit(),
            });
        if !dated
            || [&r.command, &r.conditions, &r.source]
                .iter()
                .any(|x| x.trim().is_empty())
        {
            return Err(format!(
                "{}: give the command, a date (YYYY-MM-DD), the conditions and the source",
                path.display()
            ));
        }
        for (part, figures) in &r.regions {
            for (name, value) in figures {
                let tokens = crate::doc_numbers::tokens(value);
                if tokens.len() != 1 || tokens[0].1 != *value {
                    return Err(format!(
                        "{}: {part}: `{name}` = `{value}` is not one number as the docs \
                         write it",
                        path.display()
                    ));
                }
            }
        }
        let stem = path.file_stem().unwrap().to_string_lossy().to_string();
        out.insert(stem, r);
    }
    Ok(out)
}

/// The record and part a region name refers to (`measured <record> <part>`).
pub fn region_of(name: &str) -> Option<(&str, &str)> {
    name.strip_prefix("measured ")?.split_once(' ')
}

/// The numbers of a region's text that are figures: not part of a name, a version or a
/// reference (`variant 2`, `FMI 3.0`, `item 4`).
pub fn figures_of(content: &str) -> Vec<(std::ops::Range<usize>, String)> {
    crate::doc_numbers::tokens(content)
        .into_iter()
        .filter(|(r, t)| !crate::doc_numbers::named(content, r.start, t))
        .collect()
}

/// Compares a region's numbers with its record's: `Ok(None)` when they are the same,
/// `Ok(Some(text))` the region with the record's numbers put in when only values differ,
/// `Err` when the count differs (the text must be edited by hand).
pub fn compare(content: &str, figures: &[(String, String)]) -> Result<Option<String>, String> {
    let tokens = figures_of(content);
    if tokens.len() != figures.len() {
        let shown: Vec<&str> = tokens.iter().map(|(_, t)| t.as_str()).collect();
        let want: Vec<&str> = figures.iter().map(|(_, v)| v.as_str()).collect();
        return Err(format!(
            "{} numbers in the text, {} in the record:\n  text:   {shown:?}\n  record: {want:?}",
            tokens.len(),
            figures.len()
        ));
    }
    if tokens.iter().zip(figures).all(|((_, t), (_, v))| t == v) {
        return Ok(None);
    }
    let mut out = content.to_string();
    for ((range, _), (_, v)) in tokens.iter().zip(figures).rev() {
        out.replace_range(range.clone(), v);
    }
    Ok(Some(out))
}
