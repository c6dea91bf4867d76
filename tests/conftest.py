"""Fixtures for testing hopper_node over ROS 2 with rclpy.

Needs the ROS environment: `bash launch_scripts/setup_ros_env.sh && source
launch_scripts/ros_env.sh`, and a release build (`cargo build --release`).
The node binary is target/release/hopper_node unless HOPPER_NODE_BIN says otherwise.
Every test session uses its own ROS_DOMAIN_ID (from the pid, 1..100) so parallel runs
and other ROS graphs on the machine don't interfere.
"""

import math
import os
import queue
import signal
import subprocess
import tempfile
import threading
import time
from pathlib import Path

import pytest

try:
    import rclpy
    from hopper_actuator.msg import Flows, JumpCommand, JumpResult, PistonState, Pressures
    from hopper_actuator.srv import OptimizePrecharge
    from rclpy.exceptions import InvalidHandle
    from rclpy.executors import MultiThreadedExecutor, SingleThreadedExecutor
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    ROS_MISSING = None
except ImportError as e:  # the test modules skip themselves
    ROS_MISSING = f"{e}: source launch_scripts/ros_env.sh (after bash launch_scripts/setup_ros_env.sh)"

REPO = Path(__file__).resolve().parent.parent
NODE_BIN = Path(os.environ.get("HOPPER_NODE_BIN", REPO / "target" / "release" / "hopper_node"))
SIM_BIN = Path(os.environ.get("HOPPER_SIM_BIN", REPO / "target" / "release" / "hopper_sim"))
DOMAIN_ID = 1 + os.getpid() % 100

if ROS_MISSING is None:
    STATE_QOS = QoSProfile(
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.VOLATILE,
        history=HistoryPolicy.KEEP_LAST,
        depth=5000,
    )
    RESULT_QOS = QoSProfile(
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL,
        history=HistoryPolicy.KEEP_LAST,
        depth=10,
    )
    COMMAND_QOS = QoSProfile(
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.VOLATILE,
        history=HistoryPolicy.KEEP_LAST,
        depth=10,
    )


def wait_for(predicate, timeout, what, interval=0.01):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return
        time.sleep(interval)
    raise AssertionError(f"timed out after {timeout} s waiting for {what}")


class Ros:
    """One rclpy context on the test domain, spun by a background executor.

    Nodes are removed and destroyed by the spin thread itself, between two spins:
    destroying a node while the executor builds its wait set from that node's entities
    raises InvalidHandle inside spin_once, which would end the spin thread and silently
    stop every later callback of the session."""

    def __init__(self, single_threaded=False):
        self.context = rclpy.context.Context()
        rclpy.init(context=self.context, domain_id=DOMAIN_ID)
        if single_threaded:
            self.executor = SingleThreadedExecutor(context=self.context)
        else:
            self.executor = MultiThreadedExecutor(num_threads=4, context=self.context)
        self.count = 0
        self._stop = False
        self._removals = queue.Queue()  # (node, threading.Event)
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self):
        while not self._stop and self.context.ok():
            self._apply_removals()
            try:
                self.executor.spin_once(timeout_sec=0.05)
            except InvalidHandle:
                # A callback of an entity destroyed after the wait (by rclpy itself,
                # e.g. a client's future); the next spin builds a fresh wait set.
                continue
        self._apply_removals()

    def _apply_removals(self):
        while True:
            try:
                node, done = self._removals.get_nowait()
            except queue.Empty:
                return
            try:
                self.executor.remove_node(node)
                node.destroy_node()
            finally:
                done.set()

    def new_node(self, prefix="hopper_test"):
        self.count += 1
        node = rclpy.create_node(f"{prefix}_{os.getpid()}_{self.count}", context=self.context)
        self.executor.add_node(node)
        return node

    def remove_node(self, node):
        if threading.current_thread() is self._thread or not self._thread.is_alive():
            self.executor.remove_node(node)
            node.destroy_node()
            return
        done = threading.Event()
        self._removals.put((node, done))
        self.executor.wake()
        if not done.wait(timeout=10):
            raise AssertionError("the rclpy spin thread did not remove the node within 10 s")

    def spinning(self):
        return self._thread.is_alive()

    def shutdown(self):
        self._stop = True
        self._thread.join(timeout=5)
        self.executor.shutdown()
        rclpy.shutdown(context=self.context)


