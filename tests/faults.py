"""Fault injection for the DDS tests: hopper_node and a jump client (tests/fault_client.py),
each in its own process, each optionally under the faultnet LD_PRELOAD shim
(tests/faultnet/faultnet.c: seeded loss, duplication and reorder of its UDP datagrams,
a control file for blackouts). Used by tests/test_faults.py and tests/bench_faults.py.
"""

import json
import os
import queue
import signal
import subprocess
import sys
import tempfile
import itertools
import threading
import time
from pathlib import Path

_COUNT = itertools.count(1)

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
SHIM_SRC = HERE / "faultnet" / "faultnet.c"
SHIM = REPO / "target" / "faultnet" / "libfaultnet.so"
NODE_BIN = Path(os.environ.get("HOPPER_NODE_BIN", REPO / "target" / "release" / "hopper_node"))
# The exact kinetic energy of the node's default max-effort jump, as pinned.
DEFAULT_KE = json.loads((HERE / "golden.json").read_text())["node.jump_result.kinetic_energy"]


def build_shim():
    """target/faultnet/libfaultnet.so, (re)built with gcc when older than its source."""
    if not SHIM.exists() or SHIM.stat().st_mtime < SHIM_SRC.stat().st_mtime:
        subprocess.run(["bash", str(HERE / "faultnet" / "build.sh")], check=True)
    return SHIM


class Faults:
    """The faults of one process: probabilities per datagram, a seed, a blackout switch,
    and the shim's counters (read back with stats())."""

    def __init__(self, workdir, name, send_loss=0.0, send_dup=0.0, send_reorder=0.0, recv_loss=0.0,
                 seed=1):
        self.ctl = Path(workdir) / f"{name}.ctl"
        self.stats_file = Path(workdir) / f"{name}.stats"
        self.ctl.write_text("0")
        self.env = {
            "LD_PRELOAD": str(build_shim()),
            "FAULTNET_SEND_LOSS": str(send_loss),
            "FAULTNET_SEND_DUP": str(send_dup),
            "FAULTNET_SEND_REORDER": str(send_reorder),
            "FAULTNET_RECV_LOSS": str(recv_loss),
            "FAULTNET_SEED": str(seed),
            "FAULTNET_CTL": str(self.ctl),
            "FAULTNET_STATS": str(self.stats_file),
        }

    def blackout(self, on):
        # Written whole by rename, so the shim never reads a half-written file.
        tmp = self.ctl.with_suffix(".tmp")
        tmp.write_text("1" if on else "0")
        tmp.replace(self.ctl)

    def stats(self):
        try:
            words = self.stats_file.read_text().split()
        except FileNotFoundError:
            return {}
        return {k: int(v) for k, v in zip(words[::2], words[1::2])}


def fastdds_profile(workdir, lease_s, announce_s):
    """A Fast DDS XML profile (default participant) with this participant lease and
    announcement period; FASTDDS_DEFAULT_PROFILES_FILE points a process at it."""
    def dur(s):
        sec = int(s)
        return f"<sec>{sec}</sec><nanosec>{int(round((s - sec) * 1e9))}</nanosec>"

    path = Path(workdir) / f"fastdds_lease_{lease_s}.xml"
    path.write_text(f"""<?xml version="1.0" encoding="UTF-8" ?>
<dds xmlns="http://www.eprosima.com">
  <profiles>
    <participant profile_name="fault_tests" is_default_profile="true">
      <rtps>
        <builtin>
          <discovery_config>
            <leaseDuration>{dur(lease_s)}</leaseDuration>
            <leaseAnnouncement>{dur(announce_s)}</leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
""")
    return {"FASTDDS_DEFAULT_PROFILES_FILE": str(path), "FASTRTPS_DEFAULT_PROFILES_FILE": str(path)}


def cyclone_config(lease_s, spdp_s):
    """CYCLONEDDS_URI with this participant lease and SPDP interval."""
    return {"CYCLONEDDS_URI": (
        "<CycloneDDS><Domain><Discovery>"
        f"<LeaseDuration>{lease_s}s</LeaseDuration><SPDPInterval>{spdp_s}s</SPDPInterval>"
        "</Discovery></Domain></CycloneDDS>")}


