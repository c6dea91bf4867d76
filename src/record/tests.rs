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
    // The path and the OS's own words, not only the mcap crate's "I/O error".
    assert!(e.to_string().contains("full_0.mcap"), "{e}");
    assert!(
        e.to_string()
            .contains("No space left on device (os error 28)"),
        "{e}"
    );
    assert!(bag.failure().is_some());
    assert!(matches!(
        bag.write(ch, 1, &big),
        Err(RecordError::Failed { .. })
    ));
    assert!(matches!(bag.finish(), Err(RecordError::Failed { .. })));
    drop(bag);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The bag directory as a killed process leaves it: what the OS has of its files (the
/// writer's buffer is lost with the process).
fn killed_copy(from: &Path, tag: &str) -> PathBuf {
    let to = tmp_dir(tag).join(from.file_name().unwrap());
    std::fs::create_dir_all(&to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        std::fs::copy(e.path(), to.join(e.file_name())).unwrap();
    }
    to
}

/// Messages a streaming reader gets from a file that may be cut short (as `mcap
/// recover` reads it): those in complete records, up to the first broken one.
fn streamed(path: &Path) -> u64 {
    let bytes = std::fs::read(path).unwrap();
    let Ok(records) = mcap::read::ChunkFlattener::new_with_options(
        &bytes,
        mcap::read::Options::IgnoreEndMagic.into(),
    ) else {
        return 0;
    };
    records
        .map_while(Result::ok)
        .filter(|r| matches!(r, mcap::records::Record::Message { .. }))
        .count() as u64
}

fn flows_bag(dir: &Path, opts: BagOptions) -> (BagWriter, u16) {
    let mut bag = BagWriter::create(dir, opts).unwrap();
    let ch = bag
        .add_topic(
            "/a",
            "hopper_actuator/msg/Flows",
            &[OfferedQos::reliable_volatile(10)],
        )
        .unwrap();
    (bag, ch)
}

/// What the node does at a JumpResult: everything written so far is in closed chunks in
/// the file before flush returns, so a killed writer loses none of it; what came after
/// the last flush may be lost. Recovery then gives every reader exactly the flushed part.
#[test]
fn flush_is_durable_and_recover_finishes_a_killed_bag() {
    let dir = tmp_dir("kill").join("run");
    let opts = BagOptions {
        flush_interval: Duration::from_secs(3600),
        ..Default::default()
    };
    let (mut bag, ch) = flows_bag(&dir, opts);
    for k in 0..300u64 {
        bag.write(ch, 1_000 + k, &payload(k as u8, 100)).unwrap();
    }
    bag.flush().unwrap();
    // After the "answer": 200 more, unflushed (in the buffer and an open chunk).
    for k in 300..500u64 {
        bag.write(ch, 1_000 + k, &payload(k as u8, 100)).unwrap();
    }
    let killed = killed_copy(&dir, "kill_copy");
    let file = killed.join("run_0.mcap");
    assert_eq!(streamed(&file), 300);
    assert!(!recover::is_finished(&file).unwrap());
    // metadata.yaml, rewritten at the flush, says the same.
    let meta: MetadataFile =
        serde_yaml_ng::from_str(&std::fs::read_to_string(killed.join("metadata.yaml")).unwrap())
            .unwrap();
    assert_eq!(meta.rosbag2_bagfile_information.message_count, 300);
    // A seeking reader needs the summary, which the killed file lacks.
    assert!(mcap::Summary::read(&std::fs::read(&file).unwrap()).is_err());

    let r = recover::recover(&killed).unwrap();
    assert!(r.repaired());
    assert_eq!(r.info.message_count, 300);
    assert_eq!(r.files[0].messages, 300);
    assert!(recover::is_finished(&file).unwrap());
    let bytes = std::fs::read(&file).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let stats = summary.stats.unwrap();
    assert_eq!(stats.message_count, 300);
    assert!(!summary.chunk_indexes.is_empty());
    // Every message in order, with its time, sequence and bytes; the channel's QoS and
    // hash in metadata.yaml as the writer had them.
    let read = read_bag(&killed).unwrap();
    assert_eq!(read.messages.len(), 300);
    for (k, m) in read.messages.iter().enumerate() {
        assert_eq!(
            (m.log_time, m.sequence, &m.data),
            (1_000 + k as u64, k as u32 + 1, &payload(k as u8, 100))
        );
    }
    let t = &read.info.topics_with_message_count[0];
    assert_eq!(
        (t.topic_metadata.name.as_str(), t.message_count),
        ("/a", 300)
    );
    assert_eq!(
        t.topic_metadata.offered_qos_profiles,
        vec![OfferedQos::reliable_volatile(10).to_yaml()]
    );
    assert!(t
        .topic_metadata
        .type_description_hash
        .starts_with("RIHS01_"));
    assert_eq!(read.info.starting_time.nanoseconds_since_epoch, 1_000);
    assert_eq!(read.info.duration.nanoseconds, 299);
    assert_eq!(read.records["rosbag2"]["ROS_DISTRO"], read.info.ros_distro);
    // Again: nothing to do, the same bag.
    let again = recover::recover(&killed).unwrap();
    assert!(!again.repaired());
    assert_eq!(again.info, r.info);
    assert_eq!(std::fs::read(&file).unwrap(), bytes);
    bag.finish().unwrap();
    assert_eq!(read_bag(&dir).unwrap().messages.len(), 500);
    std::fs::remove_dir_all(dir.parent().unwrap()).unwrap();
    std::fs::remove_dir_all(killed.parent().unwrap()).unwrap();
}

/// Killed before any message, or with the file cut inside its first records: a valid,
/// empty bag (with the topics it knew).
#[test]
fn recover_an_empty_or_cut_file() {
    let dir = tmp_dir("kill_empty").join("e");
    let (bag, _) = flows_bag(&dir, BagOptions::default());
    let killed = killed_copy(&dir, "kill_empty_copy");
    drop(bag);
    let r = recover::recover(&killed).unwrap();
    assert_eq!(r.info.message_count, 0);
    let read = read_bag(&killed).unwrap();
    assert!(read.messages.is_empty());
    // A file cut 10 bytes in: no records at all.
    let f = killed.join("e_0.mcap");
    let bytes = std::fs::read(&f).unwrap();
    std::fs::write(&f, &bytes[..10]).unwrap();
    let r = recover::recover(&killed).unwrap();
    assert_eq!((r.info.message_count, r.files[0].was_finished), (0, false));
    assert!(read_bag(&killed).unwrap().messages.is_empty());
    assert!(recover::recover(&killed.join("nope")).is_err());
    std::fs::remove_dir_all(dir.parent().unwrap()).unwrap();
    std::fs::remove_dir_all(killed.parent().unwrap()).unwrap();
}

/// rosbag2's splitting: a new `<name>_<n>.mcap` once the file reaches max_bag_size, or a
/// message is more than max_bag_duration after the file's first; all in one
/// metadata.yaml, every file finished on its own.
#[test]
fn split_by_size_and_duration() {
    // Duration: 10 ns, a message every 4 ns: 3 per file (12 - 0 > 10 opens the next).
    let dir = tmp_dir("split_t").join("d");
    let (mut bag, ch) = flows_bag(
        &dir,
        BagOptions {
            max_bag_duration: Duration::from_nanos(10),
            ..Default::default()
        },
    );
    for k in 0..30u64 {
        bag.write(ch, k * 4, &payload(k as u8, 16)).unwrap();
    }
    let info = bag.finish().unwrap();
    let names: Vec<String> = (0..10).map(|n| format!("d_{n}.mcap")).collect();
    assert_eq!(info.relative_file_paths, names);
    assert!(info.files.iter().all(|f| f.message_count == 3));
    assert_eq!(info.files[1].starting_time.nanoseconds_since_epoch, 12);
    assert_eq!(info.files[1].duration.nanoseconds, 8);
    for n in &names {
        let bytes = std::fs::read(dir.join(n)).unwrap();
        let s = mcap::Summary::read(&bytes).unwrap().unwrap();
        assert_eq!(s.stats.unwrap().message_count, 3);
        // Each file has the channel and schema of its own.
        assert_eq!(s.channels.len(), 1);
    }
    let read = read_bag(&dir).unwrap();
    assert_eq!(read.info, info);
    let seq: Vec<u32> = read.messages.iter().map(|m| m.sequence).collect();
    assert_eq!(seq, (1..=30).collect::<Vec<_>>());

    // Size: 64 kB files, flushed every 10 messages of 1 kB (the size counts what the
    // file was handed, buffered or not).
    let dir2 = tmp_dir("split_s").join("s");
    let (mut bag, ch) = flows_bag(
        &dir2,
        BagOptions {
            max_bag_size: 64 * 1024,
            ..Default::default()
        },
    );
    for k in 0..500u64 {
        bag.write(ch, k, &payload(k as u8, 1000)).unwrap();
        if k % 10 == 9 {
            bag.flush().unwrap();
        }
    }
    let info = bag.finish().unwrap();
    let files = info.files.len();
    assert!((7..=9).contains(&files), "{files} files");
    for f in &info.files[..files - 1] {
        let size = std::fs::metadata(dir2.join(&f.path)).unwrap().len();
        // At most one message (and the summary) past the limit.
        assert!((64 * 1024..80 * 1024).contains(&size), "{}: {size}", f.path);
    }
    assert_eq!(info.files.iter().map(|f| f.message_count).sum::<u64>(), 500);
    assert_eq!(read_bag(&dir2).unwrap().messages.len(), 500);

    // Killed in its second file: the first is kept as it is, the second recovered.
    let dir3 = tmp_dir("split_k").join("k");
    let (mut bag, ch) = flows_bag(
        &dir3,
        BagOptions {
            max_bag_duration: Duration::from_nanos(10),
            ..Default::default()
        },
    );
    for k in 0..5u64 {
        bag.write(ch, k * 4, &payload(k as u8, 16)).unwrap();
    }
    bag.flush().unwrap();
    let killed = killed_copy(&dir3, "split_k_copy");
    let r = recover::recover(&killed).unwrap();
    assert_eq!(
        r.files
            .iter()
            .map(|f| (f.name.as_str(), f.was_finished, f.messages))
            .collect::<Vec<_>>(),
        [("k_0.mcap", true, 3), ("k_1.mcap", false, 2)]
    );
    assert_eq!(read_bag(&killed).unwrap().messages.len(), 5);
    drop(bag);
    for d in [&dir, &dir2, &dir3, &killed] {
        std::fs::remove_dir_all(d.parent().unwrap()).unwrap();
    }
}
