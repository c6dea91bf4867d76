"""The node's built-in rosbag2 recorder (`record.path`), checked with two independent
readers: rosbags' AnyReader (types from the bag's own definitions) and the mcap package
with mcap_ros2's decoder. Uses the node fixtures of conftest.py.
"""

import dataclasses
import os
import shutil
import signal
import subprocess
import threading
import time
from pathlib import Path

import pytest
from conftest import require

# Not pytest.importorskip: under HOPPER_REQUIRE_ROS a missing module fails the run.
PIP = "pip install -r launch_scripts/ros-requirements.txt (bash launch_scripts/setup_ros_env.sh)"
yaml = require("yaml", PIP)
AnyReader = require("rosbags.highlevel", PIP).AnyReader
mcap_reader = require("mcap.reader", PIP)
DecoderFactory = require("mcap_ros2.decoder", PIP).DecoderFactory
require("rclpy")

from conftest import sim_jump  # noqa: E402
from rcl_interfaces.msg import Log  # noqa: E402
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402

NS = "/hopper_actuator"
TOPIC_TYPES = {
    f"{NS}/jump": "hopper_actuator/msg/JumpCommand",
    f"{NS}/pressures": "hopper_actuator/msg/Pressures",
    f"{NS}/flows": "hopper_actuator/msg/Flows",
    f"{NS}/piston_state": "hopper_actuator/msg/PistonState",
    f"{NS}/jump_result": "hopper_actuator/msg/JumpResult",
    "/rosout": "rcl_interfaces/msg/Log",
    "/joint_states": "sensor_msgs/msg/JointState",
    "/tf": "tf2_msgs/msg/TFMessage",
    "/robot_description": "std_msgs/msg/String",
}
ROSOUT_QOS = QoSProfile(
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
    history=HistoryPolicy.KEEP_LAST,
    depth=1000,
)


def as_plain(msg):
    """An rclpy message, a rosbags dataclass or an mcap_ros2 object as nested dicts
    (sequences of messages, e.g. TFMessage.transforms, as lists of them)."""
    if isinstance(msg, (list, tuple)):
        return [as_plain(m) for m in msg]
    if hasattr(msg, "get_fields_and_field_types"):
        names = list(msg.get_fields_and_field_types())
    elif dataclasses.is_dataclass(msg):
        names = [f.name for f in dataclasses.fields(msg)]
    elif hasattr(type(msg), "__slots__") and not isinstance(msg, (str, bytes)):
        names = list(type(msg).__slots__)
    else:
        return msg
    # Fields only: not the readers' type tags (__msgtype__) or constants (UPPER_CASE).
    return {n: as_plain(getattr(msg, n)) for n in names if not n.startswith("__") and not n.isupper()}


def read_metadata(bag):
    return yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]


def read_rosbags(bag):
    """{topic: [(log_time, msg dict)]} and the connections' types, with AnyReader's own
    typestore filled from the bag's definitions."""
    out = {}
    types = {}
    with AnyReader([bag]) as reader:
        for c in reader.connections:
            types[c.topic] = c.msgtype
        for conn, t, raw in reader.messages():
            out.setdefault(conn.topic, []).append((t, as_plain(reader.deserialize(raw, conn.msgtype))))
    return out, types


def read_mcap(bag):
    """{topic: [(log_time, publish_time, sequence, msg dict)]}, schema names and encodings,
    and the summary's per-topic counts."""
    (mcap_file,) = sorted(bag.glob("*.mcap"))
    out = {}
    schemas = {}
    with mcap_file.open("rb") as f:
        reader = mcap_reader.make_reader(f, decoder_factories=[DecoderFactory()])
        header = reader.get_header()
        summary = reader.get_summary()
        for schema, channel, message, decoded in reader.iter_decoded_messages(log_time_order=False):
            schemas[channel.topic] = (schema.name, schema.encoding, channel.message_encoding)
            out.setdefault(channel.topic, []).append(
                (message.log_time, message.publish_time, message.sequence, as_plain(decoded))
            )
        by_id = {c.id: c.topic for c in summary.channels.values()}
        counts = {by_id[i]: n for i, n in summary.statistics.channel_message_counts.items()}
        records = {m.name: m.metadata for m in reader.iter_metadata()}
    return out, schemas, counts, header.profile, records


