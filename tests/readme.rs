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
        inline("fig4 fraction", fig4_fraction()),
        inline("energy balance", energy_balance()),
        inline("separation flow", separation_flow()),
        inline("stiff oil steps", stiff_oil_steps()),
        inline("fidelity energy balance", fidelity_energy_balance()),
        inline("fidelity table rtol", fidelity_table_rtol()),
        inline("fidelity discussion", fidelity_discussion()),
        inline("components discussion", components_discussion()),
        inline("paper jump numerics", paper_jump_numerics()),
        inline("reference agreement", reference_agreement()),
        inline("golden count physics", golden_count()),
        inline(
            "golden rtol",
            format!("{:e} relative", common::golden::RTOL),
        ),
        inline("target accuracy", target_accuracy()),
        inline("refused target", refused_target()),
        inline("energetic bounce", energetic_bounce()),
        inline("target drift", target_drift()),
        inline("hops at fidelity discussion", hops_at_fidelity_discussion()),
        inline("readme paper jump", readme_paper_jump()),
        block("fmpy example readme", fmpy_example()),
        block("fmpy example fmu", fmpy_example()),
        inline("jump burst", jump_burst()),
        inline("stop peak", stop_peak()),
        inline("standing opening", standing_opening()),
        inline("rest rule flight", rest_rule_flight()),
        inline("rest rule pulse", rest_rule_pulse()),
        inline("bag index", bag_index()),
        inline("fig6 values", fig6_values()),
        inline("recorded hop pressures", recorded_hop_pressures()),
        inline("burst samples", burst_samples()),
        inline("held position", held_position()),
        inline("stall force", stall_force()),
        inline("fmu parameter count", fmu_parameter_count()),
        inline("fmu coupling reference", fmu_coupling_reference()),
        inline("fmu figure separation", fmu_figure_separation()),
        inline("golden count development", golden_count()),
        inline(
            "golden rtol development",
            format!("{:e} relative", common::golden::RTOL),
        ),
        inline("golden near rtol", format!("{:e}", common::golden::PIN)),
        inline("paper jump steps", paper_jump_steps()),
        inline(
            "all effects at the default stiff_rtol",
            all_effects_at_default_stiff_rtol(),
        ),
        inline(
            "fmu stiff rtol",
            format!(
                "{:e}",
                hopper_actuator::sim::options::SimOptions::default().stiff_rtol
            ),
        ),
    ]
}

