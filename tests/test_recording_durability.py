"""Recording that keeps every answered jump, when recording goes wrong as it does on a
robot: the node is killed (SIGKILL: a crash, the OOM killer, a watchdog), the disk fills
up, or record.path is wrong.

After each kill, every answered jump (each JumpResult rclpy received) is complete in the
bag as mcap's streaming reader reads a file cut short (as `mcap recover` does); then
`hopper_sim bag recover DIR` makes the bag a finished one that rosbags' AnyReader and
mcap's seeking reader open, with exactly the messages the streaming reader found and a
metadata.yaml that agrees. Readers nobody here wrote; the node is the release build.
"""

import errno
import os
import shutil
import signal
import subprocess
import time
from pathlib import Path

import pytest
from conftest import require

# Not pytest.importorskip: under HOPPER_REQUIRE_ROS a missing module fails the run.
PIP = "pip install -r launch_scripts/ros-requirements.txt (bash launch_scripts/setup_ros_env.sh)"
yaml = require("yaml", PIP)
AnyReader = require("rosbags.highlevel", PIP).AnyReader
mcap_reader = require("mcap.reader", PIP)
stream_reader = require("mcap.stream_reader", PIP)
mcap_records = require("mcap.records", PIP)
McapError = require("mcap.exceptions", PIP).McapError
DecoderFactory = require("mcap_ros2.decoder", PIP).DecoderFactory
require("rclpy")

from conftest import DOMAIN_ID, HopperNode, node_binary, sim_binary, wait_for  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.parameter_client import AsyncParameterClient  # noqa: E402

NS = "/hopper_actuator"
STATE = ("pressures", "flows", "piston_state")
TOPICS = 9  # the recorded topics (tests/test_recording.py's TOPIC_TYPES)
ROOT = os.geteuid() == 0
NEEDS_ROOT = "needs root for a tmpfs in a private mount namespace (unshare -m); CI runs as root"


def mcap_files(bag):
    """The bag's files in rosbag2's order (`<name>_<n>.mcap` by n)."""

    def index(p):
        try:
            return int(p.stem.rsplit("_", 1)[1])
        except (IndexError, ValueError):
            return 1 << 30

    return sorted(bag.glob("*.mcap"), key=lambda p: (index(p), p.name))


def read_streaming(bag):
    """{topic: [decoded]} from the complete records of each file: a file cut short ends
    the read at its first broken record (the chunk a killed writer had open)."""
    out = {}
    factory = DecoderFactory()
    for path in mcap_files(bag):
        schemas, channels, decoders = {}, {}, {}
        with path.open("rb") as f:
            try:
                for r in stream_reader.StreamReader(f).records:
                    if isinstance(r, mcap_records.Schema):
                        schemas[r.id] = r
                    elif isinstance(r, mcap_records.Channel):
                        channels[r.id] = r
                    elif isinstance(r, mcap_records.Message):
                        c = channels[r.channel_id]
                        if c.id not in decoders:
                            decoders[c.id] = factory.decoder_for(c.message_encoding, schemas[c.schema_id])
                        out.setdefault(c.topic, []).append(decoders[c.id](r.data))
            except McapError:
                pass  # cut short: what came before is what the crash kept
    return out


def read_seeking(bag):
    """{topic: [decoded]} through mcap's SeekingReader (summary and chunk indexes)."""
    out = {}
    for path in mcap_files(bag):
        with path.open("rb") as f:
            reader = mcap_reader.SeekingReader(f, decoder_factories=[DecoderFactory()])
            summary = reader.get_summary()
            assert summary is not None and summary.chunk_indexes, path
            for _, channel, _, decoded in reader.iter_decoded_messages(log_time_order=False):
                out.setdefault(channel.topic, []).append(decoded)
    return out


def read_rosbags(bag):
    """{topic: [decoded]} and the number of connections, through rosbags' AnyReader."""
    out = {}
    with AnyReader([bag]) as reader:
        n = len(reader.connections)
        for conn, _, raw in reader.messages():
            out.setdefault(conn.topic, []).append(reader.deserialize(raw, conn.msgtype))
    return out, n