class Recorder:
    """Collects the messages of one subscription."""

    def __init__(self, node, msg_type, topic, qos):
        self.lock = threading.Lock()
        self.messages = []
        self.stamps = []  # monotonic receive time
        self.wall = []  # wall-clock receive time, comparable with header.stamp
        self.sub = node.create_subscription(msg_type, topic, self._cb, qos)

    def _cb(self, msg):
        with self.lock:
            self.messages.append(msg)
            self.stamps.append(time.monotonic())
            self.wall.append(time.time())

    def snapshot(self):
        with self.lock:
            return list(self.messages)

    def clear(self):
        with self.lock:
            self.messages.clear()
            self.stamps.clear()
            self.wall.clear()

    def __len__(self):
        with self.lock:
            return len(self.messages)


class HopperNode:
    """A running hopper_node and an rclpy node talking to it."""

    def __init__(self, ros, ros_args=(), namespace="/hopper_actuator", env=None, result_topic=None):
        self.ros = ros
        self.ns = namespace.rstrip("/")
        full_env = dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN_ID))
        full_env.update(env or {})
        args = [str(NODE_BIN)]
        if ros_args:
            args += ["--ros-args", *ros_args]
        # The node's output goes to a file, not a pipe: a pipe nobody reads until the
        # node stops fills after ~64 KiB of log lines and then blocks the node.
        self.log = tempfile.TemporaryFile(mode="w+", prefix="hopper_node_", suffix=".log")
        self.proc = subprocess.Popen(args, env=full_env, stdout=self.log, stderr=subprocess.STDOUT, text=True)
        self.node = ros.new_node()
        n = self.node
        self.pressures = Recorder(n, Pressures, f"{self.ns}/pressures", STATE_QOS)
        self.flows = Recorder(n, Flows, f"{self.ns}/flows", STATE_QOS)
        self.piston = Recorder(n, PistonState, f"{self.ns}/piston_state", STATE_QOS)
        self.result_topic = result_topic or f"{self.ns}/jump_result"
        self.results = Recorder(n, JumpResult, self.result_topic, RESULT_QOS)
        self.jump_pub = n.create_publisher(JumpCommand, f"{self.ns}/jump", COMMAND_QOS)
        self.optimize = n.create_client(OptimizePrecharge, f"{self.ns}/optimize_precharge")
        try:
            self.wait_ready()
        except BaseException:
            self.proc.kill()
            self.proc.wait()
            ros.remove_node(self.node)
            raise

    def wait_ready(self, timeout=15.0):
        def ready():
            if self.proc.poll() is not None:
                raise AssertionError(f"hopper_node exited with {self.proc.returncode}:\n{self.output()}")
            return (
                self.jump_pub.get_subscription_count() > 0
                and self.pressures.sub.get_publisher_count() > 0
                and self.flows.sub.get_publisher_count() > 0
                and self.piston.sub.get_publisher_count() > 0
                and self.results.sub.get_publisher_count() > 0
                and self.optimize.service_is_ready()
            )

        wait_for(ready, timeout, "hopper_node discovery", interval=0.05)
        # Graph discovery and endpoint matching happen together, but give the
        # reliable handshakes a moment.
        time.sleep(0.3)

    def clear(self):
        for r in (self.pressures, self.flows, self.piston, self.results):
            r.clear()

    def send(self, mode=0, target=0.0, hops=0, auto_precharge=False):
        """Publishes a JumpCommand (mode 0 = MODE_MAX_EFFORT)."""
        cmd = JumpCommand()
        cmd.mode = mode
        cmd.target = float(target)
        cmd.hops = hops
        cmd.auto_precharge = auto_precharge
        self.jump_pub.publish(cmd)

    def output(self):
        """What the node has printed so far (its log lines)."""
        self.log.flush()
        self.log.seek(0)
        return self.log.read()

    def wait(self, predicate, timeout, what):
        """wait_for, with what a failure needs to be understood: the counts received,
        whether rclpy is still spinning, and the node's log."""
        try:
            wait_for(predicate, timeout, what)
        except AssertionError as e:
            counts = {r: len(getattr(self, r)) for r in ("pressures", "flows", "piston", "results")}
            tail = "\n".join(self.output().splitlines()[-30:])
            raise AssertionError(
                f"{e}; received {counts}; rclpy spin thread alive: {self.ros.spinning()}; "
                f"hopper_node running: {self.proc.poll() is None}; its last log lines:\n{tail}"
            ) from None

    def wait_results(self, n, timeout=10.0):
        self.wait(lambda: len(self.results) >= n, timeout, f"{n} JumpResult(s)")
        return self.results.snapshot()

    def jump(self, timeout=10.0, **kw):
        """Sends one command and returns (result, pressures, flows, piston_states)."""
        self.clear()
        self.send(**kw)
        result = self.wait_results(1, timeout)[-1]
        if result.success:
            n = result.sample_count
            self.wait(
                lambda: min(len(self.pressures), len(self.flows), len(self.piston)) >= n,
                timeout,
                f"{n} samples on each state stream",
            )
            time.sleep(0.05)  # anything beyond n would be a bug; let it arrive
        return result, self.pressures.snapshot(), self.flows.snapshot(), self.piston.snapshot()

    def call_optimize(self, volume=0.0, apply=False, timeout=30.0):
        req = OptimizePrecharge.Request()
        req.volume = float(volume)
        req.apply = apply
        fut = self.optimize.call_async(req)
        wait_for(fut.done, timeout, "~/optimize_precharge response")
        return fut.result()

    def stop(self, sig=signal.SIGINT, timeout=10.0):
        """Stops the node with `sig`; returns (exit code, everything it printed)."""
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
        try:
            self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
            raise AssertionError(f"hopper_node did not exit within {timeout} s of {sig!r}")
        finally:
            self.ros.remove_node(self.node)
        out = self.output()
        self.log.close()
        return self.proc.returncode, out