/// How many values tests/golden.json holds.
fn golden_count() -> String {
    format!("{} values", common::golden::all().len())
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
/// keeps the paragraph's wrapping), else `None`.
fn keep_line_breaks(old: &str, new: &str) -> Option<String> {
    let words: Vec<&str> = new.split_whitespace().collect();
    if old.split_whitespace().count() != words.len() {
        return None;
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
    Some(out + rest)
}

/// `text`'s words in lines of at most `width` characters, the first starting at `column`.
fn wrap_from(column: usize, text: &str, width: usize) -> String {
    let mut out = String::new();
    let mut at = column;
    for (i, w) in text.split_whitespace().enumerate() {
        if i > 0 {
            if at + 1 + w.len() > width {
                out.push('\n');
                at = 0;
            } else {
                out.push(' ');
                at += 1;
            }
        }
        out += w;
        at += w.len();
    }
    out
}

/// The tests of this file run in parallel; one at a time reads and rewrites the pages.
static PAGES: Mutex<()> = Mutex::new(());

/// Checks the regions against the page that holds each, or with UPDATE_README set
/// rewrites those that differ.
fn check(regions: &[Region]) {
    let _guard = PAGES.lock().unwrap_or_else(|e| e.into_inner());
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
                Kind::Inline => {
                    let line = docs[i].1[..range.start].rsplit('\n').next().unwrap_or("");
                    // Continuation lines keep the paragraph's indent (a list item's too).
                    let lead = line.len() - line.trim_start().len();
                    let item = if line.trim_start().starts_with("- ") {
                        2
                    } else {
                        0
                    };
                    keep_line_breaks(&now, &r.text).unwrap_or_else(|| {
                        wrap_from(line.len(), &r.text, 90)
                            .replace('\n', &format!("\n{}", " ".repeat(lead + item)))
                    })
                }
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
        keep_line_breaks("1.0 m/s\ncosts 372.4 J", "1.0 m/s costs 372.3 J").unwrap(),
        "1.0 m/s\ncosts 372.3 J"
    );
    assert_eq!(keep_line_breaks(" a\nb ", "a c").unwrap(), " a\nc ");
    assert_eq!(keep_line_breaks("a b", "a b c"), None);
    assert_eq!(wrap_from(6, "aa bb cc", 11), "aa bb\ncc");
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

#[path = "common/doc_numbers.rs"]
mod doc_numbers;

/// The parameter table's non-trivial defaults (not 0 or 1), SI, with their units.
fn parameter_defaults() -> Vec<(f64, &'static str)> {
    use hopper_actuator::params::table::{ParamValue, Settings, PARAMETERS};
    let s = Settings::default();
    PARAMETERS
        .iter()
        .filter_map(|p| match p.get(&s) {
            ParamValue::Double(d) if d != 0.0 && d != 1.0 => Some((d, p.unit)),
            _ => None,
        })
        .collect()
}

#[test]
fn every_number_in_the_docs_is_checked() {
    let allow = doc_numbers::parse_allow_list(include_str!("common/doc_numbers.allow")).unwrap();
    let defaults = parameter_defaults();
    let mut used = std::collections::BTreeMap::new();
    let mut unchecked = vec![];
    let mut counts = std::collections::BTreeMap::<String, usize>::new();
    for page in doc_paths() {
        let text = std::fs::read_to_string(&page).unwrap();
        let name = shown(&page);
        for n in doc_numbers::classify(&name, &text, &defaults, &allow, &mut used) {
            let kind = n
                .kind
                .as_ref()
                .map_or("unchecked".to_string(), |k| match k {
                    doc_numbers::Kind::Allowed(c) => format!("allowed: {c}"),
                    k => format!("{k:?}"),
                });
            *counts.entry(kind).or_default() += 1;
            if n.kind.is_none() {
                let line = text.lines().nth(n.line - 1).unwrap_or("");
                unchecked.push(format!(
                    "{name}:{}: {}    | {}",
                    n.line,
                    n.text,
                    line.trim()
                ));
            }
        }
    }
    eprintln!("numbers in the user docs, by kind: {counts:#?}");
    let stale: Vec<String> = allow
        .iter()
        .enumerate()
        .filter(|(k, _)| !used.contains_key(k))
        .map(|(_, p)| format!("{}: {}", p.page, p.text))
        .collect();
    assert!(
        stale.is_empty(),
        "allow-list phrases that match nothing (tests/common/doc_numbers.allow):\n{}",
        stale.join("\n")
    );
    assert!(
        unchecked.is_empty(),
        "{} number(s) in the user docs that nothing checks: generate them in a marked \
         region (tests/readme.rs), or, if one is not a result, add its phrase to \
         tests/common/doc_numbers.allow under its category:\n{}",
        unchecked.len(),
        unchecked.join("\n")
    );
}

#[path = "common/mutants.rs"]
mod mutants;

fn mutation_summary() -> mutants::Summary {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/mutants/summary.json");
    mutants::read(&std::fs::read_to_string(path).unwrap()).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn the_mutation_score_is_the_summary_of_the_runs() {
    let s = mutation_summary();
    check(&[
        block("mutation score", mutants::render(&s)),
        inline("mutation run time", format!("it takes {}", s.duration)),
    ]);
}

#[test]
fn a_mutation_summary_that_does_not_add_up_is_refused() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/mutants/summary.json");
    let good = std::fs::read_to_string(path).unwrap();
    assert!(mutants::read(&good).is_ok());
    for (from, to) in [
        ("\"caught\": 219", "\"caught\": 218"),
        ("\"missed\": 21", "\"missed\": 20"),
        ("\"unviable\": 3,", "\"unviable\": 4,"),
        ("\"timeout\": 6", "\"timeout\": 300"),
        ("\"count\": 11", "\"count\": 10"),
        ("\"caught_or_unviable\": 207", "\"caught_or_unviable\": 206"),
    ] {
        assert!(good.contains(from), "{from}");
        let bad = good.replacen(from, to, 1);
        assert!(mutants::read(&bad).is_err(), "{from} -> {to} accepted");
    }
}

#[path = "common/measured.rs"]
mod measured;

#[test]
fn measured_figures_are_their_records() {
    quoted_figures_are_their_records();
    // The regions computed from records: every entry of a `_` part is read by one.
    READ.with(|s| s.borrow_mut().clear());
    check(&measured_rendered_regions());
    let read = READ.with(|s| s.borrow().clone());
    let unread: Vec<String> = records()
        .iter()
        .flat_map(|(r, rec)| {
            rec.regions
                .iter()
                .filter(|(p, _)| p.starts_with('_'))
                .flat_map(move |(p, figures)| {
                    figures
                        .iter()
                        .map(move |(n, _)| (r.clone(), p.clone(), n.clone()))
                })
        })
        .filter(|k| !read.contains(k))
        .map(|(r, p, n)| format!("tests/measured/{r}.json, `{p}`: `{n}`"))
        .collect();
    assert!(
        unread.is_empty(),
        "figures no region shows:\n{}",
        unread.join("\n")
    );
}

/// The `measured <record> <part>` regions: their numbers are their record's, in order.
fn quoted_figures_are_their_records() {
    let _guard = PAGES.lock().unwrap_or_else(|e| e.into_inner());
    let records = records();
    let update = std::env::var_os("UPDATE_README").is_some();
    let mut used = std::collections::BTreeMap::<(String, String), Vec<String>>::new();
    let mut problems = vec![];
    for page in doc_paths() {
        let mut text = std::fs::read_to_string(&page).unwrap();
        let mut rewrites = vec![];
        for m in doc_numbers::regions(&text) {
            let Some((record, part)) = measured::region_of(&m.name) else {
                continue;
            };
            let at = format!("{}: `{}`", shown(&page), m.name);
            used.entry((record.to_string(), part.to_string()))
                .or_default()
                .push(shown(&page));
            let Some(figures) = records.get(record).and_then(|r| r.regions.get(part)) else {
                problems.push(format!(
                    "{at}: no part `{part}` in tests/measured/{record}.json"
                ));
                continue;
            };
            match measured::compare(&text[m.content.clone()], figures) {
                Ok(None) => {}
                Ok(Some(new)) if update => rewrites.push((m.content.clone(), new)),
                Ok(Some(new)) => problems.push(format!(
                    "{at} differs from tests/measured/{record}.json:\n{}\n-- should be --\n{new}",
                    &text[m.content.clone()]
                )),
                Err(e) => problems.push(format!("{at}, tests/measured/{record}.json: {e}")),
            }
        }
        if !rewrites.is_empty() {
            for (range, new) in rewrites.into_iter().rev() {
                text.replace_range(range, &new);
            }
            std::fs::write(&page, text).unwrap();
            eprintln!("{}: rewrote measured figures", shown(&page));
        }
    }
    for (name, r) in records {
        for part in r.regions.keys().filter(|p| !p.starts_with('_')) {
            match used.get(&(name.clone(), part.clone())).map(Vec::len) {
                Some(1) => {}
                n => problems.push(format!(
                    "tests/measured/{name}.json: part `{part}` is quoted by {} regions, not 1",
                    n.unwrap_or(0)
                )),
            }
        }
    }
    assert!(
        problems.is_empty(),
        "measured figures in the docs against tests/measured/ ({UPDATE_COMMAND} rewrites \
         changed values):\n\n{}",
        problems.join("\n\n")
    );
}

/// The records of tests/measured/, read once.
fn records() -> &'static std::collections::BTreeMap<String, measured::Record> {
    static RECORDS: std::sync::OnceLock<std::collections::BTreeMap<String, measured::Record>> =
        std::sync::OnceLock::new();
    RECORDS.get_or_init(|| {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/measured");
        measured::load(&dir).unwrap_or_else(|e| panic!("{e}"))
    })
}

thread_local! {
    /// The record entries a rendered region read, (record, part, name).
    static READ: std::cell::RefCell<std::collections::BTreeSet<(String, String, String)>> =
        Default::default();
}

/// A measured figure, as its record writes it (`record/part/name`).
fn m_text(path: &str) -> &'static str {
    let mut it = path.splitn(3, '/');
    let (r, p, n) = (it.next().unwrap(), it.next().unwrap(), it.next().unwrap());
    let figures = records()
        .get(r)
        .and_then(|x| x.regions.get(p))
        .unwrap_or_else(|| panic!("tests/measured/{r}.json has no part `{p}`"));
    let (_, value) = figures
        .iter()
        .find(|(name, _)| name == n)
        .unwrap_or_else(|| panic!("tests/measured/{r}.json, `{p}`: no figure `{n}`"));
    READ.with(|s| s.borrow_mut().insert((r.into(), p.into(), n.into())));
    value
}

/// A measured figure as a number.
fn m(path: &str) -> f64 {
    m_text(path).replace(',', "").parse().unwrap()
}

/// A record's date or conditions.
fn m_about(record: &str) -> &'static measured::Record {
    &records()[record]
}

/// `lo-hi` as the figures are written.
fn range(lo: &str, hi: &str) -> String {
    if lo == hi {
        lo.to_string()
    } else {
        format!("{lo}-{hi}")
    }
}

/// What a 1 kHz loop of `advance_to` costs, from the benchmark's time per call.
fn advance_to_loop_cost() -> String {
    let t = |row: &str| m(&format!("bench_physics/table/{row} | time")) * 1e-6;
    format!(
        "A 1 kHz loop of `advance_to` costs {:.1} % of a core on the paper model, {:.1} % \
         compressible",
        100.0 * 1e3 * t("advance_to 1 ms with a new opening at t = 30 ms, paper model"),
        100.0 * 1e3 * t("the same, compressible with every effect"),
    )
}

/// The compressible leg's benchmark against the time it simulates.
fn fidelity_bench_hops() -> String {
    let mut out = String::from(
        "| 5 hops of the vertical leg, default stiff_rtol | compute | simulated | faster than real time |\n\
         |---|---|---|---|\n",
    );
    for (label, case) in [
        ("max effort", "max_effort"),
        ("3 cm target height", "height_30mm"),
    ] {
        for (effects, key) in [
            ("compressibility", "compressible"),
            ("all effects", "all_effects"),
        ] {
            let row = format!("{label}, {effects}");
            let (lo, hi) = (
                m_text(&format!("bench_fidelity/_hops/{row}: low (ms)")),
                m_text(&format!("bench_fidelity/_hops/{row}: high (ms)")),
            );
            let sim = v(&format!("hops.{key}.{case}.end_time"));
            let x = |ms: &str| sim / (ms.parse::<f64>().unwrap() * 1e-3);
            out += &format!(
                "| {row} | {} ms | {sim:.3} s | {:.0}-{:.0}x |\n",
                range(lo, hi),
                x(hi),
                x(lo)
            );
        }
    }
    out
}

