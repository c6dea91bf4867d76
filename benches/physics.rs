//! Speed of the physics core (criterion). Numbers go in the README.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use hopper_actuator::params::actuator::ActuatorParams;
use hopper_actuator::scenario::jump::simulate;
use hopper_actuator::scenario::optimize::{optimal_precharge, sweep, OptimizeOptions};
use hopper_actuator::sim::options::SimOptions;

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
    use hopper_actuator::params::leg::{LegParams, Orientation};
    use hopper_actuator::scenario::hop::simulate_hops;
    use hopper_actuator::sim::leg::Target;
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

/// `advance_to` by one 1 ms control period with a new valve opening, in the middle of a
/// push (t = 30 ms, the accumulator holding oil): what a 1 kHz external loop costs.
fn stepping(c: &mut Criterion) {
    use hopper_actuator::params::leg::LegParams;
    use hopper_actuator::scenario::cases::all_effects;
    use hopper_actuator::sim::compressible_leg::CompressibleLeg;
    use hopper_actuator::sim::driver::Simulation;
    use hopper_actuator::sim::paper_leg::PaperLeg;
    let opts = SimOptions::default();
    let p = ActuatorParams::default();
    let model = PaperLeg::new(&p, &LegParams::default(), 1, 1.0);
    let (y, ctx, _) = model.initial(None);
    let mut sim = Simulation::new(
        model,
        y,
        ctx,
        model.stepper(opts.rtol, opts.paper_max_step),
        None,
    );
    sim.advance_to(0.03, Some(1.0)).unwrap();
    c.bench_function("step/paper_1ms_new_opening", |b| {
        let mut u = 0.99;
        b.iter_batched_ref(
            || sim.snapshot(),
            |s| {
                u = if u == 0.99 { 0.98 } else { 0.99 };
                s.advance_to(0.031, Some(black_box(u))).unwrap()
            },
            criterion::BatchSize::SmallInput,
        )
    });
    let q = ActuatorParams {
        fidelity: all_effects(),
        ..ActuatorParams::default()
    };
    let model = CompressibleLeg::new(&q, &LegParams::default(), 1, 1.0).unwrap();
    let (y, ctx) = model.initial(None);
    let mut sim = Simulation::new(
        model,
        y,
        ctx,
        model.stepper(opts.stiff_rtol, opts.max_step),
        None,
    );
    sim.advance_to(0.03, Some(1.0)).unwrap();
    c.bench_function("step/compressible_all_effects_1ms_new_opening", |b| {
        let mut u = 0.99;
        b.iter_batched_ref(
            || sim.snapshot(),
            |s| {
                u = if u == 0.99 { 0.98 } else { 0.99 };
                s.advance_to(0.031, Some(black_box(u))).unwrap()
            },
            criterion::BatchSize::SmallInput,
        )
    });
}

criterion_group!(benches, jumps, optimiser, hopping, stepping);
criterion_main!(benches);
