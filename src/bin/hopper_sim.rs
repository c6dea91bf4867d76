use hopper_actuator::*;
fn main() {
    let p = ActuatorParams::default();
    for acc in [false, true] {
        let pp = if acc { p } else { p.without_accumulator() };
        let r = simulate_with_baseline(&pp, &SimOptions::default()).unwrap();
        println!("{:#?} amp {}", r.jump.summary, r.work_amplification);
    }
}
