//! The user docs (README.md and docs/*.md) say what the code does: the parameter table
//! is rendered from `config::markdown_table()`, and every table of results (and the
//! number lists in the prose) from `tests/golden.json`, the code's own numbers that
//! tests/golden.rs checks against the code. Each region sits between
//! `<!-- NAME start -->` and `<!-- NAME end -->` markers, in whichever page holds it (each
//! exactly once over all pages); a region that differs fails with both texts.
//!
//! Also: every `hopper_sim` command the docs show runs, and prints the numbers quoted
//! after its `# ->`; every relative link points to a file; no page carries work tracking.
//!
//! `UPDATE_README=1 cargo test --release --test readme` rewrites the marked regions that
//! differ (after `UPDATE_GOLDEN=1 cargo test --release --test golden` for new numbers).

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::Mutex;

use common::golden::{integer, optional, text, value as v};

/// A block region is whole lines (a table, a code block), compared exactly; an inline one
/// is part of a paragraph, compared with runs of white space (line breaks) as one space.
#[derive(Clone, Copy, PartialEq)]
enum Kind {
    Block,
    Inline,
}

struct Region {
    name: &'static str,
    kind: Kind,
    text: String,
}

const UPDATE_COMMAND: &str = "UPDATE_README=1 cargo test --release --test readme";

fn block(name: &'static str, text: String) -> Region {
    Region {
        name,
        kind: Kind::Block,
        text,
    }
}

fn inline(name: &'static str, text: String) -> Region {
    Region {
        name,
        kind: Kind::Inline,
        text,
    }
}

/// A float as Python's `repr` (and so `send_jump.py` and `ros2 topic echo`) prints it:
/// the shortest digits that read back, in exponent notation below 1e-4 and from 1e16.
fn py_repr(x: f64) -> String {
    let e = format!("{x:e}");
    let (mantissa, exponent) = e.split_once('e').unwrap();
    let exponent: i32 = exponent.parse().unwrap();
    if x != 0.0 && !(-4..16).contains(&exponent) {
        let sign = if exponent < 0 { '-' } else { '+' };
        format!("{mantissa}e{sign}{:02}", exponent.abs())
    } else if x.fract() == 0.0 {
        format!("{x:.1}")
    } else {
        format!("{x}")
    }
}

fn reason(key: &str) -> String {
    text(key).replace('_', " ")
}

/// `run_jump.sh`'s JumpResult of the default jump (an excerpt).
fn jump_result() -> String {
    let k = |q: &str| py_repr(v(&format!("node.jump_result.{q}")));
    format!(
        "```\njump_id: 1\nsuccess: True\nend_reason: {}\ntakeoff_velocity: {}\n\
         kinetic_energy: {}\nsupply_energy: {}\nenergy_residual: {}\n\
         work_amplification: {}\nseparation_time: {}\n...\nsample_count: {}\n```\n",
        text("node.jump_result.end_reason"),
        k("takeoff_velocity"),
        k("kinetic_energy"),
        k("supply_energy"),
        k("energy_residual"),
        k("work_amplification"),
        k("separation_time"),
        integer("node.jump_result.sample_count"),
    )
}