class Node:
    """hopper_node as a subprocess (no rclpy peer of the test's own), its log in a file."""

    def __init__(self, domain, ros_args=(), env=None, binary=None, name=None):
        full = dict(os.environ, ROS_DOMAIN_ID=str(domain))
        full.update(env or {})
        # A node name of its own (its topics are ~/...): another run on the same domain
        # (HOPPER_TEST_DOMAIN_ID, or two pids that draw the same one) is not heard.
        self.name = name or f"faults_{os.getpid()}_{next(_COUNT)}"
        self.ns = f"/{self.name}"
        args = [str(binary or NODE_BIN), "--ros-args", "-r", f"__node:={self.name}", *ros_args]
        self.log = tempfile.TemporaryFile(mode="w+", prefix="hopper_node_", suffix=".log")
        self.proc = subprocess.Popen(args, env=full, stdout=self.log, stderr=subprocess.STDOUT, text=True)

    def output(self, lines=40):
        self.log.flush()
        self.log.seek(0)
        return "\n".join(self.log.read().splitlines()[-lines:])

    def stop(self, timeout=10.0):
        """SIGINT; the exit code (the node must exit 0)."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
        try:
            return self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
            raise AssertionError(f"hopper_node did not exit within {timeout} s of SIGINT")


class Client:
    """tests/fault_client.py in a subprocess: commands on stdin, JSON events on stdout."""

    def __init__(self, domain, ns, vendor="rclpy", env=None, ready_timeout=30.0):
        full = dict(os.environ, ROS_DOMAIN_ID=str(domain), PYTHONUNBUFFERED="1")
        full.update(env or {})
        self.proc = subprocess.Popen(
            [sys.executable, str(HERE / "fault_client.py"), "--vendor", vendor, "--ns", ns,
             "--ready-timeout", str(ready_timeout)],
            env=full, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        self.events = queue.Queue()
        self.results = []  # (result dict, monotonic receive time)
        self.err = []
        threading.Thread(target=self._read, daemon=True).start()
        threading.Thread(target=lambda: self.err.extend(self.proc.stderr), daemon=True).start()
        ready = self._next("ready", ready_timeout + 30)
        if not ready["ready"]:
            self.close()
            raise AssertionError(f"the client did not match the node's endpoints within {ready_timeout} s")

    def _read(self):
        for line in self.proc.stdout:
            ev = json.loads(line)
            if "result" in ev:
                self.results.append((ev["result"], ev["t"]))
            self.events.put(ev)

    def _send(self, line):
        self.proc.stdin.write(line + "\n")
        self.proc.stdin.flush()

    def _next(self, key, timeout):
        deadline = time.monotonic() + timeout
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                raise AssertionError(f"no {key!r} from the client within {timeout} s; stderr: {''.join(self.err)[-2000:]}")
            try:
                ev = self.events.get(timeout=left)
            except queue.Empty:
                continue
            if key in ev:
                return ev

    def jump(self, target):
        """Publishes a command tagged `target`; the monotonic time it was published."""
        self._send(f"jump {target!r}")
        return self._next("sent", 10)["t"]

    def results_for(self, target):
        return [(r, t) for r, t in list(self.results) if r["target"] == target]

    def wait_result(self, target, timeout):
        """(result, receive time) of the command tagged `target`, or None after timeout."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            got = self.results_for(target)
            if got:
                return got[0]
            time.sleep(0.002)
        return None

    def matched(self):
        self._send("matched")
        return self._next("matched", 10)["matched"]

    def stats(self):
        self._send("stats")
        return self._next("stats", 10)["stats"]

    def close(self):
        if self.proc.poll() is None:
            try:
                self._send("quit")
            except (BrokenPipeError, OSError):
                pass
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()


def pct(values, q):
    s = sorted(values)
    return s[min(len(s) - 1, max(0, round(q / 100 * (len(s) - 1))))]