/// The FMU's step against the engine's, and through FMPy.
fn fmu_bench() -> String {
    let f = |n: &str| m(&format!("bench_fmu/_fmu/{n}"));
    let t = |n: &str| m_text(&format!("bench_fmu/_fmu/{n}"));
    // 1 ms communication steps until the paper jump's separation.
    let steps = (v("paper.accumulator_40ml.separation_time") / 1e-3).ceil();
    let (engine, fmu) = (
        f("engine advance_to, paper model, 1 ms steps to the separation (us per jump)"),
        f("the FMU's doStep, paper model (us per jump)"),
    );
    let (engine_c, fmu_c) = (
        f("engine advance_to, compressible model (us per jump)"),
        f("the FMU's doStep, compressible model (us per jump)"),
    );
    let fmpy_run = t("the whole fmpy.simulate_fmu run (ms per run)");
    let r = m_about("bench_fmu");
    format!(
        "The 40 mL jump at 1 ms communication steps, measured in {} on {},\n\
         the paper model on DOP853:\n\n\
         | what | time |\n|---|---|\n\
         | engine `advance_to`, {steps} steps of 1 ms to the separation (`cargo bench -p hopper_actuator_fmu --bench dostep`) | {engine} us per jump, {:.3} us per step |\n\
         | the FMU's doStep (`Instance::do_step`, the same {steps} steps, same bench) | {fmu} us per jump, {:.3} us per step: {:.2}x the engine |\n\
         | doStep as FMPy calls it, timed inside the library (`python tests/bench_fmu.py`, logged at fmi3Terminate with debug logging on) | {} us per call (median of {} runs) |\n\
         | the whole `fmpy.simulate_fmu` run of those {steps} steps (same script: unzip, XML, load, record) | {fmpy_run} ms per run |\n\
         | compressible model (`fidelity.compressibility.enabled`, RODAS3): engine `advance_to`, the same {steps} steps of 1 ms (same bench, group `jump_compressible_1ms_steps`) | {engine_c} us per jump, {:.2} us per step |\n\
         | compressible model: the FMU's doStep, the same {steps} steps (same bench, same run) | {fmu_c} us per jump, {:.2} us per step: {:.2}x the engine |\n\n\
         The FMU adds little to the engine's step (its bookkeeping is a few copies); through\n\
         FMPy the step costs more (cold caches between Python calls), and FMPy's own work\n\
         (reading the FMU, recording outputs) is the rest of the {fmpy_run} ms. All six rows are\n\
         one run; earlier runs at other loads put the FMU's overhead at {}-{}x the engine, so\n\
         read the ratios as \"about 1x\". The compressible step costs {:.1}x the paper model's\n\
         (RODAS3 with its Jacobian, stiff pressure states; the paper model's DOP853 takes one\n\
         step of its 12 stages per 1 ms period) and the FMU adds {:.0} % to it.\n",
        r.conditions,
        r.date,
        engine / steps,
        fmu / steps,
        fmu / engine,
        t("doStep as FMPy calls it, inside the library (us per call)"),
        t("bench_fmu.py runs (the median of)"),
        engine_c / steps,
        fmu_c / steps,
        fmu_c / engine_c,
        t("earlier runs at other loads: the FMU's overhead, lowest (x the engine)"),
        t("earlier runs at other loads: the FMU's overhead, highest (x the engine)"),
        engine_c / engine,
        100.0 * (fmu_c / engine_c - 1.0),
    )
}

/// The recorder's rates, what the flush costs per jump, and the 10 kHz recording.
fn recording_bench() -> String {
    let rate = |n: &str| m_text(&format!("bench_recorder/_recorder/{n}"));
    let per_s = |n: &str| rate(n).parse::<f64>().unwrap() * 1e6;
    // One jump's messages: a Pressures, Flows and PistonState per sample.
    let messages = 3.0 * v("node.jump_result.sample_count");
    let raw = messages / per_s("into an open bag (M messages/s)");
    let flush = |n: &str| 1e3 * (messages / per_s(n) - raw);
    let rec = |n: &str| m_text(&format!("bench_recording/_recording/{n}"));
    let jumps: f64 = rec("jumps per run").parse().unwrap();
    format!(
        "The recorder writes {} M messages/s into an open bag, {} M/s with CDR serialisation, \
         and {} M/s as the node writes a jump: {} samples of 3 messages, then the flush that \
         makes the jump durable (the chunk closed and handed to the OS, metadata.yaml \
         rewritten: {:.1} ms per jump); {} M/s with `record.sync` (an fsync per flush: {:.1} ms \
         per jump) (`cargo bench --bench recorder`, {}, {}). At 3 streams x 10 kHz in real \
         time (`python tests/bench_recording.py`, {}) every one of {} messages per stream per \
         {jumps} jumps is in the bag, and recording adds {} ms of node CPU per jump (at the \
         noise floor of /proc's {} ms ticks; {} ms without, on that machine under load)",
        rate("into an open bag (M messages/s)"),
        rate("with CDR serialisation (M messages/s)"),
        rate("as the node writes a jump, with the flush (M messages/s)"),
        v("node.jump_result.sample_count"),
        flush("as the node writes a jump, with the flush (M messages/s)"),
        rate("the same with record.sync (M messages/s)"),
        flush("the same with record.sync (M messages/s)"),
        m_about("bench_recorder").conditions,
        m_about("bench_recorder").date,
        m_about("bench_recording").date,
        jumps * v("node.jump_result_10khz.sample_count"),
        rec("node CPU added by recording (ms per jump)"),
        rec("/proc's CPU tick (ms)"),
        rec("node CPU without recording (ms per jump)"),
    )
}

/// The node's latency on loopback; the sample counts are the jump's.
fn node_latency_bench() -> String {
    let l = |n: &str| m_text(&format!("bench_latency/_latency/{n}"));
    let jumps: f64 = l("jumps").parse().unwrap();
    format!(
        "Node latency on loopback (`python tests/bench_latency.py`, rclpy single-threaded \
         executor, {jumps} jumps, {}): from publishing the jump command to the first \
         Pressures sample in the rclpy callback, p50 {} ms, p99 {} ms at real_time_factor 0 \
         (this includes simulating the jump and its no-accumulator baseline). At 1 kHz in \
         real time: {} samples per stream and none lost, publish-to-callback p50 {} ms, p99 \
         {} ms, inter-arrival p50 {} ms, p99 {} ms. A 10 kHz burst at real_time_factor 0 \
         ({} samples per stream) arrives without loss in ~{} ms",
        m_about("bench_latency").date,
        l("jump command to the first Pressures sample, real_time_factor 0: p50 (ms)"),
        l("jump command to the first Pressures sample, real_time_factor 0: p99 (ms)"),
        jumps * v("node.jump_result.sample_count"),
        l("1 kHz in real time, publish to callback: p50 (ms)"),
        l("1 kHz in real time, publish to callback: p99 (ms)"),
        l("1 kHz in real time, inter-arrival: p50 (ms)"),
        l("1 kHz in real time, inter-arrival: p99 (ms)"),
        10.0 * v("node.jump_result_10khz.sample_count"),
        l("10 kHz burst at real_time_factor 0, arrived whole in (ms)"),
    )
}