def check_bag(bag):
    """Both readers open the bag, agree with each other and with metadata.yaml; returns
    {topic: [msg dict]} in file order."""
    meta = read_metadata(bag)
    assert meta["version"] == 9 and meta["storage_identifier"] == "mcap"
    meta_counts = {t["topic_metadata"]["name"]: t["message_count"] for t in meta["topics_with_message_count"]}
    for t in meta["topics_with_message_count"]:
        tm = t["topic_metadata"]
        assert tm["type"] == TOPIC_TYPES[tm["name"]]
        assert tm["serialization_format"] == "cdr"
        assert tm["type_description_hash"].startswith("RIHS01_")
        assert tm["offered_qos_profiles"][0]["reliability"] == "reliable"
    assert set(meta_counts) == set(TOPIC_TYPES)

    rb, rb_types = read_rosbags(bag)
    mc, schemas, summary_counts, profile, records = read_mcap(bag)
    assert profile == "ros2"
    assert records["rosbag2"]["ROS_DISTRO"] == meta["ros_distro"]
    assert yaml.safe_load(records["rosbag2"]["serialized_metadata"])["message_count"] == meta["message_count"]
    assert rb_types == {t: TOPIC_TYPES[t] for t in rb_types}
    for topic, (name, enc, msg_enc) in schemas.items():
        assert (name, enc, msg_enc) == (TOPIC_TYPES[topic], "ros2msg", "cdr")

    total = 0
    for topic, n in meta_counts.items():
        assert len(rb.get(topic, [])) == n, topic
        assert len(mc.get(topic, [])) == n, topic
        assert summary_counts.get(topic, 0) == n, topic
        total += n
        # Same values from both readers; times monotonic; publish = log time; sequence 1..n.
        for (t1, m1), (t2, p2, seq, m2) in zip(rb.get(topic, []), mc.get(topic, [])):
            assert t1 == t2 == p2
            assert m1 == m2
        seqs = [s for _, _, s, _ in mc.get(topic, [])]
        assert seqs == list(range(1, n + 1))
    assert total == meta["message_count"]
    times = [t for msgs in mc.values() for t, *_ in msgs]
    file_order = []
    (mcap_file,) = sorted(bag.glob("*.mcap"))
    with mcap_file.open("rb") as f:
        for _, _, message in mcap_reader.make_reader(f).iter_messages(log_time_order=False):
            file_order.append(message.log_time)
    assert file_order == sorted(file_order), "log times step back in file order"
    if times:
        assert meta["starting_time"]["nanoseconds_since_epoch"] == min(times)
        assert meta["duration"]["nanoseconds"] == max(times) - min(times)
    return {topic: [m for _, m in rb.get(topic, [])] for topic in TOPIC_TYPES}


@pytest.fixture
def rosout(ros):
    """Collects /rosout lines of the hopper node; created before the node starts."""
    node = ros.new_node("hopper_rosout")
    lines = []
    lock = threading.Lock()

    def cb(msg):
        if msg.name == "hopper_actuator":
            with lock:
                lines.append(msg)

    node.create_subscription(Log, "/rosout", cb, ROSOUT_QOS)

    def snapshot():
        with lock:
            return list(lines)

    yield snapshot
    ros.remove_node(node)