/// The paper's numbers against the code's.
fn paper_numbers() -> String {
    let n = |q: &str| v(&format!("paper.no_accumulator.{q}"));
    let a = |q: &str| v(&format!("paper.accumulator_40ml.{q}"));
    let (t_sep, t_empty) = (
        a("separation_time"),
        optional("paper.accumulator_40ml.accumulator_empty_time").unwrap_or(f64::NAN),
    );
    let when = if format!("{t_sep:.4}") == format!("{t_empty:.4}") {
        "when it empties".to_string()
    } else {
        format!("the accumulator empty at {t_empty:.4} s")
    };
    let rows = [
        "| case | quantity | paper | scipy reference (tests/reference) | hopper_actuator |".to_string(),
        "|---|---|---|---|---|".to_string(),
        format!(
            "| no accumulator | takeoff velocity | 0.887 m/s | 0.88681 m/s | {:.4} m/s ({} at {:.4} s) |",
            n("takeoff_velocity"),
            reason("paper.no_accumulator.end_reason"),
            n("separation_time")
        ),
        format!(
            "| no accumulator | kinetic energy | 78.7 J | 78.643 J | {:.2} J |",
            n("kinetic_energy")
        ),
        format!(
            "| 40 mL at 92.3 bar | takeoff velocity | 1.144 m/s (co-simulation) | 1.15177 m/s | {:.4} m/s |",
            a("takeoff_velocity")
        ),
        format!(
            "| 40 mL at 92.3 bar | kinetic energy | 130.9 J (co-simulation) | 132.658 J | {:.2} J |",
            a("kinetic_energy")
        ),
        format!(
            "| 40 mL at 92.3 bar | work amplification | 1.66 | 1.68685 | {:.4} |",
            a("work_amplification")
        ),
        format!(
            "| 40 mL | optimal precharge | 92.3 bar | 92.392 bar | {:.2} bar |",
            v("optimize.volume_40ml.optimal_precharge") / 1e5
        ),
        format!(
            "| 40 mL at 92.3 bar | separation | after the accumulator empties, ~0.084 s (co-sim) | when it empties, 0.07327 s, x = 52.67 mm | {when}, {t_sep:.4} s, x = {:.1} mm |",
            a("separation_position") * 1e3
        ),
    ];
    rows.join("\n") + "\n"
}

/// Fig. 3's optimal precharges and amplifications.
fn fig3_optimiser() -> String {
    let volumes = [10, 20, 40, 80];
    let list = |f: &dyn Fn(f64) -> String, q: &str| {
        volumes
            .iter()
            .map(|ml| f(v(&format!("optimize.volume_{ml}ml.{q}"))))
            .collect::<Vec<_>>()
            .join(" / ")
    };
    format!(
        "optimal precharge {} bar and amplification {} for {} mL",
        list(&|p| format!("{:.1}", p / 1e5), "optimal_precharge"),
        list(&|a| format!("{a:.3}"), "work_amplification"),
        volumes.map(|ml| ml.to_string()).join(" / ")
    )
}

/// What a 1.0 m/s target costs against the full push.
fn target_supply_energy() -> String {
    format!(
        "1.0 m/s costs {:.1} J of supply energy against {:.1} J for the full push",
        v("target.velocity_1ms.supply_energy"),
        v("paper.accumulator_40ml.supply_energy")
    )
}

/// The maximum a refused target quotes.
fn reachable_maximum() -> String {
    format!(
        "{:.4} m/s with the defaults, {:.4} m/s with `--no-accumulator`",
        v("target.reachable_maximum.accumulator_40ml"),
        v("target.reachable_maximum.no_accumulator")
    )
}

fn hop(fidelity: &str, n: u64, q: &str) -> f64 {
    v(&format!("hops.{fidelity}.max_effort.hop{n}.{q}"))
}

fn hop_numbers(fidelity: &str) -> u64 {
    integer(&format!("hops.{fidelity}.max_effort.hop_count"))
}

/// Five max-effort hops at paper fidelity.
fn five_hops() -> String {
    let mut out = String::from(
        "| hop | takeoff velocity | ended by | apex | supply energy | landing peak force | energy back into the accumulator |\n\
         |---|---|---|---|---|---|---|\n",
    );
    for n in 1..=hop_numbers("paper") {
        let h = |q| hop("paper", n, q);
        out += &format!(
            "| {n} | {:.4} m/s | {} | {:.1} mm | {:.1} J | {:.0} N | {:.1} J |\n",
            h("takeoff_velocity"),
            reason(&format!("hops.paper.max_effort.hop{n}.takeoff_reason")),
            h("apex_height") * 1e3,
            h("supply_energy"),
            h("peak_landing_force"),
            h("landing_energy_recovered")
        );
    }
    out
}

