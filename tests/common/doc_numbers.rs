//! Finds the numbers of a user-docs page that nothing checks (tests/readme.rs).
//!
//! A number is checked when it sits in a marked region (`<!-- NAME start -->` ...
//! `<!-- NAME end -->`, rendered from tests/golden.json, a committed record of runs or the
//! code's tables), or in the `# ->` comment of a `hopper_sim` line that the commands test
//! runs. A number that is not a result is recognised by its kind ([`Kind`]): program text
//! in a code block, a reference to a numbered thing (the paper's eq. 9, Fig. 3), a version,
//! a date, a name with a number in it (ROS 2), a parameter's default quoted with its unit
//! (checked against the parameter table), or a phrase of the allow-list
//! (tests/common/doc_numbers.allow), which says for each phrase why it is not a result.
//! Everything else is reported with its page and line.

use std::collections::BTreeMap;
use std::ops::Range;

/// Why a number needs no check of its own.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
pub enum Kind {
    /// In a marked region: rendered and compared by tests/readme.rs.
    Region,
    /// In the `# ->` comment of a `hopper_sim` line: the commands test checks it is printed.
    QuotedOutput,
    /// Program text in a code block (a command's arguments, code), outside its comments.
    Code,
    /// A numbered thing: the paper's equations, figures and tables, PATCHED.md's items.
    Reference,
    /// A version of a tool, crate, format or platform.
    Version,
    /// A date (YYYY-MM-DD).
    Date,
    /// Part of a name: ROS 2, FMI 3.0, variant 2.
    Name,
    /// What a value means rather than a figure: `0 = off`, `t = 0`, `u in [-1, 1]`,
    /// `> 0`, an enumeration's value after its name (`` `MODE_MAX_EFFORT` (0) ``).
    Definition,
    /// A parameter's default with its unit, equal to the parameter table's.
    Default,
    /// A phrase of the allow-list, with its category.
    Allowed(String),
}

/// One number of a page.
#[derive(Debug, Clone)]
pub struct Number {
    pub line: usize,
    pub text: String,
    pub kind: Option<Kind>,
}

/// An allow-list phrase: the page it is on, its category, the words (white space
/// normalised) that contain the number(s).
#[derive(Debug, Clone)]
pub struct Phrase {
    pub page: String,
    pub category: String,
    pub text: String,
}

/// Parses the allow-list: `## category` headings (with their justification on the
/// following `#` lines), then `page: phrase` lines.
pub fn parse_allow_list(text: &str) -> Result<Vec<Phrase>, String> {
    let mut out = vec![];
    let mut category = None;
    for (n, line) in text.lines().enumerate() {
        let line = line.trim();
        if let Some(c) = line.strip_prefix("## ") {
            category = Some(c.trim().to_string());
        } else if line.is_empty() || line.starts_with('#') {
            continue;
        } else {
            let (page, phrase) = line
                .split_once(": ")
                .ok_or_else(|| format!("allow-list line {}: expected `page: phrase`", n + 1))?;
            let category = category
                .clone()
                .ok_or_else(|| format!("allow-list line {}: no `## category` above", n + 1))?;
            out.push(Phrase {
                page: page.to_string(),
                category,
                text: words(phrase),
            });
        }
    }
    Ok(out)
}

/// White space runs as one space.
pub fn words(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}

fn word_char(c: u8) -> bool {
    c.is_ascii_alphanumeric() || c == b'_'
}

