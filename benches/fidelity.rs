//! Speed of the compressible model (criterion): one 40 mL / 92.3 bar jump with RODAS3.
//!   cargo bench --no-default-features --bench fidelity

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use hopper_actuator::fidelity::FidelityParams;
use hopper_actuator::jump::{simulate, SimOptions};
use hopper_actuator::ActuatorParams;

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

criterion_group!(benches, jumps);
criterion_main!(benches);
