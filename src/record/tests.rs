use super::read::read_bag;
use super::*;

fn tmp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "hopper_record_{tag}_{}_{}",
        std::process::id(),
        now_ns()
    ));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn payload(k: u8, len: usize) -> Vec<u8> {
    let mut v = vec![0, 1, 0, 0];
    v.extend((0..len).map(|i| k.wrapping_add(i as u8)));
    v
}

#[test]
fn round_trip_counts_and_schemas() {
    let dir = tmp_dir("rt").join("bag");
    let mut bag = BagWriter::create(
        &dir,
        BagOptions {
            ros_distro: "kilted".into(),
            ..Default::default()
        },
    )
    .unwrap();
    let qos = [OfferedQos::reliable_volatile(1000)];
    let p = bag
        .add_topic(
            "/hopper_actuator/pressures",
            "hopper_actuator/msg/Pressures",
            &qos,
        )
        .unwrap();
    let f = bag
        .add_topic("/hopper_actuator/flows", "hopper_actuator/msg/Flows", &qos)
        .unwrap();
    let r = bag
        .add_topic(
            "/rosout",
            "rcl_interfaces/msg/Log",
            &[OfferedQos::reliable_transient_local(1)],
        )
        .unwrap();
    let _unused = bag
        .add_topic(
            "/hopper_actuator/jump",
            "hopper_actuator/msg/JumpCommand",
            &qos,
        )
        .unwrap();
    assert!(matches!(
        bag.add_topic("/rosout", "rcl_interfaces/msg/Log", &qos),
        Err(RecordError::DuplicateTopic(_))
    ));
    assert!(matches!(
        bag.add_topic("/x", "geometry_msgs/msg/Pose", &qos),
        Err(RecordError::UnknownType(_))
    ));

    let t0 = 1_700_000_000_000_000_000u64;
    let mut expect = Vec::new();
    for k in 0..2000u64 {
        let (ch, topic) = match k % 3 {
            0 => (p, "/hopper_actuator/pressures"),
            1 => (f, "/hopper_actuator/flows"),
            _ => (r, "/rosout"),
        };
        let data = payload(k as u8, 40 + (k % 7) as usize);
        bag.write(ch, t0 + k * 100_000, &data).unwrap();
        expect.push((topic, t0 + k * 100_000, data));
    }
    assert!(matches!(
        bag.write(99, t0, &[0, 1, 0, 0]),
        Err(RecordError::UnknownChannel(99))
    ));
    let info = bag.finish().unwrap();
    // Idempotent, and writes after finish are refused.
    assert_eq!(bag.finish().unwrap(), info);
    assert!(matches!(
        bag.write(p, t0, &[0, 1, 0, 0]),
        Err(RecordError::Finished(_))
    ));

    let read = read_bag(&dir).unwrap();
    assert_eq!(read.profile, "ros2");
    assert_eq!(read.info, info);
    assert_eq!(read.info.message_count, 2000);
    assert_eq!(
        read.info.relative_file_paths,
        vec!["bag_0.mcap".to_string()]
    );
    assert_eq!(read.info.starting_time.nanoseconds_since_epoch, t0);
    assert_eq!(read.info.duration.nanoseconds, 1999 * 100_000);
    let counts: Vec<(String, u64)> = read
        .info
        .topics_with_message_count
        .iter()
        .map(|t| (t.topic_metadata.name.clone(), t.message_count))
        .collect();
    assert_eq!(
        counts,
        vec![
            ("/hopper_actuator/pressures".into(), 667),
            ("/hopper_actuator/flows".into(), 667),
            ("/rosout".into(), 666),
            ("/hopper_actuator/jump".into(), 0),
        ]
    );
    // Every message back, in order, with its time and a per-channel sequence from 1.
    assert_eq!(read.messages.len(), expect.len());
    let mut seq: BTreeMap<String, u32> = BTreeMap::new();
    for (m, (topic, t, data)) in read.messages.iter().zip(&expect) {
        assert_eq!(
            (m.topic.as_str(), m.log_time, m.publish_time, &m.data),
            (*topic, *t, *t, data)
        );
        let s = seq.entry(m.topic.clone()).or_insert(0);
        *s += 1;
        assert_eq!(m.sequence, *s);
    }
    // Channels: cdr, QoS YAML and type hash; schemas ros2msg with nested definitions.
    assert_eq!(read.channels.len(), 4);
    for c in read.channels.values() {
        assert_eq!(c.message_encoding, "cdr");
        assert_eq!(c.schema_encoding, "ros2msg");
        assert!(
            c.metadata["offered_qos_profiles"].contains("reliability: reliable"),
            "{:?}",
            c.metadata
        );
        assert!(c.metadata["topic_type_hash"].starts_with("RIHS01_"));
        assert!(
            c.schema.contains("\nMSG: builtin_interfaces/Time\n"),
            "{}",
            c.schema
        );
    }
    let pressures = read
        .channels
        .values()
        .find(|c| c.topic == "/hopper_actuator/pressures")
        .unwrap();
    assert_eq!(pressures.type_name, "hopper_actuator/msg/Pressures");
    assert!(pressures.schema.contains("\nMSG: std_msgs/Header\n"));
    assert!(pressures.schema.contains("float64 chamber_a"));
    let rosout = read
        .channels
        .values()
        .find(|c| c.topic == "/rosout")
        .unwrap();
    assert!(rosout.metadata["offered_qos_profiles"].contains("durability: transient_local"));
    assert!(rosout.schema.contains("uint8 FATAL=50"));
    // The rosbag2 record carries the same metadata as metadata.yaml.
    let rec = &read.records["rosbag2"];
    assert_eq!(rec["ROS_DISTRO"], "kilted");
    let inner: BagInformation = serde_yaml_ng::from_str(&rec["serialized_metadata"]).unwrap();
    assert_eq!(inner, info);
    std::fs::remove_dir_all(dir.parent().unwrap()).unwrap();
}

