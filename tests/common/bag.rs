//! A bag as the node records one (BagWriter and the node's messages in CDR), for the
//! tests that read bags: `hopper_sim plot BAG` and `bag recover` on it.

use std::path::Path;

use hopper_actuator::interfaces::messages::{state_messages, Header, JumpResult};
use hopper_actuator::params::actuator::ActuatorParams;
use hopper_actuator::record::cdr::to_cdr;
use hopper_actuator::record::{BagOptions, BagWriter, OfferedQos};
use hopper_actuator::scenario::actuator::JumpRequest;
use hopper_actuator::scenario::jump::simulate_with_baseline;
use hopper_actuator::sim::options::SimOptions;

/// Two jumps (40 mL at 92.3 bar, and no accumulator) at 2 kHz, as the node publishes them.
pub fn write_bag(dir: &Path) -> Vec<JumpResult> {
    let mut bag = BagWriter::create(dir, BagOptions::default()).unwrap();
    let q = [OfferedQos::reliable_volatile(1000)];
    let p = bag
        .add_topic(
            "/hopper_actuator/pressures",
            "hopper_actuator/msg/Pressures",
            &q,
        )
        .unwrap();
    let f = bag
        .add_topic("/hopper_actuator/flows", "hopper_actuator/msg/Flows", &q)
        .unwrap();
    let x = bag
        .add_topic(
            "/hopper_actuator/piston_state",
            "hopper_actuator/msg/PistonState",
            &q,
        )
        .unwrap();
    let r = bag
        .add_topic(
            "/hopper_actuator/jump_result",
            "hopper_actuator/msg/JumpResult",
            &[OfferedQos::reliable_transient_local(1)],
        )
        .unwrap();
    let mut t = 1_700_000_000_000_000_000u64;
    let mut results = Vec::new();
    for (id, params) in [
        (1, ActuatorParams::default()),
        (2, ActuatorParams::default().without_accumulator()),
    ] {
        let report =
            simulate_with_baseline(&params, &SimOptions::default().with_rate(2000.0)).unwrap();
        for s in &report.trace {
            let (mp, mf, mx) = state_messages(s, id, &Header::default());
            t += 500_000;
            bag.write(p, t, &to_cdr(&mp).unwrap()).unwrap();
            bag.write(f, t, &to_cdr(&mf).unwrap()).unwrap();
            bag.write(x, t, &to_cdr(&mx).unwrap()).unwrap();
        }
        // What the node publishes for a max-effort JumpCommand of one hop.
        let command = JumpRequest::new(0, 0.0, 1, false, 2000.0).unwrap();
        let result = JumpResult::of_hop(&report, 0, Some(&command), id, Header::default());
        bag.write(r, t, &to_cdr(&result).unwrap()).unwrap();
        results.push(result);
    }
    bag.finish().unwrap();
    results
}
