//! Recorder throughput: messages per second into a rosbag2 MCAP bag, as the node writes
//! them during a jump (three state messages per sample). At state_rate_hz 10 kHz the node
//! needs 30 000 messages/s; these report how far above that the recorder is.
//!
//! The node also flushes the bag at every JumpResult (closes the chunk, hands it to the
//! OS, rewrites metadata.yaml), so an answered jump survives a killed node; the
//! `*_flush_per_jump` cases measure that cost with the default jump's 74 samples per
//! jump, without and with `record.sync` (fsync at every flush).
//!
//! `cargo bench --bench recorder`

use std::path::PathBuf;

use criterion::{criterion_group, criterion_main, BatchSize, Criterion, Throughput};
use hopper_actuator::interfaces::messages::{state_messages, Header};
use hopper_actuator::params::actuator::ActuatorParams;
use hopper_actuator::record::cdr::to_cdr;
use hopper_actuator::record::{BagOptions, BagWriter, OfferedQos};
use hopper_actuator::scenario::jump::simulate_with_baseline;
use hopper_actuator::sim::options::SimOptions;

const SAMPLES: usize = 1000;

fn bag_dir(k: u64) -> PathBuf {
    std::env::temp_dir().join(format!("hopper_bench_recorder_{}_{k}", std::process::id()))
}

/// Finishes (fsync) and removes the bag when dropped, outside the timed routine.
struct Done(BagWriter);

impl Drop for Done {
    fn drop(&mut self) {
        self.0.finish().expect("bag finishes");
        let _ = std::fs::remove_dir_all(self.0.dir());
    }
}

/// Samples per jump of the node's default jump at 1 kHz (a JumpResult's sample_count).
const JUMP_SAMPLES: usize = 74;

fn open(k: u64) -> (BagWriter, [u16; 3]) {
    open_with(k, BagOptions::default())
}

fn open_with(k: u64, options: BagOptions) -> (BagWriter, [u16; 3]) {
    let dir = bag_dir(k);
    let _ = std::fs::remove_dir_all(&dir);
    let mut bag = BagWriter::create(&dir, options).expect("temp dir is writable");
    let q = [OfferedQos::reliable_volatile(1000)];
    let ch = [
        bag.add_topic(
            "/hopper_actuator/pressures",
            "hopper_actuator/msg/Pressures",
            &q,
        )
        .unwrap(),
        bag.add_topic("/hopper_actuator/flows", "hopper_actuator/msg/Flows", &q)
            .unwrap(),
        bag.add_topic(
            "/hopper_actuator/piston_state",
            "hopper_actuator/msg/PistonState",
            &q,
        )
        .unwrap(),
    ];
    (bag, ch)
}

fn bench(c: &mut Criterion) {
    // 1000 real samples of the paper's jump, as the node publishes them.
    let report = simulate_with_baseline(
        &ActuatorParams::default(),
        &SimOptions::default().with_rate(10_000.0),
    )
    .expect("the paper's jump simulates");
    let header = Header::now("hopper_actuator");
    let msgs: Vec<_> = report
        .trace
        .iter()
        .cycle()
        .take(SAMPLES)
        .map(|s| state_messages(s, 1, &header))
        .collect();
    let bytes: Vec<[Vec<u8>; 3]> = msgs
        .iter()
        .map(|(p, f, x)| [to_cdr(p).unwrap(), to_cdr(f).unwrap(), to_cdr(x).unwrap()])
        .collect();

    let mut g = c.benchmark_group("recorder");
    g.throughput(Throughput::Elements(3 * SAMPLES as u64));
    let mut k = 0u64;
    // Writes only: pre-serialized messages into an open bag.
    g.bench_function("write_3x1000_msgs", |b| {
        b.iter_batched(
            || {
                k += 1;
                open(k)
            },
            |(mut bag, ch)| {
                for (i, m) in bytes.iter().enumerate() {
                    let t = 1_700_000_000_000_000_000 + i as u64 * 100_000;
                    for (c, data) in ch.iter().zip(m) {
                        bag.write(*c, t, data).unwrap();
                    }
                }
                Done(bag)
            },
            BatchSize::PerIteration,
        )
    });
    // What the node does per sample: serialize the three messages, then write them.
    g.bench_function("serialize_and_write_3x1000_msgs", |b| {
        b.iter_batched(
            || {
                k += 1;
                open(k)
            },
            |(mut bag, ch)| {
                for (i, (p, f, x)) in msgs.iter().enumerate() {
                    let t = 1_700_000_000_000_000_000 + i as u64 * 100_000;
                    bag.write(ch[0], t, &to_cdr(p).unwrap()).unwrap();
                    bag.write(ch[1], t, &to_cdr(f).unwrap()).unwrap();
                    bag.write(ch[2], t, &to_cdr(x).unwrap()).unwrap();
                }
                Done(bag)
            },
            BatchSize::PerIteration,
        )
    });
    // As the node writes a jump: its samples, then a flush at its JumpResult.
    for (name, sync) in [
        ("write_3x1000_msgs_flush_per_jump", false),
        ("write_3x1000_msgs_flush_per_jump_sync", true),
    ] {
        g.bench_function(name, |b| {
            b.iter_batched(
                || {
                    k += 1;
                    open_with(
                        k,
                        BagOptions {
                            sync,
                            ..BagOptions::default()
                        },
                    )
                },
                |(mut bag, ch)| {
                    for (i, m) in bytes.iter().enumerate() {
                        let t = 1_700_000_000_000_000_000 + i as u64 * 100_000;
                        for (c, data) in ch.iter().zip(m) {
                            bag.write(*c, t, data).unwrap();
                        }
                        if i % JUMP_SAMPLES == JUMP_SAMPLES - 1 {
                            bag.flush().unwrap();
                        }
                    }
                    Done(bag)
                },
                BatchSize::PerIteration,
            )
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