#[test]
fn metadata_yaml_is_rosbag2_v9() {
    let dir = tmp_dir("meta");
    let mut bag = BagWriter::create(&dir, BagOptions::default()).unwrap();
    let ch = bag
        .add_topic(
            "/a",
            "hopper_actuator/msg/JumpResult",
            &[OfferedQos::reliable_transient_local(1)],
        )
        .unwrap();
    bag.write(ch, 5, &[0, 1, 0, 0, 9]).unwrap();
    bag.write(ch, 12, &[0, 1, 0, 0, 9]).unwrap();
    bag.finish().unwrap();
    let text = std::fs::read_to_string(dir.join("metadata.yaml")).unwrap();
    let v: serde_yaml_ng::Value = serde_yaml_ng::from_str(&text).unwrap();
    let b = &v["rosbag2_bagfile_information"];
    assert_eq!(b["version"].as_u64(), Some(9));
    assert_eq!(b["storage_identifier"].as_str(), Some("mcap"));
    assert_eq!(b["message_count"].as_u64(), Some(2));
    assert_eq!(b["duration"]["nanoseconds"].as_u64(), Some(7));
    assert_eq!(
        b["starting_time"]["nanoseconds_since_epoch"].as_u64(),
        Some(5)
    );
    assert_eq!(b["compression_mode"].as_str(), Some(""));
    assert_eq!(b["files"][0]["message_count"].as_u64(), Some(2));
    let t = &b["topics_with_message_count"][0];
    assert_eq!(t["message_count"].as_u64(), Some(2));
    let m = &t["topic_metadata"];
    assert_eq!(m["type"].as_str(), Some("hopper_actuator/msg/JumpResult"));
    assert_eq!(m["serialization_format"].as_str(), Some("cdr"));
    let q = &m["offered_qos_profiles"][0];
    assert_eq!(q["history"].as_str(), Some("keep_last"));
    assert_eq!(q["depth"].as_u64(), Some(1));
    assert_eq!(q["durability"].as_str(), Some("transient_local"));
    assert_eq!(q["deadline"]["sec"].as_u64(), Some(0));
    assert_eq!(
        m["type_description_hash"].as_str(),
        schemas::type_hash("hopper_actuator/msg/JumpResult")
            .ok()
            .as_deref()
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn empty_bag_is_readable() {
    let dir = tmp_dir("empty");
    let mut bag = BagWriter::create(&dir, BagOptions::default()).unwrap();
    bag.add_topic("/a", "hopper_actuator/msg/Flows", &[])
        .unwrap();
    drop(bag); // Drop finishes.
    let read = read_bag(&dir).unwrap();
    assert_eq!(read.info.message_count, 0);
    assert!(read.messages.is_empty());
    assert_eq!(read.channels.len(), 1);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn periodic_flush_leaves_a_recoverable_prefix() {
    let dir = tmp_dir("flush");
    let opts = BagOptions {
        flush_interval: Duration::ZERO,
        ..Default::default()
    };
    let mut bag = BagWriter::create(&dir, opts).unwrap();
    let ch = bag
        .add_topic("/a", "hopper_actuator/msg/Flows", &[])
        .unwrap();
    for k in 0..10 {
        bag.write(ch, 100 + k, &payload(1, 8)).unwrap();
    }
    // Without finish (a crash): metadata.yaml already counts what was flushed, and the
    // file holds those messages in closed chunks.
    let text = std::fs::read_to_string(dir.join("metadata.yaml")).unwrap();
    let meta: MetadataFile = serde_yaml_ng::from_str(&text).unwrap();
    assert_eq!(meta.rosbag2_bagfile_information.message_count, 10);
    let bytes = std::fs::read(bag.mcap_path()).unwrap();
    let n = mcap::read::LinearReader::new_with_options(
        &bytes,
        mcap::read::Options::IgnoreEndMagic.into(),
    )
    .unwrap()
    .filter_map(Result::ok)
    .filter(|r| matches!(r, mcap::records::Record::Chunk { .. }))
    .count();
    assert_eq!(n, 10);
    bag.finish().unwrap();
    assert_eq!(read_bag(&dir).unwrap().messages.len(), 10);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A due flush waits for the interval, however often it is asked for (the node asks at
/// every jump): each flush closes a chunk, which leaves an index entry in memory until
/// the bag closes. metadata.yaml counts what the last flush made durable.
#[test]
fn flush_if_due_waits_for_the_interval() {
    let flushed = |dir: &Path| {
        let text = std::fs::read_to_string(dir.join("metadata.yaml")).unwrap();
        let meta: MetadataFile = serde_yaml_ng::from_str(&text).unwrap();
        meta.rosbag2_bagfile_information.message_count
    };
    for (interval, durable) in [(Duration::from_secs(3600), 0), (Duration::ZERO, 10)] {
        let dir = tmp_dir("due");
        let opts = BagOptions {
            flush_interval: interval,
            ..Default::default()
        };
        let mut bag = BagWriter::create(&dir, opts).unwrap();
        let ch = bag
            .add_topic("/a", "hopper_actuator/msg/Flows", &[])
            .unwrap();
        for k in 0..10 {
            bag.write(ch, 100 + k, &payload(1, 8)).unwrap();
            bag.flush_if_due().unwrap();
        }
        assert_eq!(flushed(&dir), durable, "interval {interval:?}");
        bag.flush().unwrap();
        assert_eq!(flushed(&dir), 10);
        bag.finish().unwrap();
        assert_eq!(read_bag(&dir).unwrap().messages.len(), 10);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

#[test]
fn refusals_are_errors_not_panics() {
    // Under a file, and in /proc: cannot create.
    let dir = tmp_dir("file");
    std::fs::write(&dir, b"x").unwrap();
    assert!(matches!(
        BagWriter::create(&dir.join("bag"), BagOptions::default()),
        Err(RecordError::CreateDir { .. })
    ));
    std::fs::remove_file(&dir).unwrap();
    assert!(
        BagWriter::create(Path::new("/proc/hopper_no_such_bag"), BagOptions::default()).is_err()
    );
    // A directory with files in it is not overwritten.
    let dir = tmp_dir("busy");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("other"), b"x").unwrap();
    assert!(matches!(
        BagWriter::create(&dir, BagOptions::default()),
        Err(RecordError::NotEmpty(_))
    ));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn full_disk_stops_the_bag_with_an_error() {
    let Ok(full) = File::options().write(true).open("/dev/full") else {
        return; // no /dev/full on this system
    };
    let dir = tmp_dir("full");
    std::fs::create_dir_all(&dir).unwrap();
    let mut bag =
        BagWriter::with_file(&dir, "full_0.mcap".into(), full, BagOptions::default()).unwrap();
    let big = payload(0, 64 * 1024);
    // The first write that reaches the disk fails: adding the topic (the writer seeks,
    // which flushes) or a message.
    let (ch, first_err) = match bag.add_topic("/a", "hopper_actuator/msg/Flows", &[]) {
        Err(e) => (1, Some(e)),
        Ok(ch) => (ch, (0..100).find_map(|k| bag.write(ch, k, &big).err())),
    };
    let e = first_err.expect("writes to /dev/full must fail");
    assert!(e.to_string().contains("full_0.mcap"), "{e}");
    assert!(bag.failure().is_some());
    assert!(matches!(
        bag.write(ch, 1, &big),
        Err(RecordError::Failed { .. })
    ));
    assert!(matches!(bag.finish(), Err(RecordError::Failed { .. })));
    drop(bag);
    std::fs::remove_dir_all(&dir).unwrap();
}
