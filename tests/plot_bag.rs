//! `hopper_sim plot BAG_DIR`: a bag written the way the node records (BagWriter + the
//! node's messages in CDR) is read back and drawn, one line per jump.
#![cfg(feature = "ros")]

mod common;
use common::accuracy::within;

use std::path::{Path, PathBuf};
use std::process::Command;

use hopper_actuator::interfaces::messages::{Header, JumpResult};
use hopper_actuator::output::bag_jumps::recorded_jumps;
use hopper_actuator::params::actuator::ActuatorParams;
use hopper_actuator::record::cdr::{from_cdr, to_cdr};
use hopper_actuator::record::read::read_bag;
use hopper_actuator::record::{BagOptions, BagWriter, OfferedQos};
use hopper_actuator::sim::options::SimOptions;

fn tmp(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("hopper_plot_bag_{tag}_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// `hopper_sim plot BAG --out OUT`.
fn plot_cmd(bag: &Path, out: &Path) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_hopper_sim"))
        .args([
            "plot",
            bag.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap()
}

#[test]
fn recorded_jumps_decode_to_what_was_written() {
    let dir = tmp("decode");
    let results = common::bag::write_bag(&dir);
    let bag = read_bag(&dir).unwrap();
    let jumps = recorded_jumps(&bag).unwrap();
    assert_eq!(jumps.len(), 2);
    for (j, r) in jumps.iter().zip(&results) {
        assert_eq!(j.results, vec![r.clone()]);
        assert_eq!(j.pressures.len() as u32, r.sample_count);
        let s = j.series();
        assert_eq!(s.time.len() as u32, r.sample_count);
        assert_eq!(s.takeoff, Some((r.separation_time, r.takeoff_velocity)));
    }
    assert_eq!(jumps[0].label(), "jump 1: 40 mL at 92.3 bar");
    assert_eq!(jumps[1].label(), "jump 2: no accumulator");
    assert_eq!(
        jumps[0].supply_pressure(),
        Some(ActuatorParams::default().supply_pressure)
    );
    let first: JumpResult =
        from_cdr(&bag.on("/hopper_actuator/jump_result").next().unwrap().data).unwrap();
    assert_eq!(&first, &results[0]);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn plot_subcommand_draws_a_bag() {
    let dir = tmp("plot");
    common::bag::write_bag(&dir.join("bag"));
    let out = dir.join("figs");
    let run = plot_cmd(&dir.join("bag"), &out);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "{stderr}");
    let files: Vec<PathBuf> = String::from_utf8_lossy(&run.stdout)
        .lines()
        .map(PathBuf::from)
        .collect();
    let names: Vec<&str> = files
        .iter()
        .map(|f| f.file_name().unwrap().to_str().unwrap())
        .collect();
    assert_eq!(
        names,
        [
            "fig4_flow_vs_pressure.png",
            "fig6_load_velocity.png",
            "fig7_flows.png",
            "fig8_power.png"
        ]
    );
    for f in &files {
        let bytes = std::fs::read(f).unwrap();
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
        assert!(
            bytes.len() > 10_000,
            "{} is {} bytes",
            f.display(),
            bytes.len()
        );
    }
    assert!(
        stderr.contains("jump 1: 40 mL at 92.3 bar") && stderr.contains("jump 2: no accumulator"),
        "{stderr}"
    );

    // Not a bag: a clear error, exit 1.
    let run = plot_cmd(&dir.join("figs"), &out);
    assert_eq!(run.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&run.stderr).contains("metadata.yaml"));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A hop sequence of the vertical leg on the compressible model, recorded as the node
/// publishes it: the plot adds its hop cycle, whose series match the simulated trace.
#[test]
fn hop_sequence_bag_gets_its_hop_cycle() {
    use hopper_actuator::interfaces::messages::state_messages;
    use hopper_actuator::params::leg::{LegParams, Orientation};
    use hopper_actuator::scenario::hop::simulate_hops;
    use hopper_actuator::sim::leg::Target;
    use hopper_actuator::sim::outcome::Phase;
    let dir = tmp("hops");
    let p = ActuatorParams {
        fidelity: hopper_actuator::params::fidelity::FidelityParams::compressible(),
        ..ActuatorParams::default()
    };
    let leg = LegParams {
        orientation: Orientation::Vertical,
        ..LegParams::default()
    };
    let run = simulate_hops(
        &p,
        &leg,
        Target::MaxEffort,
        3,
        &SimOptions::default().with_rate(1000.0),
    )
    .unwrap();
    {
        let mut bag = BagWriter::create(&dir.join("bag"), BagOptions::default()).unwrap();
        let q = [OfferedQos::reliable_volatile(1000)];
        let topics = [
            ("pressures", "Pressures"),
            ("flows", "Flows"),
            ("piston_state", "PistonState"),
        ]
        .map(|(t, m)| {
            bag.add_topic(
                &format!("/hopper_actuator/{t}"),
                &format!("hopper_actuator/msg/{m}"),
                &q,
            )
            .unwrap()
        });
        for (k, s) in run.trace.iter().enumerate() {
            let (mp, mf, mx) = state_messages(s, 1, &Header::default());
            let t = 1_000_000 * k as u64;
            bag.write(topics[0], t, &to_cdr(&mp).unwrap()).unwrap();
            bag.write(topics[1], t, &to_cdr(&mf).unwrap()).unwrap();
            bag.write(topics[2], t, &to_cdr(&mx).unwrap()).unwrap();
        }
        bag.finish().unwrap();
    }
    let jumps = recorded_jumps(&read_bag(&dir.join("bag")).unwrap()).unwrap();
    let h = jumps[0]
        .hop_series()
        .expect("a hop sequence has flight phases");
    assert_eq!(h.time.len(), run.trace.len());
    let flights = h.flights();
    assert_eq!(flights.len(), 3);
    // Flight runs from takeoff to touchdown, to the 1 ms sampling: in sample intervals.
    let (mut start, mut end): (f64, f64) = (0.0, 0.0);
    for (f, hop) in flights.iter().zip(&run.hops) {
        start = start.max((f.0 - hop.takeoff_time).abs() / 1e-3);
        end = end.max((f.1 - hop.touchdown_time.unwrap()).abs() / 1e-3);
    }
    within("flights' start against the takeoffs (samples)", start, 1.0);
    within("flights' end against the touchdowns (samples)", end, 1.0);
    for (k, s) in run.trace.iter().enumerate() {
        assert_eq!(h.body_height[k], s.height);
        assert_eq!(h.foot_height[k], s.height - s.sample.position);
        assert_eq!(h.flight[k], s.phase == Phase::Flight);
    }
    let out = dir.join("figs");
    let cmd = plot_cmd(&dir.join("bag"), &out);
    assert!(
        cmd.status.success(),
        "{}",
        String::from_utf8_lossy(&cmd.stderr)
    );
    let stdout = String::from_utf8_lossy(&cmd.stdout);
    for name in ["hop_cycle_jump1.png", "leg_poses_jump1.png"] {
        assert!(stdout.lines().any(|l| l.ends_with(name)), "{stdout}");
        let bytes = std::fs::read(out.join(name)).unwrap();
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
        assert!(bytes.len() > 20_000, "{name}: {} bytes", bytes.len());
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