/// The live node's loop, per rate and executor.
fn live_bench() -> String {
    let l = |n: &str| m_text(&format!("bench_live/_live/{n}"));
    let r = m_about("bench_live");
    let mut out = format!(
        "Measured {} with `--seconds {}` per loop, on {}:\n\n\
         | loop | executor | state -> command (controller side) p50 / p99 | missed periods |\n\
         |---|---|---|---|\n",
        r.date,
        l("seconds per measurement"),
        r.conditions
    );
    for rate in ["1 kHz", "500 Hz"] {
        for ex in ["single-threaded", "events"] {
            let k = |q: &str| l(&format!("{rate}, {ex}: {q}"));
            let (missed, periods): (f64, f64) = (
                k("missed periods").parse().unwrap(),
                k("periods").parse().unwrap(),
            );
            out += &format!(
                "| free-running, {rate}, real time | {ex} | {} ms / {} ms | {:.1} % ({} of {}) |\n",
                k("p50 (ms)"),
                k("p99 (ms)"),
                100.0 * missed / periods,
                k("missed periods"),
                k("periods")
            );
        }
    }
    for ex in ["single-threaded", "events"] {
        out += &format!(
            "| lock-step | {ex} | {} steps/s, every step with its answer | 0 |\n",
            l(&format!("lock-step, {ex} (steps/s)"))
        );
    }
    out
}

/// What the live bench says about a Python controller.
fn live_bench_discussion() -> String {
    let p50 = |ex: &str| m(&format!("bench_live/_live/1 kHz, {ex}: p50 (ms)"));
    let steps = |ex: &str| m(&format!("bench_live/_live/lock-step, {ex} (steps/s)"));
    let (a, b) = (p50("events"), p50("single-threaded"));
    let (c, d) = (steps("single-threaded"), steps("events"));
    format!(
        "A Python controller's round trip through rclpy is {:.1}-{:.1} ms here (the 1 kHz \
         p50s), so a 1 kHz free-running loop misses periods and a 500 Hz one mostly does not; \
         the EventsExecutor halves the latency and its tail. Lock-step is the mode for a \
         controller that slow: its runs are identical whatever the load, at {:.1}-{:.1} k \
         steps a second",
        a.min(b),
        a.max(b),
        c.min(d) / 1e3,
        c.max(d) / 1e3
    )
}

/// The paper jump's time in the physics benchmark, for docs/physics.md.
fn paper_jump_time() -> String {
    let row = "one paper jump, 40 mL at 92.3 bar (jump/paper_40mL_92.3bar) | time";
    let (lo, hi) = (
        m_text(&format!("bench_physics/table/{row}")),
        m_text(&format!("bench_physics/table/{row} #2")),
    );
    format!("{} us per jump", range(lo, hi))
}

/// The regions rendered from measured records (and the code's numbers).
fn measured_rendered_regions() -> Vec<Region> {
    vec![
        inline("advance_to loop cost", advance_to_loop_cost()),
        block("fidelity bench hops", fidelity_bench_hops()),
        block("fmu bench", fmu_bench()),
        inline("recording bench", recording_bench()),
        inline("node latency bench", node_latency_bench()),
        block("live bench", live_bench()),
        inline("live bench discussion", live_bench_discussion()),
        inline("paper jump time", paper_jump_time()),
        inline("hundred hops", hundred_hops()),
        inline("soak", soak()),
        inline("soak memory", soak_memory()),
        inline("live run agreement", live_run_agreement()),
    ]
}

// The paper's own numbers (its Section III, Table III and Fig. 6), which the docs compare
// the code's with: quoted from the paper, not computed here.
const PAPER_NO_ACC_VELOCITY: &str = "0.887";
const PAPER_NO_ACC_ENERGY: &str = "78.7";
const PAPER_COSIM_VELOCITY: &str = "1.144";
const PAPER_COSIM_ENERGY: &str = "130.9";
const PAPER_COSIM_SEPARATION: &str = "0.084";

/// The least and the largest of `xs`.
fn span(xs: impl IntoIterator<Item = f64>) -> (f64, f64) {
    xs.into_iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(x), b.max(x))
        })
}

fn paper_params() -> hopper_actuator::params::actuator::ActuatorParams {
    hopper_actuator::params::actuator::ActuatorParams::default()
}

/// Fig. 4: the part of the push in which chamber A's flow exceeds the valve's limit.
fn fig4_fraction() -> String {
    format!(
        "last {:.0} % of the push",
        100.0 * v("paper.accumulator_40ml.gas_gives_oil_fraction")
    )
}

/// The paper jump's energy balance, and the worst of the settings tests/physics.rs runs.
fn energy_balance() -> String {
    let rel = |k: &str, supply: &str| (v(&format!("{k}.energy_residual")) / v(supply)).abs();
    let paper = rel(
        "paper.accumulator_40ml",
        "paper.accumulator_40ml.supply_energy",
    );
    let worst = ["10ml_50bar", "80ml_150bar", "40ml_15bar"]
        .iter()
        .map(|c| {
            rel(
                &format!("energy_balance.{c}"),
                &format!("energy_balance.{c}.supply_energy"),
            )
        })
        .chain([rel(
            "paper.no_accumulator",
            "paper.no_accumulator.supply_energy",
        )])
        .fold(paper, f64::max);
    format!(
        "{paper:.1e} of the supply work on the paper jump ({worst:.1e} at worst over five \
         settings of volume and precharge, tests/physics.rs)"
    )
}

/// Why the accumulator jump separates: the valve alone cannot feed the piston.
fn separation_flow() -> String {
    let p = paper_params();
    let area = std::f64::consts::PI / 4.0 * p.cylinder.piston_diameter.powi(2);
    let v_takeoff = v("paper.accumulator_40ml.takeoff_velocity");
    let lpm = 60e3;
    let valve = p.valve.rated_flow
        * ((p.supply_pressure - p.tank_pressure) / p.valve.rated_pressure_drop).sqrt();
    format!(
        "A_p*v = {:.0} L/min, above its {:.0} L/min at zero back-pressure, so chamber A would \
         cavitate and the piston can no longer push: the load leaves at {v_takeoff:.3} m/s",
        area * v_takeoff * lpm,
        valve * lpm
    )
}

/// Stiff oil in tiny dead volumes.
fn stiff_oil_steps() -> String {
    format!(
        "oil at 10 GPa with 1e-9 m^3 dead volumes integrates in {} steps",
        integer("fidelity_extra.accumulator_40ml.stiff_oil_10gpa.steps")
    )
}

/// The compressible model's energy balance over the fidelity table's rows.
fn fidelity_energy_balance() -> String {
    let rtol = hopper_actuator::scenario::cases::fidelity_table_options().stiff_rtol;
    let worst = hopper_actuator::scenario::cases::fidelity_rows(&paper_params())
        .iter()
        .filter(|r| r.key != "paper")
        .map(|r| {
            let k = format!("fidelity_table.accumulator_40ml.{}", r.key);
            (v(&format!("{k}.energy_residual")) / v(&format!("{k}.supply_energy"))).abs()
        })
        .fold(0.0, f64::max);
    format!(
        "closes to {worst:.1e} of the supply work at worst over the fidelity table's rows at \
         rtol {rtol:e} (tests/fidelity.rs)"
    )
}

