use hopper_actuator::*;
use hopper_actuator::optimize::*;
fn main() {
    let p = ActuatorParams::default();
    for k in 0..32 {
        let p0 = 1e5 + (210e5*(1.0-1e-9) - 1e5) * k as f64 / 31.0;
        let s = simulate(&p.with_accumulator(40e-6, p0), &SimOptions::default()).unwrap().summary;
        if k > 28 {println!("{p0} {} {:?} {} {:?} {}", s.kinetic_energy, s.end_reason, s.separation_time, s.events.iter().map(|e| (e.kind, e.time)).collect::<Vec<_>>(), s.energy.residual);}
    }
    for vol in [10e-6, 20e-6, 40e-6, 80e-6] {
        let t = std::time::Instant::now();
        let o = optimal_precharge(&p, vol, &SimOptions::default(), &OptimizeOptions::default()).unwrap();
        println!("{:?} {:?}", o, t.elapsed());
    }
    let t = std::time::Instant::now();
    for _ in 0..1000 { std::hint::black_box(simulate(&p, &SimOptions::default()).unwrap()); }
    println!("jump {:?}", t.elapsed()/1000);
}