def counts(msgs):
    return {t: len(v) for t, v in msgs.items() if v}


def check_answered(msgs, answered):
    """Every answered jump complete: its samples on each state stream and its result."""
    for r in answered:
        for t in STATE:
            n = sum(1 for m in msgs.get(f"{NS}/{t}", []) if m.jump_id == r.jump_id)
            assert n == r.sample_count, (t, r.jump_id, n, r.sample_count)
        got = [m for m in msgs.get(f"{NS}/jump_result", []) if m.jump_id == r.jump_id]
        assert len(got) == 1, (r.jump_id, len(got))
        assert (got[0].sample_count, got[0].kinetic_energy) == (r.sample_count, r.kinetic_energy)


def recover(bag):
    run = subprocess.run(
        [str(sim_binary()), "bag", "recover", str(bag)], capture_output=True, text=True, timeout=120
    )
    assert run.returncode == 0, run.stderr
    return run.stdout


def check_recovered(bag, streamed):
    """After recovery: rosbags and the seeking reader get exactly what the streaming
    reader got from the killed files, and metadata.yaml says so."""
    rb, connections = read_rosbags(bag)
    sk = read_seeking(bag)
    assert counts(rb) == counts(streamed) == counts(sk)
    assert connections == TOPICS
    for topic, msgs in streamed.items():
        key = [(getattr(m, "jump_id", None), getattr(m, "time", None)) for m in msgs]
        assert [(getattr(m, "jump_id", None), getattr(m, "time", None)) for m in rb[topic]] == key, topic
        assert [(getattr(m, "jump_id", None), getattr(m, "time", None)) for m in sk[topic]] == key, topic
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    in_meta = {t["topic_metadata"]["name"]: t["message_count"] for t in meta["topics_with_message_count"]}
    assert {t: n for t, n in in_meta.items() if n} == counts(streamed)
    assert len(in_meta) == TOPICS
    assert meta["message_count"] == sum(counts(streamed).values())
    assert meta["relative_file_paths"] == [p.name for p in mcap_files(bag)]
    assert sum(f["message_count"] for f in meta["files"]) == meta["message_count"]
    return rb, sk


def kill(h):
    code, out = h.stop(signal.SIGKILL)
    assert code == -signal.SIGKILL, (code, out)
    return out


def start_refused(path, binary=None, env=None):
    """hopper_node started with record.path:=path: exits 2 with one line; returns it."""
    run = subprocess.run(
        [str(binary or node_binary()), "--ros-args", "-p", f"record.path:={path}"],
        capture_output=True,
        text=True,
        timeout=30,
        env=dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN_ID), **(env or {})),
    )
    lines = (run.stdout + run.stderr).strip().splitlines()
    assert run.returncode == 2, (run.returncode, lines)
    assert len(lines) == 1 and str(path) in lines[0], lines
    return lines[0]


def killed_after(h, bag, answered):
    """The checks after a SIGKILL: the killed bag refused as record.path with the
    recover command named, the answered jumps in the streaming read, and after recovery
    in the other two readers. Returns the streamed messages."""
    streamed = read_streaming(bag)
    check_answered(streamed, answered)
    line = start_refused(bag)
    assert f"hopper_sim bag recover {bag}" in line, line
    out = recover(bag)
    assert "recovered" in out, out
    rb, sk = check_recovered(bag, streamed)
    check_answered(rb, answered)
    check_answered(sk, answered)
    # A second recovery finds nothing to do.
    assert "nothing needed recovering" in recover(bag)
    return streamed


@pytest.mark.parametrize("run", range(3))
def test_sigkill_0_2_s_after_a_jump(start_node, tmp_path, run):
    bag = tmp_path / "one"
    h = start_node("-p", f"record.path:={bag}")
    result, *_ = h.jump()
    assert result.success
    time.sleep(0.2)
    kill(h)
    killed_after(h, bag, [result])