/// Five max-effort hops at the three fidelities.
fn five_hops_at_three_fidelities() -> String {
    let fidelities = ["paper", "compressible", "all_effects"];
    let mut out = String::from(
        "| hop | paper fidelity: apex, supply | compressible 1.4 GPa: apex, supply | all effects: apex, supply |\n\
         |---|---|---|---|\n",
    );
    let count = hop_numbers("paper");
    for f in fidelities {
        assert_eq!(hop_numbers(f), count, "{f}: hop count");
    }
    for n in 1..=count {
        out += &format!("| {n} |");
        for f in fidelities {
            out += &format!(
                " {:.1} mm, {:.1} J |",
                hop(f, n, "apex_height") * 1e3,
                hop(f, n, "supply_energy")
            );
        }
        out += "\n";
    }
    out
}

/// The fidelity table: each effect on the 40 mL / 92.3 bar jump (rtol 1e-8).
fn fidelity_table() -> String {
    let rows = [
        ("paper", "paper model (incompressible)"),
        (
            "compressible",
            "compressible 1.4 GPa, dead volumes A 2 mL + line 1 mL, B 2 mL",
        ),
        (
            "dead_volumes_10ml",
            "compressible, dead volumes 10 mL, line 5 mL",
        ),
        ("air", "+ 0.5 % entrained air"),
        ("spool_150hz", "+ spool 150 Hz, zeta 0.7"),
        ("spool_100hz", "+ spool 100 Hz"),
        ("spool_200hz", "+ spool 200 Hz"),
        ("throttle", "+ inlet throttle 30 L/min at 5 bar"),
        ("leakage", "+ leakage 1e-13 m^3/(s Pa)"),
        (
            "all_effects",
            "all effects (air 0.5 %, spool 150 Hz, throttle, leakage)",
        ),
    ];
    let mut out = String::from(
        "| model | takeoff velocity | kinetic energy | separation | accumulator empty |\n\
         |---|---|---|---|---|\n",
    );
    for (key, label) in rows {
        let k = format!("fidelity_table.accumulator_40ml.{key}");
        let empty = optional(&format!("{k}.accumulator_empty_time"))
            .map_or("-".to_string(), |t| format!("{t:.5} s"));
        out += &format!(
            "| {label} | {:.4} m/s | {:.2} J | {:.5} s | {empty} |\n",
            v(&format!("{k}.takeoff_velocity")),
            v(&format!("{k}.kinetic_energy")),
            v(&format!("{k}.separation_time")),
        );
    }
    out + "| paper's co-simulation | 1.144 m/s | 130.9 J | ~0.084 s | ~0.084 s |\n"
}

/// The components table: gas heat exchange and seal friction on the compressible 40 mL
/// jump, and the compressible jump without either.
fn components_table() -> String {
    let k = |case: &str, q: &str| v(&format!("components.accumulator_40ml.{case}.{q}"));
    let base = "compressible";
    let mut out = format!(
        "On the default 40 mL / 92.3 bar jump (compressible oil at its defaults, rtol 1e-8;\n\
         amplification against the same model without accumulator, {:.4} without either effect,\n\
         takeoff {:.5} m/s, {:.3} J):\n\n\
         | case | takeoff (m/s) | kinetic (J) | amplification | booked (J) |\n\
         |---|---|---|---|---|\n",
        k(base, "work_amplification"),
        k(base, "takeoff_velocity"),
        k(base, "kinetic_energy"),
    );
    let row = |case: &str, label: String, booked: String| {
        format!(
            "| {label} | {:.5} | {:.3} | {:.4} | {booked} |\n",
            k(case, "takeoff_velocity"),
            k(case, "kinetic_energy"),
            k(case, "work_amplification"),
        )
    };
    for tau in [0.5, 2.0, 10.0] {
        let case = format!("heat_tau_{tau}s");
        out += &row(
            &case,
            format!("heat, tau = {tau} s"),
            format!(
                "{:.2} heat (gas {}{:.2})",
                k(&case, "gas_heat"),
                if tau == 0.5 { "ends at " } else { "" },
                k(&case, "gas_stored")
            ),
        );
    }
    for (fc, fst) in [(50.0, 0.0), (50.0, 25.0), (200.0, 0.0), (200.0, 100.0)] {
        let case = format!("seal_{fc}n_{fst}n");
        let label = if fst == 0.0 {
            format!("seal, F_c = {fc} N")
        } else {
            format!("seal, F_c = {fc} N + F_st = {fst} N")
        };
        out += &row(
            &case,
            label,
            format!("{:.2} seal", k(&case, "seal_friction")),
        );
    }
    out
}