/// The numbers of `text` with their byte ranges: `92.39`, `-1.23e-7`, `1,998,222`, a
/// date `2026-12-24` or a version `0.12.1` as one; not digits inside a word (`p50`,
/// `RIHS01`, `DIR_0`), a unit's or a variable's exponent (`m^3`, `v^2`) or `1/m`.
pub fn tokens(text: &str) -> Vec<(Range<usize>, String)> {
    let b = text.as_bytes();
    let digit = |i: usize| b.get(i).is_some_and(|c| c.is_ascii_digit());
    let run = |mut i: usize| {
        while digit(i) {
            i += 1;
        }
        i
    };
    let mut out = vec![];
    let mut i = 0;
    while i < b.len() {
        let signed = b[i] == b'-' && digit(i + 1) && (i == 0 || !word_char(b[i - 1]));
        let starts = digit(i) || signed;
        let prev = if i > 0 { b[i - 1] } else { b' ' };
        let in_word = word_char(prev) || prev == b'.';
        let exponent = prev == b'^' && i >= 2 && b[i - 2].is_ascii_alphabetic();
        if !starts || (!signed && (in_word || exponent)) {
            i += 1;
            continue;
        }
        let start = i;
        let mut j = run(if signed { i + 1 } else { i });
        // A date: 4 digits, -, 2, -, 2.
        if j - start == 4 && b.get(j) == Some(&b'-') && run(j + 1) == j + 3 {
            let k = j + 3;
            if b.get(k) == Some(&b'-') && run(k + 1) == k + 3 {
                out.push((start..k + 3, text[start..k + 3].to_string()));
                i = k + 3;
                continue;
            }
        }
        // Thousands: 1,998,222 (a comma and exactly three digits, not more).
        while b.get(j) == Some(&b',') && run(j + 1) == j + 4 {
            j += 4;
        }
        while b.get(j) == Some(&b'.') && digit(j + 1) {
            j = run(j + 1);
        }
        if matches!(b.get(j), Some(b'e' | b'E'))
            && (digit(j + 1) || (matches!(b.get(j + 1), Some(b'-' | b'+')) && digit(j + 2)))
        {
            j = run(j + 2);
        }
        let unit_one = &text[start..j] == "1"
            && b.get(j) == Some(&b'/')
            && b.get(j + 1).is_some_and(u8::is_ascii_alphabetic);
        if !unit_one {
            out.push((start..j, text[start..j].to_string()));
        }
        i = j;
    }
    out
}

/// A marked region of a page: its name, its bytes with the markers, its content's bytes.
pub struct Marked {
    pub name: String,
    pub whole: Range<usize>,
    pub content: Range<usize>,
}

/// The marked regions of a page.
pub fn regions(text: &str) -> Vec<Marked> {
    let mut out = vec![];
    let mut from = 0;
    while let Some(i) = text[from..].find("<!-- ") {
        let s = from + i;
        let Some(close) = text[s..].find(" -->") else {
            break;
        };
        let inner = &text[s + 5..s + close];
        from = s + close + 4;
        if let Some(name) = inner.strip_suffix(" start") {
            let end = format!("<!-- {name} end -->");
            if let Some(e) = text[from..].find(&end) {
                out.push(Marked {
                    name: name.to_string(),
                    whole: s..from + e + end.len(),
                    content: from..from + e,
                });
                from += e + end.len();
            }
        }
    }
    out
}

/// Units a parameter's default is quoted in: the factor to SI and the parameter table's
/// unit.
const UNITS: &[(&str, f64, &str)] = &[
    ("GPa", 1e9, "Pa"),
    ("MPa", 1e6, "Pa"),
    ("bar", 1e5, "Pa"),
    ("Pa", 1.0, "Pa"),
    ("L/min", 1e-3 / 60.0, "m^3/s"),
    ("mL", 1e-6, "m^3"),
    ("L", 1e-3, "m^3"),
    ("mm/s", 1e-3, "m/s"),
    ("m/s", 1.0, "m/s"),
    ("mm", 1e-3, "m"),
    ("cm", 1e-2, "m"),
    ("m", 1.0, "m"),
    ("kg", 1.0, "kg"),
    ("kHz", 1e3, "Hz"),
    ("Hz", 1.0, "Hz"),
    ("ms", 1e-3, "s"),
    ("s", 1.0, "s"),
    ("K", 1.0, "K"),
    ("N s/m", 1.0, "N/(m/s)"),
    ("N", 1.0, "N"),
    ("1/m", 1.0, "1/m"),
];

/// The value in SI of `number` and the table's unit for it, when a unit follows it
/// (`92.3 bar`, `25/16 mm`).
fn with_unit(text: &str, number: &Range<usize>) -> Option<(f64, &'static str)> {
    let x: f64 = text[number.clone()].replace(',', "").parse().ok()?;
    let mut rest = &text[number.end..];
    // `25/16 mm`: the unit after the second number.
    if let Some(r) = rest.strip_prefix('/') {
        let n = r
            .bytes()
            .take_while(|c| c.is_ascii_digit() || *c == b'.')
            .count();
        if n > 0 {
            rest = &r[n..];
        }
    }
    let rest = rest.strip_prefix(' ').unwrap_or(rest);
    UNITS.iter().find_map(|(u, f, si)| {
        let after = rest.strip_prefix(u)?;
        let ends = after
            .bytes()
            .next()
            .is_none_or(|c| !c.is_ascii_alphanumeric() && c != b'^');
        ends.then_some((x * f, *si))
    })
}

