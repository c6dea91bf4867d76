"""Fixtures for testing hopper_node over ROS 2 with rclpy.

Needs the ROS environment: `bash launch_scripts/setup_ros_env.sh && source
launch_scripts/ros_env.sh`, and a release build (`cargo build --release`).
The node binary is target/release/hopper_node unless HOPPER_NODE_BIN says otherwise.
Every test session uses its own ROS_DOMAIN_ID (from the pid, 1..100; HOPPER_TEST_DOMAIN_ID
pins it) so parallel runs
and other ROS graphs on the machine don't interfere.

HOPPER_REQUIRE_ROS (set by tests/run_all.sh, i.e. in CI): nothing in the rclpy suite
(the test_*.py files next to this conftest) may be skipped or xfailed. A missing import
(`require()`) is then a collection error instead of a module skip, a skip or xfail of a
test is turned into a failure (pytest_runtest_makereport), a module-level skip into a
collection error (pytest_make_collect_report), and pytest_sessionfinish makes the exit
status non-zero if any skip or xfail got through anyway. Without it a developer without
ROS still gets skips, with the reason printed in the summary (`-rsx` is on).
Subdirectories (tests/reference/, which needs no ROS) keep pytest's ordinary rules.
"""

import importlib
import os
import queue
import signal
import subprocess
import tempfile
import threading
import time
from pathlib import Path

import accuracy
import pytest

HERE = Path(__file__).resolve().parent
# tests/run_all.sh sets HOPPER_REQUIRE_ROS: there a missing environment is a failure,
# not a skip.
REQUIRED = bool(os.environ.get("HOPPER_REQUIRE_ROS"))

try:
    import rclpy
    from hopper_actuator.msg import Flows, JumpCommand, JumpResult, PistonState, Pressures
    from hopper_actuator.srv import OptimizePrecharge
    from rclpy.exceptions import InvalidHandle
    from rclpy.executors import MultiThreadedExecutor, SingleThreadedExecutor
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    ROS_MISSING = None
except ImportError as e:  # the test modules skip themselves (or fail, under HOPPER_REQUIRE_ROS)
    ROS_MISSING = f"{e}: source launch_scripts/ros_env.sh (after bash launch_scripts/setup_ros_env.sh)"

REPO = Path(__file__).resolve().parent.parent
NODE_BIN = Path(os.environ.get("HOPPER_NODE_BIN", REPO / "target" / "release" / "hopper_node"))
SIM_BIN = Path(os.environ.get("HOPPER_SIM_BIN", REPO / "target" / "release" / "hopper_sim"))
# HOPPER_TEST_DOMAIN_ID pins it, e.g. to 101 for a long soak beside other test runs: two
# runs that draw the same domain see each other's nodes (a soak then counts the other
# run's samples as its own).
DOMAIN_ID = int(os.environ.get("HOPPER_TEST_DOMAIN_ID", 1 + os.getpid() % 100))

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
            except AttributeError as e:
                # rclpy's ActionClient adds itself to its node's waitables before it
                # creates its lock (rclpy/action/client.py, __init__): a wait set built
                # in between fails once with "no attribute '_lock'" (it ended this
                # thread, and with it every later callback, in a loaded CI run). The
                # next spin sees the client whole. Anything else still ends the thread.
                if "_lock" not in str(e):
                    raise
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

    def __init__(self, ros, ros_args=(), namespace="/hopper_actuator", env=None, result_topic=None,
                 binary=None, process_group=None):
        self.ros = ros
        self.binary = Path(binary or NODE_BIN)  # another build, e.g. main's for a before/after
        self.ns = namespace.rstrip("/")
        full_env = dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN_ID))
        full_env.update(env or {})
        args = [str(self.binary)]
        if ros_args:
            args += ["--ros-args", *ros_args]
        # The node's output goes to a file, not a pipe: a pipe nobody reads until the
        # node stops fills after ~64 KiB of log lines and then blocks the node.
        self.log = tempfile.TemporaryFile(mode="w+", prefix="hopper_node_", suffix=".log")
        # process_group=0: a process group of its own, as a shell's job control gives each
        # job. Ctrl-Z (SIGTSTP) then stops it even where the test's own group is orphaned
        # (pytest started in the background of a shell that has exited), which discards
        # SIGTSTP.
        self.proc = subprocess.Popen(args, env=full_env, stdout=self.log, stderr=subprocess.STDOUT, text=True,
                                     process_group=process_group)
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