def test_bag_holds_everything_published(start_node, tmp_path, rosout):
    bag = tmp_path / "run"
    h = start_node("-p", f"record.path:={bag}", "-p", "real_time_factor:=0.0")
    first = h.jump()
    second = h.jump()
    results = [first[0], second[0]]
    code, err = h.stop()
    assert code == 0, err
    assert (bag / "metadata.yaml").exists(), err

    msgs = check_bag(bag)
    # Two commands, two results, and exactly the samples each result counts.
    assert len(msgs[f"{NS}/jump"]) == 2
    bag_results = msgs[f"{NS}/jump_result"]
    assert [r["jump_id"] for r in bag_results] == [1, 2]
    assert bag_results == [as_plain(r) for r in results]
    for k, (result, pressures, flows, piston) in enumerate((first, second)):
        assert result.success
        n = result.sample_count
        for topic, received in (("pressures", pressures), ("flows", flows), ("piston_state", piston)):
            in_bag = [m for m in msgs[f"{NS}/{topic}"] if m["jump_id"] == result.jump_id]
            assert len(in_bag) == n
            # Every value as the rclpy subscriber received it, header stamps included.
            assert in_bag == [as_plain(m) for m in received]
    # The result against the simulator.
    # The same core: the same numbers bit for bit (measured difference 0; was rel 1e-9,
    # and 1e-3 for peak_power).
    sim = sim_jump()  # fails if hopper_sim is not built
    r = bag_results[0]
    for key in ("takeoff_velocity", "kinetic_energy", "separation_time", "work_amplification", "peak_power"):
        assert r[key] == sim[key], (key, r[key], sim[key])
    assert r["end_reason"] == sim["end_reason"]
    # The node's own rosout lines: those rclpy saw are in the bag (plus earlier ones).
    in_bag = [m["msg"] for m in msgs["/rosout"]]
    assert any(bag_results[1]["message"] in line for line in in_bag)
    seen = [m.msg for m in rosout()]
    assert seen, "no rosout line from the node"
    missing = [line for line in seen if line not in in_bag]
    # The shutdown line may be published after the bag closed; nothing else.
    assert all("shutting down" in line or "bag" in line for line in missing), missing
    # The robot topics: the URDF once, first; a joint state and its transforms together,
    # at the jumps' poses (decimated to joint_state_rate_hz) or, between jumps, held at
    # the last one (at rest before the first).
    (desc,) = msgs["/robot_description"]
    assert '<joint name="leg_extension" type="prismatic">' in desc["data"]
    joints, tfs = msgs["/joint_states"], msgs["/tf"]
    assert len(joints) == len(tfs) >= 2 * 7, (len(joints), len(tfs))
    poses = {0.0} | {m["position"] for m in msgs[f"{NS}/piston_state"]}
    for j, tf in zip(joints, tfs):
        (x,) = j["position"]
        assert x in poses, x
        base, foot = (t["transform"]["translation"]["z"] for t in tf["transforms"])
        assert foot == -(0.2 + x)
    last = [m for m in msgs[f"{NS}/piston_state"] if m["jump_id"] == 1][-1]
    assert any(j["position"][0] == last["position"] for j in joints)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_signal_mid_jump_leaves_a_complete_bag(start_node, tmp_path, sig):
    bag = tmp_path / "cut"
    h = start_node("-p", f"record.path:={bag}", "-p", "real_time_factor:=1.0")
    h.send()
    time.sleep(0.03)
    received = len(h.pressures)
    code, err = h.stop(sig)
    assert code == 0, err
    msgs = check_bag(bag)
    assert len(msgs[f"{NS}/jump"]) == 1
    n = [len(msgs[f"{NS}/{t}"]) for t in ("pressures", "flows", "piston_state")]
    # A sample's three messages are written together, before they are published.
    assert max(n) - min(n) <= 1 and min(n) >= received
    assert msgs[f"{NS}/jump_result"] == [] or n[0] == msgs[f"{NS}/jump_result"][0]["sample_count"]
    times = [m["time"] for m in msgs[f"{NS}/pressures"]]
    assert times == sorted(times)


@pytest.mark.parametrize("path", ["/proc/hopper_no_bag", "FILE/bag"])
def test_unwritable_path_is_refused_at_start(tmp_path, path):
    """An unwritable record.path is refused at start, as rclcpp refuses an invalid
    override: exit status 2 and one line naming the path and why (the other bad paths
    and the parameter service: tests/test_recording_durability.py)."""
    from conftest import DOMAIN_ID, node_binary

    if path.startswith("FILE"):
        blocker = tmp_path / "file"
        blocker.write_text("x")
        path = str(blocker / "bag")
    run = subprocess.run(
        [str(node_binary()), "--ros-args", "-p", f"record.path:={path}", "-p", "real_time_factor:=0.0"],
        capture_output=True, text=True, timeout=30, env=dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN_ID)),
    )
    lines = (run.stdout + run.stderr).strip().splitlines()
    assert run.returncode == 2, (run.returncode, lines)
    assert len(lines) == 1 and path in lines[0] and "is not writable" in lines[0], lines
    assert not Path(path).exists()


def test_split_per_jump(start_node, tmp_path):
    root = tmp_path / "jumps"
    h = start_node("-p", f"record.path:={root}", "-p", "record.split_per_jump:=true", "-p", "real_time_factor:=0.0")
    results = [h.jump()[0] for _ in range(2)]
    code, err = h.stop()
    assert code == 0, err
    for k, result in enumerate(results, start=1):
        msgs = check_bag(root / f"jump_{k:04d}")
        assert [r["jump_id"] for r in msgs[f"{NS}/jump_result"]] == [k]
        assert len(msgs[f"{NS}/pressures"]) == result.sample_count
        assert len(msgs[f"{NS}/jump"]) == 1
        # The node's start-up lines wait for the first bag; each later bag starts with the
        # line that closed the one before.
        assert msgs["/rosout"], k
    assert not (root / "jump_0003").exists()


def record_jump_script(bag, env, timeout=120):
    from conftest import DOMAIN_ID, REPO, node_binary

    env = dict(env, ROS_DOMAIN_ID=str(1 + (DOMAIN_ID + 49) % 100), HOPPER_NODE_BIN=str(node_binary()))
    return subprocess.run(
        ["bash", str(REPO / "launch_scripts" / "record_jump.sh"), str(bag)],
        env=env, capture_output=True, text=True, timeout=timeout,
    )