fn fidelity_table_rtol() -> String {
    format!(
        "rtol {:e}",
        hopper_actuator::scenario::cases::fidelity_table_options().stiff_rtol
    )
}

/// What the fidelity table says.
fn fidelity_discussion() -> String {
    let f = |row: &str, q: &str| v(&format!("fidelity_table.accumulator_40ml.{row}.{q}"));
    let n = |row: &str, q: &str| v(&format!("fidelity_table.no_accumulator.{row}.{q}"));
    let rows = hopper_actuator::scenario::cases::fidelity_rows_without_accumulator(&paper_params());
    let (v0, v1) = span(rows.iter().map(|r| n(r.key, "takeoff_velocity")));
    let (e0, e1) = span(rows.iter().map(|r| n(r.key, "kinetic_energy")));
    let off = |x: f64, paper: &str| 100.0 * (x / paper.parse::<f64>().unwrap() - 1.0).abs();
    let k_c = f("compressible", "kinetic_energy");
    format!(
        "With all effects on the jump lands {:.2} % from the co-simulation's velocity and \
         {:.2} % from its energy. The valve's bandwidth matters most (a 150 Hz spool costs \
         {:.1} J against compressible oil alone); compressible oil alone adds {:.1} J (the \
         compressed oil column still pushes for {:.2} ms after the gas is empty); the inlet \
         throttle costs {:.1} J. Without accumulator every variant gives {v0:.4}-{v1:.4} m/s \
         and {e0:.2}-{e1:.2} J (paper: {PAPER_NO_ACC_VELOCITY} m/s, {PAPER_NO_ACC_ENERGY} J). \
         The separation time does not move toward the co-simulation's \
         ~{PAPER_COSIM_SEPARATION} s with any plausible setting (a 30 Hz spool gives {:.3} m/s \
         and separates at {:.4} s, earlier than at 150 Hz): the gap is most likely in the \
         co-simulation itself (start-up offset, ADAMS contact, or reading the time off \
         Fig. 6).",
        off(f("all_effects", "takeoff_velocity"), PAPER_COSIM_VELOCITY),
        off(f("all_effects", "kinetic_energy"), PAPER_COSIM_ENERGY),
        k_c - f("spool_150hz", "kinetic_energy"),
        k_c - f("paper", "kinetic_energy"),
        1e3 * (f("compressible", "separation_time") - f("compressible", "accumulator_empty_time")),
        k_c - f("throttle", "kinetic_energy"),
        v("fidelity_extra.accumulator_40ml.spool_30hz.takeoff_velocity"),
        v("fidelity_extra.accumulator_40ml.spool_30hz.separation_time"),
    )
}

/// What the components table says.
fn components_discussion() -> String {
    let k = |case: &str, q: &str| v(&format!("components.accumulator_40ml.{case}.{q}"));
    let base = k("compressible", "kinetic_energy");
    let drops: Vec<f64> = ["heat_tau_0.5s", "heat_tau_2s", "heat_tau_10s"]
        .iter()
        .map(|c| base - k(c, "kinetic_energy"))
        .collect();
    let (d0, d1) = span(drops);
    let seal = |c: &str| (base - k(c, "kinetic_energy"), k(c, "seal_friction"));
    let ((s50, f50), (s200, f200)) = (seal("seal_50n_0n"), seal("seal_200n_0n"));
    let more = |c: &str| k(c, "supply_energy") - k("compressible", "supply_energy");
    format!(
        "Time constants of 0.5-10 s (typical ones are 1-10 s) are far longer than the {:.0} ms \
         push, so the gas stays almost adiabatic: the takeoff energy drops by {d0:.2}-{d1:.2} J \
         ({:.2}-{:.2} %). The gas warms as it is compressed, gives that heat to the shell, and \
         is below T0 when it is back at V0, so the gas's stored energy ends negative. The most \
         hysteresis comes with tau near the push's own time scale (tau = 10 ms loses {:.0} J \
         of heat). As tau -> 0 the run approaches the isothermal gas (n = 1: {:.2} J). The seal \
         dissipates F_c times the travel ({f50:.2} J = 50 N x {:.1} mm), but the takeoff \
         energy drops by only {:.0} % and {:.0} % of that ({s50:.2} J, {s200:.2} J): the slower \
         push goes on longer and draws more from the supply (+{:.1} J, +{:.0} J). The Stribeck \
         excess barely counts, because the piston passes v_s = {:.0} mm/s within the first \
         few millimetres",
        1e3 * v("paper.accumulator_40ml.separation_time"),
        100.0 * d0 / base,
        100.0 * d1 / base,
        k("heat_tau_0.01s", "gas_heat"),
        k("isothermal", "kinetic_energy"),
        1e3 * k("seal_50n_0n", "separation_position"),
        100.0 * s50 / f50,
        100.0 * s200 / f200,
        more("seal_50n_0n"),
        more("seal_200n_0n"),
        1e3 * paper_params().cylinder.stribeck_velocity,
    )
}

/// The paper model's step control on the paper jump.
fn paper_jump_numerics() -> String {
    let o = hopper_actuator::sim::options::SimOptions::default();
    format!(
        "Default relative tolerance {:e}, largest step {:.0} ms (`SimOptions::paper_max_step`); \
         the paper jump takes {} steps, its accumulator empties within {:.1e} s of a run at \
         rtol 1e-14, its energy balance closes to {:.0e} J",
        o.rtol,
        1e3 * o.paper_max_step,
        integer("paper.accumulator_40ml.steps"),
        (v("paper.accumulator_40ml.accumulator_empty_time")
            - v("paper.accumulator_40ml_rtol_1e-14.accumulator_empty_time"))
        .abs(),
        v("paper.accumulator_40ml.energy_residual").abs(),
    )
}

/// tests/reference/README.md's measured agreement: its first table's largest relative
/// differences, and the optimal precharges' differences in Pa.
fn reference_agreement() -> String {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/reference/README.md");
    let text = std::fs::read_to_string(path).unwrap();
    let section = |title: &str| {
        let s = text
            .find(title)
            .unwrap_or_else(|| panic!("{path}: no `{title}`"));
        text[s..]
            .lines()
            .skip_while(|l| !l.starts_with('|'))
            .take_while(|l| l.starts_with('|'))
            .skip(2)
            .map(|l| l.split('|').map(str::trim).collect::<Vec<_>>())
            .collect::<Vec<_>>()
    };
    let lead = |cell: &str| -> f64 { cell.split_whitespace().next().unwrap().parse().unwrap() };
    let rel: Vec<f64> = section("## Measured agreement")
        .iter()
        .map(|c| lead(c[2]))
        .collect();
    let pa: Vec<f64> = section("Optimal precharge (")
        .iter()
        .map(|c| lead(c[4]))
        .collect();
    let (lo, hi) = span(rel.iter().cloned());
    format!(
        "Measured agreement {lo:.1e} to {hi:.1e} relative over its {} cases (optimal \
         precharges within {:.0} Pa, the optimiser's bracket being {:.0} Pa)",
        rel.len(),
        span(pa).1,
        hopper_actuator::scenario::optimize::OptimizeOptions::default().tolerance
    )
}

