//! Speed of the physics core (criterion). Numbers go in the README.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use hopper_actuator::jump::{simulate, SimOptions};
use hopper_actuator::optimize::{optimal_precharge, sweep, OptimizeOptions};
use hopper_actuator::ActuatorParams;

fn jumps(c: &mut Criterion) {
    let p = ActuatorParams::default();
    let opts = SimOptions::default();
    c.bench_function("jump/paper_40mL_92.3bar", |b| {
        b.iter(|| simulate(black_box(&p), &opts).unwrap())
    });
    c.bench_function("jump/no_accumulator", |b| {
        let q = p.without_accumulator();
        b.iter(|| simulate(black_box(&q), &opts).unwrap())
    });
    let traced = SimOptions::default().with_rate(1000.0);
    c.bench_function("jump/paper_with_1kHz_trace", |b| {
        b.iter(|| simulate(black_box(&p), &traced).unwrap())
    });
}

fn optimiser(c: &mut Criterion) {
    let p = ActuatorParams::default();
    let opts = SimOptions::default();
    c.bench_function("optimize/40mL", |b| {
        b.iter(|| {
            optimal_precharge(black_box(&p), 40e-6, &opts, &OptimizeOptions::default()).unwrap()
        })
    });
    let vols = [10e-6, 20e-6, 40e-6, 80e-6];
    let pres: Vec<f64> = (10..=200).map(|b| b as f64 * 1e5).collect();
    let mut g = c.benchmark_group("sweep");
    g.sample_size(20);
    g.bench_function("fig3_4x191", |b| {
        b.iter(|| sweep(black_box(&p), &vols, &pres, &opts).unwrap())
    });
    g.finish();
}

fn hopping(c: &mut Criterion) {
    use hopper_actuator::hop::{simulate_hops, LegParams, Orientation, Target};
    let p = ActuatorParams::default();
    let leg = LegParams {
        orientation: Orientation::Vertical,
        ..LegParams::default()
    };
    let opts = SimOptions::default();
    c.bench_function("hop/5_hops_vertical_paper_fidelity", |b| {
        b.iter(|| simulate_hops(black_box(&p), &leg, Target::MaxEffort, 5, &opts).unwrap())
    });
    c.bench_function("hop/target_height_3cm", |b| {
        b.iter(|| simulate_hops(black_box(&p), &leg, Target::Height(0.03), 1, &opts).unwrap())
    });
}

criterion_group!(benches, jumps, optimiser, hopping);
criterion_main!(benches);
