//! The settings of the cases whose numbers the docs' tables show and
//! `tests/golden.json` pins, shared by the examples that print those tables
//! (`examples/fidelity_table.rs`, `examples/hops.rs`) and the golden test
//! (`tests/golden.rs`), so that all three run the same settings.

use crate::params::actuator::ActuatorParams;
use crate::params::fidelity::FidelityParams;
use crate::sim::options::SimOptions;

/// One row of the fidelity table: a short key (the golden file's row name), the label
/// `examples/fidelity_table.rs` prints, and the settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FidelityRow {
    pub key: &'static str,
    pub label: &'static str,
    pub params: ActuatorParams,
}

/// The fidelity table's tolerances: DOP853 and RODAS3 both at rtol 1e-8.
pub fn fidelity_table_options() -> SimOptions {
    SimOptions {
        rtol: 1e-8,
        stiff_rtol: 1e-8,
        ..SimOptions::default()
    }
}

/// Every effect beyond the paper on: compressible oil with 0.5 % entrained air, the
/// 150 Hz spool, the accumulator inlet throttle and leakage, each at its default.
pub fn all_effects() -> FidelityParams {
    let mut f = FidelityParams::compressible();
    f.compressibility.air_fraction = 0.005;
    f.spool.enabled = true;
    f.accumulator_throttle.enabled = true;
    f.leakage.enabled = true;
    f
}

/// The fidelity table's rows on top of `paper`: the paper model, then each effect on its
/// own on top of compressible oil, then all of them.
pub fn fidelity_rows(paper: &ActuatorParams) -> Vec<FidelityRow> {
    let with = |f: FidelityParams| {
        let mut p = *paper;
        p.fidelity = f;
        p
    };
    let c = FidelityParams::compressible();
    let mut air = c;
    air.compressibility.air_fraction = 0.005;
    let mut spool = c;
    spool.spool.enabled = true;
    let mut throttle = c;
    throttle.accumulator_throttle.enabled = true;
    let mut leak = c;
    leak.leakage.enabled = true;
    let mut big = c;
    big.dead_volume_a = 10e-6;
    big.dead_volume_b = 10e-6;
    big.line_volume = 5e-6;
    let mut spool100 = spool;
    spool100.spool.natural_frequency = 100.0;
    let mut spool200 = spool;
    spool200.spool.natural_frequency = 200.0;
    let row = |key, label, params| FidelityRow { key, label, params };
    vec![
        row("paper", "paper model (incompressible)", *paper),
        row(
            "compressible",
            "compressible oil 1.4 GPa, dead volumes A 2 + line 1 mL, B 2 mL",
            with(c),
        ),
        row(
            "dead_volumes_10ml",
            "compressible, dead volumes 10 mL + line 5 mL",
            with(big),
        ),
        row("air", "compressible + 0.5 % entrained air", with(air)),
        row(
            "spool_150hz",
            "compressible + spool 150 Hz, zeta 0.7",
            with(spool),
        ),
        row(
            "spool_100hz",
            "compressible + spool 100 Hz, zeta 0.7",
            with(spool100),
        ),
        row(
            "spool_200hz",
            "compressible + spool 200 Hz, zeta 0.7",
            with(spool200),
        ),
        row(
            "throttle",
            "compressible + inlet throttle 30 L/min at 5 bar",
            with(throttle),
        ),
        row(
            "leakage",
            "compressible + leakage 1e-13 m^3/(s Pa)",
            with(leak),
        ),
        row(
            "all_effects",
            "all effects (air 0.5 %, spool 150 Hz, throttle, leakage)",
            with(all_effects()),
        ),
    ]
}

/// The fidelity table without accumulator: the same rows less those that only concern
/// the accumulator's side (the inlet throttle, the 10 mL dead volumes with their line).
pub fn fidelity_rows_without_accumulator(paper: &ActuatorParams) -> Vec<FidelityRow> {
    fidelity_rows(paper)
        .into_iter()
        .filter(|r| r.key != "throttle" && r.key != "dead_volumes_10ml")
        .map(|r| FidelityRow {
            params: r.params.without_accumulator(),
            ..r
        })
        .collect()
}

/// The three fidelities of the hopping-leg tables: `(key, settings)` for the paper
/// model, compressible oil alone, and every effect (`examples/hops.rs` `paper`,
/// `compressible`, `all`).
pub fn hop_fidelities() -> [(&'static str, FidelityParams); 3] {
    [
        ("paper", FidelityParams::default()),
        ("compressible", FidelityParams::compressible()),
        ("all_effects", all_effects()),
    ]
}

/// The hop tables' options: default tolerances, a 1 kHz trace (as the node publishes).
pub fn hop_options() -> SimOptions {
    SimOptions::default().with_rate(1000.0)
}