/// Whether the words before `at` end with a reference word, after a list of numbers
/// (`eq. 6, 8, 13`, `Fig. 3, 4, 6`, `eq. 1-14`, `items 10-11`).
fn is_reference(text: &str, at: usize) -> bool {
    let mut before = text[..at].trim_end();
    loop {
        let t = before
            .trim_end_matches(|c: char| c.is_ascii_digit() || c == ',' || c == '-' || c == ' ')
            .trim_end();
        let t = t.strip_suffix(" and").unwrap_or(t);
        if t.len() == before.len() {
            break;
        }
        before = t;
    }
    ["eq.", "Fig.", "Figs.", "Table", "item", "items"]
        .iter()
        .any(|w| before.ends_with(w))
}

/// Names with a number in them (the number is part of the name).
const NAMES: &[&str] = &["ROS", "FMI", "Dormand-Prince", "variant", "Variant", "FMU"];

/// An ordered list's item number at the start of a line (`1. **In.**`).
fn line_start_list_number(text: &str, at: usize) -> bool {
    let line_start = text[..at].rfind('\n').map_or(0, |i| i + 1);
    let after = &text[at..];
    text[line_start..at].trim().is_empty()
        && after
            .trim_start_matches(|c: char| c.is_ascii_digit())
            .starts_with(". ")
}

/// 0, 1 or -1 in a definition: after `=`, `<`, `>` or `[`, before `]` or ` =`, or an
/// enumeration's value in parentheses right after its name in code (`` `X` (2) ``).
fn definition(text: &str, bytes: &Range<usize>, number: &str) -> bool {
    let before = text[..bytes.start].trim_end();
    let after = text[bytes.end..].trim_start();
    let enum_value = before.ends_with("` (") && after.starts_with(')');
    let small = matches!(number, "0" | "1" | "-1");
    enum_value
        || small
            && (before.ends_with(['=', '<', '>', '['])
                || after.starts_with(']')
                || after.starts_with("= "))
}

/// Names that a version follows.
const VERSIONED: &[&str] = &[
    "Python",
    "Debian",
    "`rustdds`",
    "rosbag2 version",
    "format",
    "scipy`",
];

/// Whether `before` ends with one of `names` and white space.
fn after_name(before: &str, names: &[&str]) -> bool {
    let t = before.trim_end();
    t.len() < before.len() && names.iter().any(|n| t.ends_with(n))
}

/// Whether the number `token` at byte `at` of `text` is part of a name, a version or a
/// reference (`ROS 2`, `0.12.1`, `eq. 9`) rather than a figure.
pub fn named(text: &str, at: usize, token: &str) -> bool {
    let before = &text[..at];
    token.matches('.').count() >= 2
        || after_name(before, VERSIONED)
        || is_reference(text, at)
        || after_name(before, NAMES)
}

/// Classifies each number of a page (`page` as the allow-list names it).
pub fn classify(
    page: &str,
    text: &str,
    defaults: &[(f64, &str)],
    allow: &[Phrase],
    used: &mut BTreeMap<usize, usize>,
) -> Vec<Number> {
    let regions: Vec<Range<usize>> = regions(text).into_iter().map(|m| m.whole).collect();
    let allowed = allowed_ranges(page, text, allow, used);
    let mut code = code_kinds(text);
    code.extend(inline_code(text).into_iter().map(|r| (r, Some(Kind::Code))));
    let mut out = vec![];
    for (bytes, number) in tokens(text) {
        let line = text[..bytes.start].matches('\n').count() + 1;
        let inside = |r: &Range<usize>| r.contains(&bytes.start);
        let before = &text[..bytes.start];
        let kind = if regions.iter().any(inside) {
            Some(Kind::Region)
        } else if let Some((_, Some(k))) = code.iter().find(|(r, _)| inside(r)) {
            Some(k.clone())
        } else if number.matches('.').count() >= 2 || after_name(before, VERSIONED) {
            Some(Kind::Version)
        } else if line_start_list_number(text, bytes.start) {
            Some(Kind::Reference)
        } else if definition(text, &bytes, &number) {
            Some(Kind::Definition)
        } else if number.len() == 10 && number.as_bytes()[4] == b'-' {
            Some(Kind::Date)
        } else if is_reference(text, bytes.start) {
            Some(Kind::Reference)
        } else if after_name(before, NAMES) {
            Some(Kind::Name)
        } else if with_unit(text, &bytes).is_some_and(|(x, unit)| {
            defaults
                .iter()
                .any(|(d, u)| *u == unit && (x - d).abs() <= 1e-9 * d.abs())
        }) {
            Some(Kind::Default)
        } else {
            allowed
                .iter()
                .find(|(r, _)| inside(r))
                .map(|(_, c)| Kind::Allowed(c.clone()))
        };
        out.push(Number {
            line,
            text: number,
            kind,
        });
    }
    out
}