fn golden_regions() -> Vec<Region> {
    vec![
        block("jump result", jump_result()),
        block("paper numbers", paper_numbers()),
        inline("fig3 optimiser", fig3_optimiser()),
        inline("target supply energy", target_supply_energy()),
        inline("reachable maximum", reachable_maximum()),
        block("five hops", five_hops()),
        block(
            "five hops at three fidelities",
            five_hops_at_three_fidelities(),
        ),
        block("fidelity table", fidelity_table()),
        block("components table", components_table()),
    ]
}

/// The user docs: README.md, then docs/*.md by name (not drafts, whose names start with
/// `_`: they are not linked and not for users yet).
fn doc_paths() -> Vec<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut pages: Vec<PathBuf> = std::fs::read_dir(root.join("docs"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| {
            p.extension().is_some_and(|x| x == "md")
                && !p.file_name().unwrap().to_string_lossy().starts_with('_')
        })
        .collect();
    pages.sort();
    let mut all = vec![root.join("README.md")];
    all.extend(pages);
    all
}

/// A path relative to the repository, for messages.
fn shown(path: &Path) -> String {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    path.strip_prefix(root)
        .unwrap_or(path)
        .display()
        .to_string()
}

/// Which of `docs` (path, text) holds region `r`, and the byte range of its content there:
/// its start marker must be in exactly one page, once, with its end marker after it.
fn locate(
    docs: &[(PathBuf, String)],
    r: &Region,
) -> Result<(usize, std::ops::Range<usize>), String> {
    let newline = if r.kind == Kind::Block { "\n" } else { "" };
    let start = format!("<!-- {} start -->{newline}", r.name);
    let end = format!("<!-- {} end -->", r.name);
    let holders: Vec<(usize, usize)> = docs
        .iter()
        .enumerate()
        .map(|(i, (_, text))| (i, text.match_indices(start.as_str()).count()))
        .filter(|&(_, n)| n > 0)
        .collect();
    let i = match holders.as_slice() {
        [(i, 1)] => *i,
        [] => return Err(format!("no page has the marker `{}`", start.trim())),
        _ => {
            let list: Vec<String> = holders
                .iter()
                .map(|&(i, n)| format!("{} ({n}x)", shown(&docs[i].0)))
                .collect();
            return Err(format!(
                "the marker `{}` must be in one page, once: {}",
                start.trim(),
                list.join(", ")
            ));
        }
    };
    let (path, text) = (&docs[i].0, &docs[i].1);
    for (j, (other, t)) in docs.iter().enumerate() {
        let n = t.match_indices(end.as_str()).count();
        if (j == i && n != 1) || (j != i && n != 0) {
            return Err(format!("{} has {n} markers `{end}`", shown(other)));
        }
    }
    let (s, e) = (
        text.find(start.as_str()).unwrap() + start.len(),
        text.find(end.as_str()).unwrap(),
    );
    if e < s {
        return Err(format!(
            "{}: `{end}` before `{}`",
            shown(path),
            start.trim()
        ));
    }
    Ok((i, s..e))
}

fn same(kind: Kind, readme: &str, rendered: &str) -> bool {
    match kind {
        Kind::Block => readme == rendered,
        Kind::Inline => {
            let words = |s: &str| s.split_whitespace().collect::<Vec<_>>().join(" ");
            words(readme) == words(rendered)
        }
    }
}

/// `new`'s words with `old`'s line breaks where both have as many words (a changed number
/// keeps the paragraph's wrapping), else `new` as it is.
fn keep_line_breaks(old: &str, new: &str) -> String {
    let words: Vec<&str> = new.split_whitespace().collect();
    if old.split_whitespace().count() != words.len() {
        return new.to_string();
    }
    let mut out = String::new();
    let mut rest = old;
    for w in words {
        let start = rest.len() - rest.trim_start().len();
        out += &rest[..start];
        out += w;
        rest = rest.trim_start();
        rest = &rest[rest.find(char::is_whitespace).unwrap_or(rest.len())..];
    }
    out + rest
}