def test_record_jump_script(tmp_path):
    """launch_scripts/record_jump.sh on its self-recording branch: the node records itself.

    The script takes that branch unless ROS_DISTRO is set *and* `ros2` is on PATH. This
    used to be skipped whenever ROS_DISTRO was set (a real ROS 2 install sourced); now the
    PATH directories holding a `ros2` are left out for the script instead, so the branch
    is run in every environment. The other branch is test_record_jump_script_uses_ros2_bag."""
    path = os.pathsep.join(
        d for d in os.environ.get("PATH", "").split(os.pathsep) if d and not os.access(os.path.join(d, "ros2"), os.X_OK)
    )
    env = dict(os.environ, PATH=path)
    assert shutil.which("python3", path=path), f"no python3 left on PATH without ros2: {path}"
    bag = tmp_path / "scripted"
    run = record_jump_script(bag, env)
    assert run.returncode == 0, run.stderr
    assert "the node records itself" in run.stderr, run.stderr
    assert run.stdout.strip().splitlines()[-1] == str(bag)
    msgs = check_bag(bag)
    assert len(msgs[f"{NS}/jump"]) == 1
    (result,) = msgs[f"{NS}/jump_result"]
    assert result["success"] and len(msgs[f"{NS}/pressures"]) == result["sample_count"]


STAND_IN_ROS2 = """#!/usr/bin/env python3
# Stand-in for `ros2` (test_record_jump_script_uses_ros2_bag): logs its arguments and
# waits for SIGINT, as `ros2 bag record` does; records nothing.
import os, signal, sys, time
log = os.environ["HOPPER_FAKE_ROS2_LOG"]
with open(log, "w") as f:
    f.write("\\n".join(sys.argv[1:]) + "\\n")
def stop(*_):
    with open(log, "a") as f:
        f.write("SIGINT\\n")
    sys.exit(0)
signal.signal(signal.SIGINT, stop)  # set explicitly: a background job starts with SIGINT ignored
deadline = time.monotonic() + 100
while time.monotonic() < deadline:
    time.sleep(0.05)
sys.exit(3)
"""


def test_record_jump_script_uses_ros2_bag(tmp_path):
    """record_jump.sh with a ROS 2 install sourced (ROS_DISTRO set, `ros2` on PATH) records
    with `ros2 bag record -s mcap` and does not let the node record. A real `ros2 bag` is
    not installable in the pip environment, so this checks what the script does with it:
    a stand-in `ros2` first on PATH logs its arguments and is stopped with SIGINT after
    the jump. It writes no bag, so the script must end with exit 1 and "no bag was
    written" (and the node must not have written one in its place)."""
    tools = tmp_path / "bin"
    tools.mkdir()
    ros2 = tools / "ros2"
    ros2.write_text(STAND_IN_ROS2)
    ros2.chmod(0o755)
    log = tmp_path / "ros2.args"
    env = dict(
        os.environ,
        PATH=f"{tools}{os.pathsep}{os.environ.get('PATH', '')}",
        ROS_DISTRO=os.environ.get("ROS_DISTRO") or "kilted",
        HOPPER_FAKE_ROS2_LOG=str(log),
    )
    bag = tmp_path / "by_ros2_bag"
    run = record_jump_script(bag, env)
    assert "recording with ros2 bag record" in run.stderr, run.stderr
    args = log.read_text().splitlines()
    topics = [f"{NS}/jump", f"{NS}/pressures", f"{NS}/flows", f"{NS}/piston_state", f"{NS}/jump_result", "/rosout",
              "/joint_states", "/tf", "/robot_description"]
    assert args == ["bag", "record", "-s", "mcap", "-o", str(bag), *topics, "SIGINT"], args
    # The jump itself went through (send_jump.py's summary line) ...
    assert "jump 1" in run.stderr, run.stderr
    # ... but nobody wrote a bag: the node was not told to record.
    assert run.returncode == 1 and "no bag was written" in run.stderr, (run.returncode, run.stderr)
    assert not bag.exists()


def test_plot_a_recorded_bag(start_node, tmp_path):
    from conftest import sim_binary

    sim_bin = sim_binary()  # fails if hopper_sim is not built
    bag = tmp_path / "plot"
    h = start_node("-p", f"record.path:={bag}", "-p", "real_time_factor:=0.0")
    h.jump()
    h.jump()
    code, err = h.stop()
    assert code == 0, err
    out = tmp_path / "figs"
    run = subprocess.run([str(sim_bin), "plot", str(bag), "--out", str(out)], capture_output=True, text=True, timeout=60)
    assert run.returncode == 0, run.stderr
    files = [Path(line) for line in run.stdout.split()]
    assert [f.name for f in files] == [
        "fig4_flow_vs_pressure.png",
        "fig6_load_velocity.png",
        "fig7_flows.png",
        "fig8_power.png",
    ]
    for f in files:
        assert f.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and f.stat().st_size > 10_000
    assert "jump 1" in run.stderr and "jump 2" in run.stderr