/// The byte ranges of `page`'s allow-list phrases in `text` (white space normalised), with
/// their categories; counts each phrase's matches in `used` (by its index in `allow`).
fn allowed_ranges(
    page: &str,
    text: &str,
    allow: &[Phrase],
    used: &mut BTreeMap<usize, usize>,
) -> Vec<(Range<usize>, String)> {
    // The normalised text and, for each of its bytes, the byte of `text` it came from.
    let mut norm = String::new();
    let mut origin = vec![];
    let mut space = false;
    for (i, c) in text.char_indices() {
        if c.is_whitespace() {
            space = !norm.is_empty();
            continue;
        }
        if space {
            norm.push(' ');
            origin.push(i);
            space = false;
        }
        norm.push(c);
        origin.extend(std::iter::repeat_n(i, c.len_utf8()));
    }
    origin.push(text.len());
    let mut out = vec![];
    for (k, p) in allow.iter().enumerate().filter(|(_, p)| p.page == page) {
        for (s, m) in norm.match_indices(p.text.as_str()) {
            out.push((origin[s]..origin[s + m.len()], p.category.clone()));
            *used.entry(k).or_default() += 1;
        }
    }
    out
}

/// The byte ranges of inline code spans (`` `...` ``, possibly over a line break within
/// a paragraph), outside code blocks.
fn inline_code(text: &str) -> Vec<Range<usize>> {
    let mut out = vec![];
    let mut open: Option<usize> = None;
    let mut fence = false;
    let mut at = 0;
    for line in text.split_inclusive('\n') {
        let start = at;
        at += line.len();
        if line.trim_start().starts_with("```") {
            fence = !fence;
            open = None;
            continue;
        }
        if fence || line.trim().is_empty() {
            open = None;
            continue;
        }
        for (i, c) in line.char_indices() {
            if c == '`' {
                match open.take() {
                    Some(s) => out.push(s..start + i + 1),
                    None => open = Some(start + i),
                }
            }
        }
    }
    out
}

/// The code blocks' byte ranges and what their numbers are: program text, the checked
/// `# ->` comment of a `hopper_sim` line, or (`None`) a comment or an output block, whose
/// numbers are claims.
fn code_kinds(text: &str) -> Vec<(Range<usize>, Option<Kind>)> {
    let mut out = vec![];
    let mut fence: Option<String> = None;
    let mut at = 0;
    for line in text.split_inclusive('\n') {
        let range = at..at + line.len();
        at += line.len();
        let t = line.trim();
        if let Some(lang) = t.strip_prefix("```") {
            fence = match fence {
                Some(_) => None,
                None => Some(lang.to_string()),
            };
            continue;
        }
        let Some(lang) = &fence else {
            continue;
        };
        if !matches!(lang.as_str(), "bash" | "sh" | "python") {
            out.push((range, None));
            continue;
        }
        let comment = if t.starts_with('#') {
            Some(line.find('#').unwrap())
        } else {
            line.find(" #").map(|i| i + 1)
        };
        let Some(c) = comment else {
            out.push((range, Some(Kind::Code)));
            continue;
        };
        let program = &line[..c];
        let runs_sim = program.contains("hopper_sim ");
        let quoted = runs_sim && line[c + 1..].trim_start().starts_with("->");
        out.push((range.start..range.start + c, Some(Kind::Code)));
        out.push((
            range.start + c..range.end,
            quoted.then_some(Kind::QuotedOutput),
        ));
    }
    out
}