def missing(reason):
    """Something the suite needs is not there: a failure under HOPPER_REQUIRE_ROS, a skip
    (with `reason` in the summary) for a developer without it."""
    if REQUIRED:
        pytest.fail(f"{reason} [HOPPER_REQUIRE_ROS is set: this is a failure, not a skip]", pytrace=False)
    pytest.skip(reason)


def require(module, hint="source launch_scripts/ros_env.sh (after bash launch_scripts/setup_ros_env.sh)"):
    """`import module` for a test module's top level, instead of pytest.importorskip: under
    HOPPER_REQUIRE_ROS a missing module raises ImportError, which is a collection error
    (pytest exits non-zero); otherwise the whole module is skipped with the reason.
    HOPPER_TEST_HIDE_MODULES=a,b (comma-separated) makes these modules count as missing,
    to check that this really fails."""
    try:
        if module in os.environ.get("HOPPER_TEST_HIDE_MODULES", "").split(","):
            raise ImportError(f"No module named {module!r} (hidden by HOPPER_TEST_HIDE_MODULES)")
        return importlib.import_module(module)
    except ImportError as e:
        reason = f"{module} missing ({e}): {hint}"
        if REQUIRED:
            raise ImportError(f"{reason} [HOPPER_REQUIRE_ROS is set: a missing dependency fails the run]") from e
        pytest.skip(reason, allow_module_level=True)


def node_binary():
    """NODE_BIN, which must exist (missing(): fail under HOPPER_REQUIRE_ROS, else skip)."""
    if not NODE_BIN.exists():
        missing(f"{NODE_BIN} missing: cargo build --release --bins")
    return NODE_BIN


def sim_binary():
    """SIM_BIN: the node-vs-CLI checks need it, so a missing hopper_sim fails the test
    (with or without HOPPER_REQUIRE_ROS; `cargo build --release --bins` builds both)."""
    assert SIM_BIN.exists(), f"{SIM_BIN} missing: cargo build --release --bins (the node-vs-CLI checks need it)"
    return SIM_BIN


# ---------------------------------------------------------------- HOPPER_REQUIRE_ROS hooks

pytest_plugins = ["pytester"]  # tests/test_node.py checks these hooks in a child pytest

_NOT_RUN = []  # (nodeid, what, reason): skips and xfails seen while REQUIRED
_ROOT = [HERE.parent]  # the session's rootdir (report node ids are relative to it)
_CONFIG = [None]


def _strict(path):
    """Every test module under this directory, tests/reference/ included."""
    if not REQUIRED or path is None:
        return False
    path = Path(path).resolve()
    return path.suffix == ".py" and path.is_relative_to(HERE)


def _reason(longrepr):
    if isinstance(longrepr, tuple) and len(longrepr) == 3:  # (path, lineno, message)
        longrepr = longrepr[2]
    return str(longrepr).removeprefix("Skipped: ")


@pytest.hookimpl(tryfirst=True)  # before the terminal reporter reads reportchars
def pytest_configure(config):
    _ROOT[0] = Path(config.rootpath)
    _CONFIG[0] = config
    if not REQUIRED:
        # Print every skip and xfail reason in the summary, so none goes unnoticed.
        chars = config.option.reportchars or ""
        for c in "sx":
            if c not in chars and "a" not in chars and "A" not in chars:
                chars += c
        config.option.reportchars = chars