@pytest.mark.parametrize("run", range(3))
def test_sigkill_at_the_12th_of_12_back_to_back_jumps(start_node, tmp_path, run):
    bag = tmp_path / "twelve"
    h = start_node("-p", f"record.path:={bag}")
    answered = [h.jump()[0] for _ in range(11)]
    h.clear()
    h.send()
    answered.append(h.wait_results(1)[-1])
    kill(h)  # at once: the 12th JumpResult is the last thing received
    assert [r.jump_id for r in answered] == list(range(1, 13)) and all(r.success for r in answered)
    killed_after(h, bag, answered)


def test_sigkill_mid_jump(start_node, tmp_path):
    bag = tmp_path / "mid"
    h = start_node("-p", f"record.path:={bag}")
    answered = [h.jump()[0] for _ in range(2)]
    h.clear()
    h.send()
    h.wait(lambda: len(h.pressures) >= 30, 10.0, "30 samples of the third jump")
    kill(h)
    streamed = killed_after(h, bag, answered)
    # The third jump was not answered: no result; what of it was flushed is kept.
    assert not [m for m in streamed.get(f"{NS}/jump_result", []) if m.jump_id == 3]
    assert sum(1 for m in streamed[f"{NS}/pressures"] if m.jump_id == 3) < answered[0].sample_count


def test_sigkill_before_any_jump(start_node, tmp_path):
    bag = tmp_path / "none"
    h = start_node("-p", f"record.path:={bag}")
    time.sleep(0.5)
    kill(h)
    streamed = read_streaming(bag)
    assert not streamed.get(f"{NS}/jump_result")
    line = start_refused(bag)
    assert f"hopper_sim bag recover {bag}" in line, line
    recover(bag)
    check_recovered(bag, streamed)


def tmpfs_node(tmp_path, mnt, options):
    """An executable that runs hopper_node in a private mount namespace with a tmpfs
    (`options`) at `mnt`; the test reaches it through /proc/PID/root."""
    wrapper = tmp_path / "node_on_tmpfs.sh"
    wrapper.write_text(
        "#!/bin/sh\n"
        f"exec unshare -m --propagation private sh -c "
        f"'mount -t tmpfs -o {options} hopper_test \"{mnt}\" && exec \"$0\" \"$@\"' \"{node_binary()}\" \"$@\"\n"
    )
    wrapper.chmod(0o755)
    return wrapper


@pytest.mark.skipif(not ROOT, reason=NEEDS_ROOT)
def test_full_disk(ros, tmp_path):
    mnt = tmp_path / "disk"
    mnt.mkdir()
    bag = mnt / "bag"
    h = HopperNode(ros, ["-p", f"record.path:={bag}"], binary=tmpfs_node(tmp_path, mnt, "size=4m"))
    try:
        # The node's view of the tmpfs (its mount namespace).
        view = Path(f"/proc/{h.proc.pid}/root") / mnt.relative_to("/")
        wait_for(lambda: (view / "bag" / "metadata.yaml").exists(), 5.0, "the bag on the tmpfs")
        before = [h.jump()[0] for _ in range(2)]
        fd = os.open(view / "filler", os.O_WRONLY | os.O_CREAT)
        try:
            while True:
                os.write(fd, b"\0" * 65536)
        except OSError as e:
            assert e.errno == errno.ENOSPC, e
        finally:
            os.close(fd)
        after = [h.jump()[0] for _ in range(4)]
        # Alive, every jump answered with the same physics.
        assert [r.jump_id for r in before + after] == list(range(1, 7))
        assert all(r.success and r.kinetic_energy == before[0].kinetic_energy for r in after)
        wait_for(lambda: "jump 6 is not recorded" in h.output(), 5.0, "the WARN of jump 6")
        kept = tmp_path / "kept"
        shutil.copytree(view / "bag", kept)
    except BaseException:
        h.stop(signal.SIGKILL)
        raise
    code, out = h.stop()
    lines = out.splitlines()
    errors = [line for line in lines if line.startswith("[ERROR]")]
    # One ERROR when it happened: the OS's words, the path, what the bag keeps ...
    (failed,) = [line for line in errors if "recording stopped" in line]
    assert "No space left on device (os error 28)" in failed and str(bag) in failed, failed
    assert "jumps 1-2 are in the bag" in failed, failed
    # ... a WARN for each jump not recorded ...
    for k in range(3, 7):
        assert sum(f"jump {k} is not recorded" in line and line.startswith("[WARN]") for line in lines) == 1, k
    # ... and at shutdown one ERROR naming the bag and the command, and a failed exit.
    (unfinished,) = [line for line in errors if "could not be finished" in line]
    assert f"hopper_sim bag recover {bag}" in unfinished, unfinished
    assert len(errors) == 2, errors
    assert code == 1, out
    # What was flushed before the disk filled is readable, and recovers.
    streamed = read_streaming(kept)
    check_answered(streamed, before)
    assert not [m for m in streamed.get(f"{NS}/jump_result", []) if m.jump_id > 2]
    recover(kept)
    rb, _ = check_recovered(kept, streamed)
    check_answered(rb, before)