/// Checks the regions against the page that holds each, or with UPDATE_README set
/// rewrites those that differ.
fn check(regions: &[Region]) {
    // The tests of this file run in parallel; one at a time reads and rewrites the pages.
    static README: Mutex<()> = Mutex::new(());
    let _guard = README.lock().unwrap_or_else(|e| e.into_inner());
    let mut docs: Vec<(PathBuf, String)> = doc_paths()
        .into_iter()
        .map(|p| {
            let text = std::fs::read_to_string(&p).unwrap();
            (p, text)
        })
        .collect();
    let update = std::env::var_os("UPDATE_README").is_some();
    let mut stale = vec![];
    let mut changed = vec![false; docs.len()];
    for r in regions {
        let (i, range) = locate(&docs, r).unwrap_or_else(|e| panic!("{e}"));
        let now = docs[i].1[range.clone()].to_string();
        if same(r.kind, &now, &r.text) {
            continue;
        }
        if update {
            let text = match r.kind {
                Kind::Block => r.text.clone(),
                Kind::Inline => keep_line_breaks(&now, &r.text),
            };
            docs[i].1.replace_range(range, &text);
            changed[i] = true;
            eprintln!("{}: rewrote `{}`", shown(&docs[i].0), r.name);
        } else {
            stale.push(format!(
                "`{}` in {}:\n{now}\n-- should be --\n{}",
                r.name,
                shown(&docs[i].0),
                r.text
            ));
        }
    }
    for (i, (path, text)) in docs.iter().enumerate() {
        if changed[i] {
            std::fs::write(path, text).unwrap();
        }
    }
    assert!(
        stale.is_empty(),
        "{} doc region(s) differ from the code's numbers (tests/golden.json, \
         config::markdown_table()):\n\n{}\n\nRewrite them with `{UPDATE_COMMAND}` (after \
         `UPDATE_GOLDEN=1 cargo test --release --test golden` if the numbers changed).",
        stale.len(),
        stale.join("\n\n")
    );
}

#[test]
fn readme_lists_every_parameter_as_the_code_has_it() {
    check(&[block(
        "parameter table",
        hopper_actuator::params::table::markdown_table(),
    )]);
}

#[test]
fn readme_tables_are_the_golden_numbers() {
    check(&golden_regions());
}

#[test]
fn rewrites_keep_the_wrapping() {
    assert_eq!(
        keep_line_breaks("1.0 m/s\ncosts 372.4 J", "1.0 m/s costs 372.3 J"),
        "1.0 m/s\ncosts 372.3 J"
    );
    assert_eq!(keep_line_breaks(" a\nb ", "a c"), " a\nc ");
    assert_eq!(keep_line_breaks("a b", "a b c"), "a b c");
}

#[test]
fn python_repr() {
    assert_eq!(py_repr(1.1517738120095256), "1.1517738120095256");
    assert_eq!(py_repr(6.930974905117182e-8), "6.930974905117182e-08");
    assert_eq!(py_repr(74.0), "74.0");
    assert_eq!(py_repr(0.0001), "0.0001");
    assert_eq!(py_repr(1e16), "1e+16");
    assert_eq!(py_repr(0.0), "0.0");
}

/// The targets of a page's Markdown links and images, `[text](target)`, outside code.
fn link_targets(text: &str) -> Vec<String> {
    let mut out = vec![];
    let mut in_fence = false;
    for line in text.lines() {
        if line.trim_start().starts_with("```") {
            in_fence = !in_fence;
            continue;
        }
        if in_fence {
            continue;
        }
        // Inline code spans are not links.
        let plain: String = line
            .split('`')
            .enumerate()
            .filter(|(i, _)| i % 2 == 0)
            .map(|(_, s)| s)
            .collect::<Vec<_>>()
            .join(" ");
        let mut rest = plain.as_str();
        while let Some(i) = rest.find("](") {
            let after = &rest[i + 2..];
            let Some(j) = after.find(')') else { break };
            out.push(after[..j].trim().to_string());
            rest = &after[j..];
        }
    }
    out
}