/// Target modes at paper fidelity hit their targets to the event tolerance.
fn target_accuracy() -> String {
    format!(
        "tests: velocities at every tenth of the reachable range, within {:.1e} relative; \
         heights at every eighth, within {:.1e} m",
        v("target.accuracy.velocity_tenths_max_relative_error"),
        v("target.accuracy.height_eighths_max_error")
    )
}

/// The refusal of a target above the reachable maximum, as `jump --velocity 5` prints it.
fn refused_target() -> String {
    format!(
        "`target takeoff velocity 5.0000 m/s is above the reachable maximum {:.4} m/s`",
        v("target.reachable_maximum.accumulator_40ml")
    )
}

/// The paper's energetic bounce in the five max-effort hops.
fn energetic_bounce() -> String {
    let h = |n: u64, q: &str| hop("paper", n, q);
    let count = hop_numbers("paper");
    let back: Vec<f64> = (2..=count)
        .map(|n| h(n, "landing_energy_recovered"))
        .collect();
    let (lo, hi) = span(back);
    format!(
        "from the second hop on, the landing puts {lo:.0}-{hi:.0} J into the gas and the next \
         push starts from it, so by hop {count} the body goes {:.0} % higher for {:.0} % of the \
         first hop's supply energy. The energy balance over the whole run (supply = throttling \
         + friction + tank + gas + kinetic + potential) closes to {:.1e} J of {:.0} J",
        100.0 * (h(count, "apex_height") / h(1, "apex_height") - 1.0),
        100.0 * h(count, "supply_energy") / h(1, "supply_energy"),
        v("hops.paper.max_effort.energy_residual").abs(),
        v("hops.paper.max_effort.energy_supply"),
    )
}

/// A hundred target-height hops at paper fidelity.
fn target_drift() -> String {
    let k = |mm: u32, q: &str| v(&format!("hops.paper.height_{mm}mm_100_hops.{q}"));
    let n = integer("hops.paper.height_30mm_100_hops.first_short_hop.index");
    let g = hopper_actuator::params::leg::LegParams::default().gravity;
    format!(
        "{:.1} mm a hop at 30 mm, on average until hop {}). Near hop {n} it takes off longer \
         than the landing extension, and the controller reverses the valve to retract it. A \
         charged accumulator can then out-feed the reversed valve: the leg goes on pushing on \
         the ground (the body's push is spent only later, at the separation event), so the \
         body leaves slower than the cutoff asked for ({:.4} m/s instead of {:.4} m/s, {:.1} \
         mm instead of 30 mm in hop {n}; over {} hops at least {:.3} of the target at 20 mm, \
         {:.3} at 30 mm",
        1e3 * k(30, "landing_bottom_drift_per_hop"),
        n - 1,
        k(30, "first_short_hop.takeoff_velocity"),
        (2.0 * g * 0.03_f64).sqrt(),
        1e3 * k(30, "first_short_hop.apex_height"),
        integer("hops.paper.height_30mm_100_hops.hop_count"),
        k(20, "lowest_apex_ratio"),
        k(30, "lowest_apex_ratio"),
    )
}

/// The five hops at the three fidelities: landings, forces, the energy balance, the stiff
/// limit.
fn hops_at_fidelity_discussion() -> String {
    let over_hops = |f: &str, q: &str| span((1..=hop_numbers(f)).map(|n| hop(f, n, q)));
    let (a0, a1) = over_hops("all_effects", "landing_energy_recovered");
    let (p0, p1) = over_hops("paper", "landing_energy_recovered");
    let (f0, f1) = over_hops("all_effects", "peak_landing_force");
    let all = |q: &str| v(&format!("hops.all_effects.max_effort.{q}"));
    let paper_apex = hop("paper", 1, "apex_height");
    format!(
        "With every effect on the landings put {a0:.0}-{a1:.0} J back into the gas (paper \
         fidelity {p0:.0}-{p1:.0} J) at peak leg forces of {:.1}-{:.1} kN. The energy balance \
         over the {} hops, now with the oil's compression work, the throttle and leakage \
         losses, the foot's kinetic and potential energy and {:.1} J of impact losses, closes \
         to {:.1e} J of {:.0} J ({:.1e}). With stiff oil (20 GPa, 0.1 mL dead volumes, 0.05 kg \
         foot) the first hop's apex is within {:.2} mm of the paper-fidelity leg's, against \
         {:.1} mm at the defaults",
        f0 / 1e3,
        f1 / 1e3,
        hop_numbers("all_effects"),
        all("impact_loss"),
        all("energy_residual").abs(),
        all("energy_supply"),
        (all("energy_residual") / all("energy_supply")).abs(),
        1e3 * (v("hops.compressible_stiff_oil.max_effort.hop1.apex_height") - paper_apex).abs(),
        1e3 * (hop("compressible", 1, "apex_height") - paper_apex).abs(),
    )
}

/// The paper jump in README.md's overview.
fn readme_paper_jump() -> String {
    format!(
        "takeoff {:.3} m/s with the {:.0} mL accumulator against {:.3} m/s without, a work \
         amplification of {:.2}",
        v("paper.accumulator_40ml.takeoff_velocity"),
        paper_params().accumulator.volume * 1e6,
        v("paper.no_accumulator.takeoff_velocity"),
        v("paper.accumulator_40ml.work_amplification"),
    )
}

/// The FMPy example: the paper's jump through the FMU, which gives hopper_sim's takeoff.
fn fmpy_example() -> String {
    let a = paper_params().accumulator;
    let v_takeoff = format!("{:.9}", v("paper.accumulator_40ml.takeoff_velocity"));
    format!(
        "```python\n\
         from fmpy import simulate_fmu\n\
         r = simulate_fmu(\"target/fmu/HopperActuator.fmu\", stop_time=0.15, output_interval=1e-3,\n\
         \x20                start_values={{\"accumulator.volume\": {:.0}e-6, \"accumulator.precharge_pressure\": {:.1}e5}},\n\
         \x20                output=[\"position\", \"velocity\", \"p_a\", \"p_gas\", \"takeoff_velocity\"])\n\
         print(r[-1][\"takeoff_velocity\"])   # {}... m/s, as `hopper_sim jump`\n\
         ```\n",
        a.volume * 1e6,
        a.precharge_pressure / 1e5,
        &v_takeoff[..v_takeoff.len() - 1],
    )
}

/// A jump's samples as the node publishes them at the default rate.
fn jump_burst() -> String {
    let rate = hopper_actuator::params::table::Settings::default()
        .node
        .state_rate_hz;
    let n = integer("node.jump_result.sample_count");
    format!(
        "{n} samples per topic at the default {:.0} kHz, spread over {:.0} ms at \
         real_time_factor 1",
        rate / 1e3,
        1e3 * (n - 1) as f64 / rate
    )
}

/// A landing cancelled in flight against the same hop uncancelled and hop 1.
fn stop_peak() -> String {
    let (full, stopped) = (
        v("stop.height_30mm.hop2.peak_gas_pressure"),
        v("stop.height_30mm.stopped_in_hop2_flight.peak_gas_pressure"),
    );
    // What the page says: the cancelled landing peaks where the uncancelled hop does (to
    // the one decimal of bar it prints).
    common::accuracy::plausible(
        "docs/node.md: the cancelled landing peaks where hop 2 does (Pa)",
        stopped - full,
        -0.05e5,
        0.05e5,
    );
    format!(
        "{:.1} bar, against {:.1} bar in hop 1 (which starts from the precharge), below the \
         {:.0} bar supply",
        stopped / 1e5,
        v("stop.height_30mm.hop1.peak_gas_pressure") / 1e5,
        paper_params().supply_pressure / 1e5
    )
}

