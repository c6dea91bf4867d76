//! What the FMU adds to the engine: the 40 mL jump in 1 ms steps, through the FMU's
//! doStep (the instance behind `fmi3DoStep`) and through the engine's `advance_to`
//! directly, on the paper model (DOPRI5) and on the compressible one
//! (`fidelity.compressibility.enabled`, RODAS3). Divide by the number of steps (74) for
//! the cost of one.
//!
//!     cargo bench -p hopper_actuator_fmu --bench dostep

use criterion::{criterion_group, criterion_main, BatchSize, Criterion};
use hopper_actuator::params::actuator::ActuatorParams;
use hopper_actuator::params::fidelity::FidelityParams;
use hopper_actuator::params::leg::LegParams;
use hopper_actuator::sim::compressible_leg::{self, CompressibleLeg};
use hopper_actuator::sim::driver::{Simulation, Status};
use hopper_actuator::sim::options::SimOptions;
use hopper_actuator::sim::paper_leg::PaperLeg;
use hopper_actuator_fmu::instance::Instance;
use hopper_actuator_fmu::variables::Variant;

const H: f64 = 1e-3;

type PSim = Simulation<
    PaperLeg,
    hopper_actuator::sim::paper_leg::LegStepper,
    { hopper_actuator::sim::paper_leg::N },
    { hopper_actuator::sim::paper_leg::K },
>;

type CSim = Simulation<
    CompressibleLeg,
    compressible_leg::LegStepper,
    { compressible_leg::N },
    { compressible_leg::K },
>;

/// The engine at rest, as the FMU builds it at exitInitializationMode.
fn engine() -> PSim {
    let o = SimOptions::default();
    let model = PaperLeg::new(&ActuatorParams::default(), &LegParams::default(), 1, 1.0);
    let (y, ctx, _) = model.initial(None);
    Simulation::new(model, y, ctx, model.stepper(o.rtol, o.paper_max_step), None)
}

/// The compressible engine at rest, likewise.
fn compressible_engine() -> CSim {
    let o = SimOptions::default();
    let p = ActuatorParams {
        fidelity: FidelityParams::compressible(),
        ..ActuatorParams::default()
    };
    let model = CompressibleLeg::new(&p, &LegParams::default(), 1, 1.0).unwrap();
    let (y, ctx) = model.initial(None);
    let mut sim = Simulation::new(model, y, ctx, model.stepper(o.stiff_rtol, o.max_step), None);
    sim.set_valve(Some(1.0));
    sim
}

macro_rules! engine_jump {
    ($name:ident, $sim:ty) => {
        fn $name(mut sim: $sim) -> usize {
            let mut k = 0;
            loop {
                k += 1;
                let (status, _) = sim.advance_to(k as f64 * H, Some(1.0)).unwrap();
                if status == Status::Ended {
                    return k;
                }
            }
        }
    };
}
engine_jump!(engine_jump, PSim);
engine_jump!(compressible_engine_jump, CSim);

/// An instance in step mode at t = 0.
fn instance() -> Instance {
    let mut inst = Instance::new(Variant::Load);
    inst.enter_initialization_mode(0.0).unwrap();
    inst.exit_initialization_mode().unwrap();
    inst
}

/// An instance on the compressible model in step mode at t = 0.
fn compressible_instance() -> Instance {
    let mut inst = Instance::new(Variant::Load);
    let vr = hopper_actuator_fmu::variables::variables(Variant::Load)
        .iter()
        .find(|v| v.name == "fidelity.compressibility.enabled")
        .expect("a structural parameter")
        .vr;
    inst.set_bool(&[vr], &[true]).unwrap();
    inst.enter_initialization_mode(0.0).unwrap();
    inst.exit_initialization_mode().unwrap();
    inst
}

fn fmu_jump(mut inst: Instance) -> usize {
    let mut k = 0;
    loop {
        let ended = inst.do_step(k as f64 * H, H).unwrap();
        k += 1;
        if ended {
            return k;
        }
    }
}

fn bench(c: &mut Criterion) {
    assert_eq!(engine_jump(engine()), fmu_jump(instance()));
    let mut g = c.benchmark_group("jump_40mL_1ms_steps");
    // Only the stepping is timed: the set-up (instantiation, initialization) is not.
    g.bench_function("engine_advance_to", |b| {
        b.iter_batched(engine, engine_jump, BatchSize::SmallInput)
    });
    g.bench_function("fmu_do_step", |b| {
        b.iter_batched(instance, fmu_jump, BatchSize::SmallInput)
    });
    g.finish();
    assert_eq!(
        compressible_engine_jump(compressible_engine()),
        fmu_jump(compressible_instance())
    );
    let mut g = c.benchmark_group("jump_compressible_1ms_steps");
    g.bench_function("engine_advance_to", |b| {
        b.iter_batched(
            compressible_engine,
            compressible_engine_jump,
            BatchSize::SmallInput,
        )
    });
    g.bench_function("fmu_do_step", |b| {
        b.iter_batched(compressible_instance, fmu_jump, BatchSize::SmallInput)
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