#[test]
fn every_relative_link_points_to_a_file() {
    let mut broken = vec![];
    let mut checked = 0;
    for page in doc_paths() {
        let text = std::fs::read_to_string(&page).unwrap();
        for target in link_targets(&text) {
            if target.contains("://") || target.starts_with('#') || target.starts_with("mailto:") {
                continue;
            }
            let file = target.split('#').next().unwrap();
            let path = page.parent().unwrap().join(file);
            let normal: PathBuf = path.components().fold(PathBuf::new(), |mut p, c| {
                match c {
                    std::path::Component::ParentDir => {
                        p.pop();
                    }
                    std::path::Component::CurDir => {}
                    c => p.push(c),
                }
                p
            });
            checked += 1;
            let relative = shown(&normal);
            if !normal.exists() {
                broken.push(format!("{}: ({target}) -> {relative}", shown(&page)));
            }
        }
    }
    assert!(
        checked > 20,
        "only {checked} links found: is the link parser broken?"
    );
    assert!(
        broken.is_empty(),
        "links to no file:\n{}",
        broken.join("\n")
    );
}

/// Words of work tracking, which user docs never carry: issue numbers and work stops.
fn work_tracking(line: &str) -> bool {
    let lower = line.to_lowercase();
    let issue_number = lower.match_indices("issue ").any(|(i, m)| {
        lower[i + m.len()..]
            .trim_start_matches('#')
            .starts_with(|c: char| c.is_ascii_digit())
    });
    issue_number || lower.contains("this stop") || lower.contains("last stop")
}

#[test]
fn user_docs_carry_no_work_tracking() {
    assert!(work_tracking("as issue 10 asked") && work_tracking("Issue #26"));
    assert!(work_tracking("measured at This stop") && work_tracking("the last stop's main"));
    assert!(!work_tracking(
        "`~/stop` ends the run; the top stop; an issue with 3 cases"
    ));
    let mut found = vec![];
    for page in doc_paths() {
        let text = std::fs::read_to_string(&page).unwrap();
        for (n, line) in text.lines().enumerate() {
            if work_tracking(line) {
                found.push(format!("{}:{}: {line}", shown(&page), n + 1));
            }
        }
    }
    assert!(
        found.is_empty(),
        "user docs name issues or work stops (history goes to CHANGELOG.md):\n{}",
        found.join("\n")
    );
}

/// A `hopper_sim` command line of a page's ```bash block: its arguments and what its
/// `# ->` comment quotes (empty when it has none).
struct SimLine {
    page: String,
    line: String,
    args: Vec<String>,
    expected: String,
}

/// Arguments that name a bag the node recorded (`BAG_DIR`, `bags/run1`): the test
/// records one there first, as the node would.
fn names_a_recorded_bag(arg: &str) -> bool {
    arg == "BAG_DIR" || arg.starts_with("bags/")
}

fn sim_lines() -> Vec<SimLine> {
    let mut out = vec![];
    for page in doc_paths() {
        let text = std::fs::read_to_string(&page).unwrap();
        let mut in_bash = false;
        for line in text.lines() {
            let t = line.trim();
            if t.starts_with("```") {
                in_bash = !in_bash && (t == "```bash" || t == "```sh");
                continue;
            }
            if !in_bash {
                continue;
            }
            let (command, comment) = match t.find(" #") {
                Some(i) => (&t[..i], t[i + 2..].trim()),
                None => (t, ""),
            };
            let words: Vec<&str> = command.split_whitespace().collect();
            let args = match words.as_slice() {
                ["target/release/hopper_sim", rest @ ..] | ["hopper_sim", rest @ ..] => rest,
                ["cargo", "run", "--release", "--bin", "hopper_sim", "--", rest @ ..] => rest,
                _ => continue,
            };
            assert!(
                !command.contains(['"', '\'', '$', '|', '>', '<', ';', '&']),
                "{}: `{t}`: keep hopper_sim lines free of shell syntax, the test runs them as words",
                shown(&page)
            );
            out.push(SimLine {
                page: shown(&page),
                line: t.to_string(),
                args: args.iter().map(|s| s.to_string()).collect(),
                expected: comment.strip_prefix("->").map_or("", str::trim).to_string(),
            });
        }
    }
    out
}