@pytest.hookimpl(wrapper=True)
def pytest_make_collect_report(collector):
    """A module-level skip (importorskip, pytest.skip(allow_module_level=True)) of the
    rclpy suite becomes a collection error while REQUIRED."""
    rep = yield
    if rep.skipped and _strict(getattr(collector, "path", None)):
        reason = _reason(rep.longrepr)
        _NOT_RUN.append((rep.nodeid, "collection skipped", reason))
        rep.outcome = "failed"
        rep.longrepr = f"HOPPER_REQUIRE_ROS is set, but {rep.nodeid} was skipped at collection: {reason}"
    return rep


@pytest.hookimpl(wrapper=True)
def pytest_runtest_makereport(item, call):
    """A skipped or xfailed (or xpassed) test of the rclpy suite fails while REQUIRED."""
    rep = yield
    if _strict(getattr(item, "path", None)):
        what = None
        if hasattr(rep, "wasxfail"):
            what, reason = ("xfailed" if rep.skipped else "xpassed"), rep.wasxfail
            del rep.wasxfail
        elif rep.skipped:
            what, reason = "skipped", _reason(rep.longrepr)
        if what:
            _NOT_RUN.append((rep.nodeid, what, reason))
            rep.outcome = "failed"
            rep.longrepr = f"HOPPER_REQUIRE_ROS is set, but this test was {what} ({rep.when}): {reason}"
    return rep


def _record(report):
    # Anything that still reaches the log as skipped/xfailed (e.g. made by another
    # plugin after the wrappers above) is counted for pytest_sessionfinish.
    if not REQUIRED or not (report.skipped or hasattr(report, "wasxfail")):
        return
    if report.nodeid and _strict(_ROOT[0] / report.nodeid.split("::")[0]):
        _NOT_RUN.append((report.nodeid, "skipped/xfailed", _reason(report.longrepr)))


def pytest_runtest_logreport(report):
    _record(report)
    if report.when == "teardown":
        _accuracy_line(report.nodeid)


def _accuracy_line(nodeid):
    """pytest -v: one line per test that recorded accuracy assertions (tests/accuracy.py),
    with their count and the loosest bound over the error achieved."""
    config = _CONFIG[0]
    summary = accuracy.summary_of(nodeid)
    if config is None or config.option.verbose <= 0 or summary is None:
        return
    count, loosest = summary
    tr = config.pluginmanager.get_plugin("terminalreporter")
    if tr is None:
        return
    worst = f"loosest bound {loosest[0]:.1f}x the error ({loosest[1]})" if loosest else "plausibility checks only"
    tr.ensure_newline()
    tr.write(f"    accuracy: {count} recorded, {worst}")  # the next line starts with a newline


def pytest_collectreport(report):
    _record(report)


def pytest_sessionfinish(session, exitstatus):
    if REQUIRED and _NOT_RUN and session.exitstatus == pytest.ExitCode.OK:
        session.exitstatus = pytest.ExitCode.TESTS_FAILED


def pytest_terminal_summary(terminalreporter, exitstatus, config):
    if REQUIRED and _NOT_RUN:
        terminalreporter.section("HOPPER_REQUIRE_ROS: skipped or xfailed, counted as failures", red=True)
        for nodeid, what, reason in dict.fromkeys(_NOT_RUN):
            terminalreporter.line(f"{nodeid}: {what}: {reason}")


@pytest.fixture(scope="session")
def ros():
    if ROS_MISSING:
        missing(ROS_MISSING)
    node_binary()
    r = Ros(single_threaded=True)
    yield r
    r.shutdown()


@pytest.fixture
def start_node(ros):
    """Factory: start_node(*ros_args, namespace=...) -> HopperNode; stopped with SIGINT
    at teardown, which must exit 0."""
    started = []

    def start(*ros_args, namespace="/hopper_actuator", env=None, result_topic=None, process_group=None):
        h = HopperNode(ros, ros_args, namespace, env, result_topic, process_group=process_group)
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
    """`hopper_sim jump --json ARGS` as a dict; fails if hopper_sim is not built."""
    import json

    out = subprocess.run(
        [str(sim_binary()), "jump", "--json", *args], capture_output=True, text=True, timeout=60
    )
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)