/// A 100-hop command: its simulated time, and its compute time from the 5-hop benchmark.
fn hundred_hops() -> String {
    let row = "bench_physics/table/5 hops of the vertical leg | time";
    let five = 0.5 * (m(row) + m(&format!("{row} #2"))) * 1e-6;
    format!(
        "100-hop max-effort command ({:.1} s of simulated time) stops within the current hop; \
         re-running the engine to the stop time costs little: the 100 hops compute in about \
         {:.0} ms (twenty times the 5-hop benchmark)",
        v("hops.paper.max_effort_100_hops.end_time"),
        20.0 * five * 1e3
    )
}

/// A standing opening of 0.2 on the live vertical leg after the PD held it at 50 mm.
fn standing_opening() -> String {
    let k = |q: &str| format!("live.standing_opening_0.2.paper.{q}");
    format!(
        "in {:.2} s, bounces there ever lower ({} hops) and rests there from {:.1} s on",
        v(&k("top_stop_time")),
        integer(&k("hop_count")),
        v(&k("last_takeoff_time"))
    )
}

/// The bounce the rest rule stops: its flight time and height at the default.
fn rest_rule_flight() -> String {
    let leg = hopper_actuator::params::leg::LegParams::default();
    let (v0, g) = (leg.rest_velocity, leg.gravity);
    format!(
        "a {:.0} ms flight to {:.2} mm at the default",
        1e3 * 2.0 * v0 / g,
        1e3 * v0 * v0 / (2.0 * g)
    )
}

/// A 51 ms pulse then closed, with and without the rest rule.
fn rest_rule_pulse() -> String {
    let p = |q: &str| format!("live.pulse_51ms.paper.{q}");
    let off = |q: &str| format!("live.pulse_51ms_without_rest_rule.paper.{q}");
    format!(
        "after {} hops ({:.2} down to {:.3} m/s, the last at {:.2} s) on the paper model and \
         {} with compressible oil; without the rule the bounces come ever faster and lower, \
         {} of them in {:.1} s, {} in its last second",
        integer(&p("hop_count")),
        v(&p("first_takeoff_velocity")),
        v(&p("last_takeoff_velocity")),
        v(&p("last_takeoff_time")),
        integer("live.pulse_51ms.compressible.hop_count"),
        integer(&off("hop_count_in_11s")),
        v(&off("last_takeoff_time")),
        integer(&off("hops_in_the_last_second")),
    )
}

/// The bag index a node holds until a split at `record.max_bag_duration:=600`, 5 jumps a
/// second, at the index size per jump that `record.max_bag_size`'s description gives.
fn bag_index() -> String {
    let per_jump = 0.2e3;
    let spec = hopper_actuator::params::table::spec("record.max_bag_size").unwrap();
    assert!(
        spec.description.contains("about 0.2 kB per jump"),
        "record.max_bag_size's description no longer says 0.2 kB per jump"
    );
    format!(
        "~{:.1} MiB of it",
        600.0 * 5.0 * per_jump / (1024.0 * 1024.0)
    )
}

/// Fig. 6's takeoffs against the paper's.
fn fig6_values() -> String {
    format!(
        "{:.3} m/s with the accumulator (paper {PAPER_COSIM_VELOCITY}), {:.3} m/s without \
         (paper {PAPER_NO_ACC_VELOCITY})",
        v("paper.accumulator_40ml.takeoff_velocity"),
        v("paper.no_accumulator.takeoff_velocity"),
    )
}

/// The recorded hop cycle's pressures (5 hops, compressibility and the spool).
fn recorded_hop_pressures() -> String {
    let k = |n: u32, q: &str| v(&format!("hops.compressible_spool.max_effort.hop{n}.{q}"));
    let (p0, p1) = span((1..=5).map(|n| k(n, "peak_gas_pressure") / 1e5));
    let (b0, b1) = span((2..=5).map(|n| k(n, "flight_median_chamber_b_pressure") / 1e5));
    let b = range(&format!("{b0:.0}"), &format!("{b1:.0}"));
    let leg = hopper_actuator::params::leg::LegParams::default();
    format!(
        "{p0:.0}-{p1:.0} bar, and the next push starts from it; in flight the position loop \
         holds the leg at its {:.0} mm landing extension against the accumulator's pressure \
         in chamber A (chamber B at {b} bar from hop 2 on",
        1e3 * leg.landing_extension
    )
}

/// The 30-minute soak: the record's counts, and what they must add up to (every sample of
/// every jump, 3 state topics of the jump's samples each).
fn soak() -> String {
    let s = |n: &str| m_text(&format!("soak/_soak/{n}"));
    let f = |n: &str| m(&format!("soak/_soak/{n}"));
    let samples = v("node.jump_result.sample_count");
    let (jumps, minutes) = (f("jumps"), f("minutes"));
    let published = jumps * 3.0 * samples;
    let received = f("samples received");
    let rate = jumps / (minutes * 60.0);
    let thousands = |x: f64| {
        let digits = format!("{x:.0}");
        let mut out = String::new();
        for (i, c) in digits.chars().enumerate() {
            if i > 0 && (digits.len() - i) % 3 == 0 {
                out.push(',');
            }
            out.push(c);
        }
        out
    };
    format!(
        "an rclpy subscriber keeps up with about {} samples a second, less than 5 jumps' {}). \
         Every sample is counted by its `jump_id`. **{} minutes**: {} jumps ({rate:.2} a \
         second), {} samples published and {} received, **{} lost**; the bag holds exactly \
         what was published ({} messages on each state topic, {} JumpResults, {} MB in {} \
         files); the node's CPU {} ms per jump ({:.1} % of a core); its resident memory stayed \
         between {} and {} MiB, **+{} MiB per hour** (the least-squares slope over minutes \
         {}-{}; the soak fails above {})",
        s("an rclpy subscriber keeps up with about (samples/s)"),
        thousands(5.0 * 3.0 * samples),
        s("minutes"),
        s("jumps"),
        thousands(published),
        s("samples received"),
        published - received,
        thousands(jumps * samples),
        s("jumps"),
        s("bag size (MB)"),
        s("bag files"),
        s("node CPU (ms per jump)"),
        f("node CPU (ms per jump)") * 1e-3 * rate * 100.0,
        s("resident memory, lowest (MiB)"),
        s("resident memory, highest (MiB)"),
        s("resident memory growth, least-squares slope (MiB per hour)"),
        s("the slope's window: from minute"),
        s("minutes"),
        s("the soak's limit on the slope (MiB per hour)"),
    )
}

/// The soak's memory, for docs/recording.md.
fn soak_memory() -> String {
    let f = |n: &str| m(&format!("soak/_soak/{n}"));
    format!(
        "{:.1}-{:.1} MiB for {} minutes",
        f("resident memory, lowest (MiB)"),
        f("resident memory, highest (MiB)"),
        m_text("soak/_soak/minutes")
    )
}

