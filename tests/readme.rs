//! The README's numbers are the code's: the parameter table is rendered from
//! `config::markdown_table()`, and every table of results (and the number lists in the
//! prose) from `tests/golden.json`, the code's own numbers that tests/golden.rs checks
//! against the code. Each region sits between `<!-- NAME start -->` and
//! `<!-- NAME end -->` markers; a region that differs fails with both texts.
//!
//! `UPDATE_README=1 cargo test --release --test readme` rewrites the marked regions that
//! differ (after `UPDATE_GOLDEN=1 cargo test --release --test golden` for new numbers).

mod common;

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

/// The byte range of a region's content in `readme`.
fn locate(readme: &str, r: &Region) -> Result<std::ops::Range<usize>, String> {
    let newline = if r.kind == Kind::Block { "\n" } else { "" };
    let start = format!("<!-- {} start -->{newline}", r.name);
    let end = format!("<!-- {} end -->", r.name);
    let once = |marker: &str| match readme.match_indices(marker).count() {
        1 => Ok(readme.find(marker).unwrap()),
        n => Err(format!(
            "README.md has {n} markers `{}`, not 1",
            marker.trim()
        )),
    };
    let (s, e) = (once(&start)? + start.len(), once(&end)?);
    if e < s {
        return Err(format!("README.md: `{end}` before `{}`", start.trim()));
    }
    Ok(s..e)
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

/// Checks the regions against README.md, or with UPDATE_README set rewrites those that
/// differ.
fn check(regions: &[Region]) {
    // The tests of this file run in parallel; one at a time reads and rewrites the README.
    static README: Mutex<()> = Mutex::new(());
    let _guard = README.lock().unwrap_or_else(|e| e.into_inner());
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/README.md");
    let mut readme = std::fs::read_to_string(path).unwrap();
    let update = std::env::var_os("UPDATE_README").is_some();
    let mut stale = vec![];
    for r in regions {
        let range = locate(&readme, r).unwrap_or_else(|e| panic!("{e}"));
        let now = &readme[range.clone()];
        if same(r.kind, now, &r.text) {
            continue;
        }
        if update {
            let text = match r.kind {
                Kind::Block => r.text.clone(),
                Kind::Inline => keep_line_breaks(now, &r.text),
            };
            readme.replace_range(range, &text);
            eprintln!("README.md: rewrote `{}`", r.name);
        } else {
            stale.push(format!(
                "`{}` in README.md:\n{now}\n-- should be --\n{}",
                r.name, r.text
            ));
        }
    }
    if update {
        std::fs::write(path, readme).unwrap();
    }
    assert!(
        stale.is_empty(),
        "{} README region(s) differ from the code's numbers (tests/golden.json, \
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
