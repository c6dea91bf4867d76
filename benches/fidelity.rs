//! Speed of the compressible model (criterion): one 40 mL / 92.3 bar jump with RODAS3,
//! and five hops of the vertical leg.
//!   cargo bench --no-default-features --bench fidelity

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use hopper_actuator::params::actuator::ActuatorParams;
use hopper_actuator::params::fidelity::FidelityParams;
use hopper_actuator::scenario::jump::simulate;
use hopper_actuator::sim::options::SimOptions;

fn jumps(c: &mut Criterion) {
    let mut compressible = ActuatorParams::default();
    compressible.fidelity = FidelityParams::compressible();
    let mut spool = compressible;
    spool.fidelity.spool.enabled = true;
    let mut all = spool;
    all.fidelity.compressibility.air_fraction = 0.005;
    all.fidelity.accumulator_throttle.enabled = true;
    all.fidelity.leakage.enabled = true;
    for rtol in [1e-6, 1e-7, 1e-8] {
        let opts = SimOptions {
            rtol,
            stiff_rtol: rtol,
            ..SimOptions::default()
        };
        for (name, p) in [
            ("compressible", compressible),
            ("compressible_spool", spool),
            ("all_effects", all),
        ] {
            c.bench_function(&format!("fidelity/{name}/rtol_{rtol:e}"), |b| {
                b.iter(|| simulate(black_box(&p), &opts).unwrap())
            });
        }
    }
}

/// The hopping leg on the compressible model: five max-effort hops (about 1.76 s of
/// simulated time) and five 3 cm target-height hops (1.11 s), with compressibility alone
/// and with every effect.
fn hopping(c: &mut Criterion) {
    use hopper_actuator::params::leg::{LegParams, Orientation};
    use hopper_actuator::scenario::hop::simulate_hops;
    use hopper_actuator::sim::leg::Target;
    let mut compressible = ActuatorParams::default();
    compressible.fidelity = FidelityParams::compressible();
    let mut all = compressible;
    all.fidelity.spool.enabled = true;
    all.fidelity.compressibility.air_fraction = 0.005;
    all.fidelity.accumulator_throttle.enabled = true;
    all.fidelity.leakage.enabled = true;
    let leg = LegParams {
        orientation: Orientation::Vertical,
        ..LegParams::default()
    };
    let opts = SimOptions::default();
    for (name, p) in [("compressible", compressible), ("all_effects", all)] {
        for (tname, target) in [
            ("max_effort", Target::MaxEffort),
            ("height_3cm", Target::Height(0.03)),
        ] {
            c.bench_function(&format!("fidelity_hop/5_hops_{tname}/{name}"), |b| {
                b.iter(|| simulate_hops(black_box(&p), &leg, target, 5, &opts).unwrap())
            });
        }
    }
}

criterion_group!(benches, jumps, hopping);
criterion_main!(benches);