def bad_paths(tmp_path):
    """(path, what the refusal says, the executable to run the node with)."""
    busy = tmp_path / "busy"
    busy.mkdir()
    (busy / "notes.txt").write_text("x")
    afile = tmp_path / "afile"
    afile.write_text("x")
    if ROOT:
        # Root writes anywhere a mode allows nothing: a read-only mount instead.
        ro = tmp_path / "ro"
        ro.mkdir()
        readonly = (ro / "bag", "is not writable: Read-only file system", tmpfs_node(tmp_path, ro, "ro,size=1m"))
    else:
        ro = tmp_path / "ro"
        ro.mkdir()
        ro.chmod(0o555)
        readonly = (ro / "bag", "is not writable: Permission denied", None)
    return [
        (busy, "exists and is not empty", None),
        (afile, "is a file", None),
        readonly,
    ]


def test_bad_path_at_start_exits_2_with_the_reason(tmp_path):
    for path, why, binary in bad_paths(tmp_path):
        line = start_refused(path, binary)
        assert why in line, line
    assert (tmp_path / "busy" / "notes.txt").read_text() == "x"
    assert (tmp_path / "afile").read_text() == "x"


def test_bad_path_through_the_parameter_service(ros, tmp_path):
    for path, why, binary in bad_paths(tmp_path):
        good = tmp_path / f"good_{path.name}"
        h = HopperNode(ros, ["-p", f"record.path:={good}", "-p", "real_time_factor:=0.0"], binary=binary)
        try:
            client = AsyncParameterClient(h.node, NS)
            assert client.wait_for_services(timeout_sec=10.0)

            def call(future):
                wait_for(future.done, 10.0, "parameter service response")
                return future.result()

            # `ros2 param set /hopper_actuator record.path PATH`: refused with the reason.
            (res,) = call(client.set_parameters([Parameter("record.path", Parameter.Type.STRING, str(path))])).results
            assert not res.successful and why in res.reason and str(path) in res.reason, res.reason
            (value,) = call(client.get_parameters(["record.path"])).values
            assert value.string_value == str(good)
            # The old path still records.
            result, *_ = h.jump()
            assert result.success
        except BaseException:
            h.stop(signal.SIGKILL)
            raise
        code, out = h.stop()
        assert code == 0, out
        check_answered(read_streaming(good), [result])


def test_sigkill_keeps_every_split_per_jump_bag(start_node, tmp_path):
    """record.split_per_jump: each jump's bag is finished at its result, so a SIGKILL
    leaves them all readable by every reader without recovery."""
    root = tmp_path / "jumps"
    h = start_node("-p", f"record.path:={root}", "-p", "record.split_per_jump:=true")
    answered = [h.jump()[0] for _ in range(2)]
    time.sleep(0.2)
    kill(h)
    for r in answered:
        bag = root / f"jump_{r.jump_id:04d}"
        rb, connections = read_rosbags(bag)
        assert connections == TOPICS
        check_answered(rb, [r])
        check_answered(read_seeking(bag), [r])
        assert "nothing needed recovering" in recover(bag)