@pytest.fixture(scope="session")
def ros():
    # tests/run_all.sh sets HOPPER_REQUIRE_ROS: there a missing environment is a failure,
    # not a skip.
    required = bool(os.environ.get("HOPPER_REQUIRE_ROS"))
    if ROS_MISSING:
        (pytest.fail if required else pytest.skip)(ROS_MISSING)
    if not NODE_BIN.exists():
        (pytest.fail if required else pytest.skip)(f"{NODE_BIN} missing: cargo build --release")
    r = Ros(single_threaded=True)
    yield r
    r.shutdown()


@pytest.fixture
def start_node(ros):
    """Factory: start_node(*ros_args, namespace=...) -> HopperNode; stopped with SIGINT
    at teardown, which must exit 0."""
    started = []

    def start(*ros_args, namespace="/hopper_actuator", env=None, result_topic=None):
        h = HopperNode(ros, ros_args, namespace, env, result_topic)
        started.append(h)
        return h

    yield start
    for h in started:
        if h.proc.poll() is None:
            code, err = h.stop()
            assert code == 0, f"hopper_node exited {code} on SIGINT:\n{err}"
        else:
            ros.remove_node(h.node)


@pytest.fixture
def hopper(start_node):
    """A node with the default settings, publishing as fast as possible."""
    return start_node("-p", "real_time_factor:=0.0")


def sim_jump(*args):
    """`hopper_sim jump --json ARGS` as a dict, or None if hopper_sim is not built."""
    import json

    if not SIM_BIN.exists():
        return None
    out = subprocess.run(
        [str(SIM_BIN), "jump", "--json", *args], capture_output=True, text=True, timeout=60
    )
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


def isclose(a, b, rel=1e-9, abs_=0.0):
    return math.isclose(a, b, rel_tol=rel, abs_tol=abs_)