/// The numbers of a text, as written (`92.39`, `-1.23e-7`, `1.1518`).
fn numbers(text: &str) -> Vec<String> {
    let mut out = vec![];
    let chars: Vec<char> = text.chars().collect();
    let mut i = 0;
    while i < chars.len() {
        let starts = chars[i].is_ascii_digit()
            || (chars[i] == '-' && chars.get(i + 1).is_some_and(|c| c.is_ascii_digit()));
        let inside_word = i > 0 && (chars[i - 1].is_alphanumeric() || chars[i - 1] == '.');
        if starts && !inside_word {
            let mut j = i + 1;
            while j < chars.len()
                && (chars[j].is_ascii_digit()
                    || (chars[j] == '.' && chars.get(j + 1).is_some_and(|c| c.is_ascii_digit()))
                    || ((chars[j] == 'e' || chars[j] == 'E')
                        && chars
                            .get(j + 1)
                            .is_some_and(|c| c.is_ascii_digit() || *c == '-' || *c == '+')))
            {
                if chars[j] == 'e' || chars[j] == 'E' {
                    j += 1; // the exponent's sign or first digit
                }
                j += 1;
            }
            out.push(chars[i..j].iter().collect());
            i = j;
        } else {
            i += 1;
        }
    }
    out
}

#[test]
fn numbers_are_read_as_written() {
    assert_eq!(
        numbers("-> 92.39 bar, 132.66 J (1.1518 m/s); residual -1.23e-7 J, 10mL x2"),
        ["92.39", "132.66", "1.1518", "-1.23e-7", "10"]
    );
}

#[test]
fn every_hopper_sim_command_in_the_docs_runs_and_prints_what_it_quotes() {
    let lines = sim_lines();
    assert!(
        lines.len() >= 10,
        "only {} hopper_sim lines found",
        lines.len()
    );
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    // A scratch directory as the user's working directory (the commands write trace.csv,
    // figures/, ...), with the repository's parameter files where the commands name them.
    let dir = std::env::temp_dir().join(format!("hopper_readme_commands_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    std::os::unix::fs::symlink(root.join("params"), dir.join("params")).unwrap();
    let mut failures = vec![];
    let mut ran = 0;
    for l in &lines {
        for bag in l.args.iter().filter(|a| names_a_recorded_bag(a)) {
            if !dir.join(bag).exists() {
                std::fs::create_dir_all(dir.join(bag).parent().unwrap()).unwrap();
                common::bag::write_bag(&dir.join(bag));
            }
        }
        let out = Command::new(env!("CARGO_BIN_EXE_hopper_sim"))
            .args(&l.args)
            .current_dir(&dir)
            .output()
            .unwrap();
        ran += 1;
        let (stdout, stderr) = (
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr),
        );
        let refused = l.expected.starts_with("refused");
        if out.status.success() == refused {
            failures.push(format!(
                "{}: `{}` exited {} (expected {}):\n{stdout}{stderr}",
                l.page,
                l.line,
                out.status,
                if refused { "non-zero" } else { "0" }
            ));
            continue;
        }
        let printed = numbers(if refused { &stderr } else { &stdout });
        let missing: Vec<String> = numbers(&l.expected)
            .into_iter()
            .filter(|n| !printed.contains(n))
            .collect();
        if !missing.is_empty() {
            failures.push(format!(
                "{}: `{}` does not print {missing:?}:\n{stdout}{stderr}",
                l.page, l.line
            ));
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    assert!(ran >= 10, "ran only {ran} hopper_sim lines");
    assert!(failures.is_empty(), "{}", failures.join("\n\n"));
}