/// A 3-hop 30 mm command's samples, published at once at real_time_factor 0.
fn burst_samples() -> String {
    format!(
        "A 3-hop TARGET_HEIGHT command (3 cm, vertical leg) at real_time_factor 0 publishes {} \
         samples per stream",
        integer("node.height_30mm_3_hops.sample_count")
    )
}

/// What holding `x` over a step costs the chamber volumes: A_a*v*h at 1 m/s and 1 ms.
fn held_position() -> String {
    let area = std::f64::consts::PI / 4.0 * paper_params().cylinder.piston_diameter.powi(2);
    format!("{:.1e} m^3 at 1 m/s and 1 ms", area * 1.0 * 1e-3)
}

/// The stall force (supply on chamber A, B at tank) and a stiff end stop's penetration.
fn stall_force() -> String {
    let p = paper_params();
    let area = std::f64::consts::PI / 4.0 * p.cylinder.piston_diameter.powi(2);
    let force = (p.supply_pressure - p.tank_pressure) * area;
    format!(
        "the {:.1} kN stall force on a 1e7 N/m stop is {:.0} mm",
        force / 1e3,
        1e3 * force / 1e7
    )
}

/// The parameter table's physical settings (the actuator's; the FMUs' parameters).
fn fmu_parameter_count() -> String {
    let physical = [
        "supply_pressure",
        "tank_pressure",
        "valve.",
        "cylinder.",
        "load.",
        "accumulator.",
        "fidelity.",
    ];
    let n = hopper_actuator::params::table::PARAMETERS
        .iter()
        .filter(|p| physical.iter().any(|x| p.name.starts_with(x)))
        .count();
    format!("the {n} physical parameters of our table")
}

/// hopper_sim's paper jump, which the coupled FMU converges to.
fn fmu_coupling_reference() -> String {
    format!(
        "{:.5} m/s, {:.2} J",
        v("paper.accumulator_40ml.takeoff_velocity"),
        v("paper.accumulator_40ml.kinetic_energy")
    )
}

fn fmu_figure_separation() -> String {
    format!(
        "{:.1} ms",
        1e3 * v("paper.accumulator_40ml.separation_time")
    )
}

/// The live run against the run to completion, as docs/node.md quotes it.
fn live_run_agreement() -> String {
    let r = "live_run_tests/full_opening";
    format!(
        "{}, {} with every effect",
        m_text(&format!(
            "{r}/compressible oil: takeoff velocity, relative difference"
        )),
        m_text(&format!(
            "{r}/every effect: takeoff velocity, relative difference"
        )),
    )
}

/// The paper jump's steps at the default tolerance, for docs/benchmarks.md.
fn paper_jump_steps() -> String {
    format!(
        "{} DOP853 steps at the default rtol {:e}",
        integer("paper.accumulator_40ml.steps"),
        hopper_actuator::sim::options::SimOptions::default().rtol
    )
}

/// Every effect at the compressible model's default tolerance against a tight run.
fn all_effects_at_default_stiff_rtol() -> String {
    let k = "compressible_all_effects.accumulator_40ml";
    let o = hopper_actuator::sim::options::SimOptions::default();
    format!(
        "default {:e}, `hopper_sim --stiff-rtol`), where the 40 mL jump with every effect on \
         is within {:.1e} m/s of a run at 1e-10 and its energy balance closes to {:.1e} of the \
         supply work, in {} steps",
        o.stiff_rtol,
        (v(&format!("{k}.takeoff_velocity"))
            - v(&format!("{k}_stiff_rtol_1e-10.takeoff_velocity")))
        .abs(),
        (v(&format!("{k}.energy_residual")) / v(&format!("{k}.supply_energy"))).abs(),
        integer(&format!("{k}.steps")),
    )
}

/// Every marked region of the docs is one that a test of this file (or
/// `fmu/tests/readme.rs`, for the FMU's variables) renders and compares.
#[test]
fn every_marked_region_is_checked() {
    let mut known: Vec<String> = golden_regions()
        .into_iter()
        .chain(measured_rendered_regions())
        .map(|r| r.name.to_string())
        .collect();
    known.extend(
        [
            "parameter table",
            "mutation score",
            "mutation run time",
            "fmu variables",
        ]
        .map(String::from),
    );
    let mut unknown = vec![];
    for page in doc_paths() {
        let text = std::fs::read_to_string(&page).unwrap();
        for m in doc_numbers::regions(&text) {
            if measured::region_of(&m.name).is_none() && !known.contains(&m.name) {
                unknown.push(format!("{}: `{}`", shown(&page), m.name));
            }
        }
    }
    assert!(
        unknown.is_empty(),
        "marked regions that no test renders:\n{}",
        unknown.join("\n")
    );
}

#[test]
fn the_number_checker_tells_results_from_the_rest() {
    let page = "The jump leaves at 1.152 m/s (eq. 14, ROS 2, 0.12.1, 2026-12-24) with\n\
                `--hops 5` and 200 kg, after 25 ms; 0 = off; <!-- r start -->7.5 us<!-- r end -->;\n\
                a heartbeat every 3 s.\n\n\
                ```bash\n\
                hopper_sim hop --hops 5   # -> supply 2649.3 J\n\
                echo 4   # prints 4\n\
                ```\n";
    let allow =
        doc_numbers::parse_allow_list("## design\np.md: every 3 s\np.md: no such words\n").unwrap();
    let mut used = std::collections::BTreeMap::new();
    let numbers = doc_numbers::classify("p.md", page, &parameter_defaults(), &allow, &mut used);
    let unchecked: Vec<&str> = numbers
        .iter()
        .filter(|n| n.kind.is_none())
        .map(|n| n.text.as_str())
        .collect();
    // The result, 25 ms (not the 0.025 m piston diameter: units differ), and the claim in a
    // code block's comment that no command test checks.
    assert_eq!(unchecked, ["1.152", "25", "4"]);
    let kind = |t: &str| numbers.iter().find(|n| n.text == t).unwrap().kind.clone();
    assert_eq!(kind("14"), Some(doc_numbers::Kind::Reference));
    assert_eq!(kind("200"), Some(doc_numbers::Kind::Default));
    assert_eq!(kind("7.5"), Some(doc_numbers::Kind::Region));
    assert_eq!(kind("2649.3"), Some(doc_numbers::Kind::QuotedOutput));
    assert_eq!(kind("0"), Some(doc_numbers::Kind::Definition));
    assert_eq!(kind("3"), Some(doc_numbers::Kind::Allowed("design".into())));
    // The phrase that matches nothing is seen as unused.
    assert_eq!(used.keys().collect::<Vec<_>>(), [&0]);
}

#[test]
fn measured_regions_follow_their_records() {
    let figures = |v: &[&str]| -> Vec<(String, String)> {
        v.iter()
            .map(|x| (format!("f {x}"), x.to_string()))
            .collect()
    };
    let text = "measured 2026-12-24: 7.54-7.75 us (variant 2, FMI 3.0)";
    assert_eq!(
        measured::compare(text, &figures(&["2026-12-24", "7.54", "7.75"])),
        Ok(None)
    );
    assert_eq!(
        measured::compare(text, &figures(&["2026-12-24", "7.50", "7.75"])).unwrap(),
        Some("measured 2026-12-24: 7.50-7.75 us (variant 2, FMI 3.0)".to_string())
    );
    assert!(measured::compare(text, &figures(&["7.54", "7.75"])).is_err());
}
