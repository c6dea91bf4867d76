"""A paused node talks again, and a node whose DDS has died says so and exits.

Pauses as a user or the system makes them: SIGSTOP then SIGCONT (`kill -STOP`/`-CONT`, a
debugger's break) for 0.1 s, for 2 s and 20 quick cycles, and SIGTSTP (Ctrl-Z, then `fg`),
each while the node is idle and while its live run streams the state topics at 1 kHz. After each: both RustDDS threads still run, a fresh process's jump is answered with
the paper jump's energy (hopper_sim's, 132.658 J), and the stream resumes within 1 s.
Linux interrupts epoll_wait at every stop (EINTR, signal(7)); RustDDS used to end both of
its threads on it, and the node then lived on without a socket.

The test hook HOPPER_TEST_END_DDS_THREAD (src/node/dds_health.rs) ends one of the threads
as a fatal error in it would: the node must log an ERROR and exit non-zero. RustDDS's own
log lines reach the node's output."""

import os
import signal
import subprocess
import sys
import tempfile
import re
import time

import pytest
from conftest import require

require("rclpy")
require("hopper_actuator.msg")

from accuracy import close, plausible  # noqa: E402
from conftest import DOMAIN_ID, NODE_BIN, REPO, sim_jump, wait_for  # noqa: E402

# (signal, seconds stopped, cycles): each cycle stops the node, waits until the kernel
# shows it stopped, holds it, continues it and lets it run as long again.
PAUSES = {
    "sigstop_0.1s": (signal.SIGSTOP, 0.1, 1),
    "sigstop_2s": (signal.SIGSTOP, 2.0, 1),
    "sigstop_20_quick_cycles": (signal.SIGSTOP, 0.02, 20),
    "sigtstp_1s": (signal.SIGTSTP, 1.0, 1),  # Ctrl-Z, then fg
}
# The two RustDDS threads, as /proc shows their names (cut to 15 characters).
DDS_THREADS = {"RustDDS discove", "RustDDS Partici"}
# Free-running live run, the paper's horizontal leg, 1 kHz state topics at real time. The
# watchdog is not under test: a 50 ms stall of the controller's rclpy on a loaded machine
# would close the valve mid-push (tests/test_live.py does the same).
STREAMING = ("-p", "control.source:=external", "-p", "control.command_timeout:=1.0")


def proc_state(pid):
    with open(f"/proc/{pid}/stat") as f:
        return f.read().rsplit(")", 1)[1].split()[0]


def threads(pid):
    names = []
    for tid in os.listdir(f"/proc/{pid}/task"):
        try:
            with open(f"/proc/{pid}/task/{tid}/comm") as f:
                names.append(f.read().strip())
        except FileNotFoundError:
            pass
    return names


def pause(pid, sig, seconds, cycles):
    """Returns the monotonic time of the last SIGCONT."""
    for i in range(cycles):
        if i:
            time.sleep(seconds)
        os.kill(pid, sig)
        # The pause must really happen (T: stopped by a signal); 10 s is a hang guard.
        wait_for(lambda: proc_state(pid) == "T", 10, f"hopper_node stopped by {sig.name}", interval=0.001)
        time.sleep(seconds)
        continued = time.monotonic()
        os.kill(pid, signal.SIGCONT)
        wait_for(lambda: proc_state(pid) != "T", 10, "hopper_node continued", interval=0.001)
    return continued


def env():
    return dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN_ID))


def fresh_jump():
    """The default jump from a new process (launch_scripts/send_jump.py, as `ros2 topic pub
    --once` and an echo of ~/jump_result): the JumpResult's fields, as printed."""
    r = subprocess.run(
        [sys.executable, str(REPO / "launch_scripts" / "send_jump.py"), "--timeout", "30"],
        env=env(), capture_output=True, text=True, timeout=60,
    )
    assert r.returncode == 0, f"a fresh process's jump was not answered:\n{r.stdout}{r.stderr}"
    return dict(line.split(": ", 1) for line in r.stdout.splitlines() if ": " in line)


def check_dds_alive(h):
    assert h.proc.poll() is None, h.output()
    running = set(threads(h.proc.pid))
    assert DDS_THREADS <= running, (running, h.output())


def check_no_error(h):
    errors = [line for line in h.output().splitlines() if line.startswith(("[ERROR]", "[FATAL]"))]
    assert not errors, errors


@pytest.mark.parametrize("kind", PAUSES)
def test_idle_node_answers_after_a_pause(start_node, kind):
    # As a user starts it from a shell (a job: a process group of its own): internal
    # control, real time.
    h = start_node(process_group=0)
    paper = sim_jump()
    before = fresh_jump()
    assert float(before["kinetic_energy"]) == paper["kinetic_energy"]
    pause(h.proc.pid, *PAUSES[kind])
    check_dds_alive(h)
    after = fresh_jump()
    # The same jump on the same core: bit for bit hopper_sim's (132.658 J), the second jump.
    assert float(after["kinetic_energy"]) == paper["kinetic_energy"], after
    # 132.65829 J: 2.9e-4 J off the README's 6 digits.
    close("hopper_sim's kinetic energy vs the README's 132.658 J", paper["kinetic_energy"], 132.658, 1e-3 / 132.658)
    assert after["jump_id"] == "2" and after["success"] == "True"
    check_no_error(h)


@pytest.mark.parametrize("kind", PAUSES)
def test_streaming_node_answers_after_a_pause(start_node, kind):
    h = start_node(*STREAMING, process_group=0)
    # The 1 kHz stream runs: at real time a second gives ~1000 samples; 200 is a floor.
    h.wait(lambda: len(h.piston) >= 200, 10, "the live stream")
    continued = pause(h.proc.pid, *PAUSES[kind])
    newest = max(s.time for s in h.piston.snapshot())
    # Resumes within 1 s of SIGCONT: the first new sample was measured 1-15 ms after it,
    # so >= 10x margin on a loaded 2-core machine. 20 new steps, i.e. 20 ms of the run,
    # not a sample in flight at the stop.
    h.wait(lambda: sum(s.time > newest for s in h.piston.snapshot()) >= 20,
           continued + 1.0 - time.monotonic(), "the stream to resume within 1 s of SIGCONT")
    sig, seconds, cycles = PAUSES[kind]
    if seconds >= 1.0:
        # A stall (src/node/live.rs, STALL = 0.1 s): simulated time goes on from where it
        # stopped, said once, instead of running the paused steps in a burst ahead of any
        # controller.
        # The stall the node measured: the pause, give or take the clocks' granularity
        # (a 2 s SIGSTOP has been reported as 1.999 s).
        m = re.search(r"did not run for ([0-9.]+) s", h.output())
        assert m, h.output()
        plausible("the stall the node reports (s)", float(m.group(1)), seconds - 0.05, seconds + 1.0)
    check_dds_alive(h)
    # A fresh controller process: the paper's jump from outside (valve fully open until the
    # load separates), answered with its JumpResult.
    h.results.clear()
    out = subprocess.run(
        [sys.executable, str(REPO / "launch_scripts" / "valve_controller.py"), "paper-jump", "--timeout", "30"],
        env=env(), capture_output=True, text=True, timeout=60,
    )
    assert out.returncode == 0, out.stdout + out.stderr
    live = [r for r in h.wait_results(1) if r.success and r.hop >= 1]
    assert live, h.results.snapshot()
    paper = sim_jump()
    # The same push, shifted by whole periods (tests/test_live.py): measured 5.0e-11.
    close("live kinetic energy vs hopper_sim's jump", live[0].kinetic_energy, paper["kinetic_energy"], 5e-10)
    check_no_error(h)


def run_node(*ros_args, extra_env=None, until=None, timeout=30.0):
    """hopper_node as a subprocess, output to a file. With `until`, SIGINT once a line
    contains it. Returns (exit code or None if it did not exit within `timeout`, output)."""
    if not NODE_BIN.exists():
        pytest.fail(f"{NODE_BIN} missing: cargo build --release --bins")
    args = [str(NODE_BIN), *(("--ros-args", *ros_args) if ros_args else ())]
    with tempfile.TemporaryFile(mode="w+", prefix="hopper_node_", suffix=".log") as log:
        proc = subprocess.Popen(args, env=dict(env(), **(extra_env or {})),
                                stdout=log, stderr=subprocess.STDOUT, text=True)

        def output():
            log.flush()
            log.seek(0)
            return log.read()

        try:
            if until is not None:
                wait_for(lambda: until in output() or proc.poll() is not None, timeout, repr(until))
                proc.send_signal(signal.SIGINT)
            code = proc.wait(timeout=timeout)
        except (subprocess.TimeoutExpired, AssertionError):
            proc.kill()
            proc.wait()
            code = None
        return code, output()


@pytest.mark.parametrize("thread", ["event_loop", "discovery"])
def test_a_dead_dds_thread_ends_the_node_with_an_error(thread):
    # Seen within 0.1 s of the thread's end; 30 s is a hang guard.
    code, out = run_node(extra_env={"HOPPER_TEST_END_DDS_THREAD": thread})
    assert code is not None, f"hopper_node lived on without its DDS {thread} thread:\n{out}"
    assert code == 1, out
    lines = out.splitlines()
    assert any("started on ROS_DOMAIN_ID" in line for line in lines), out
    name = {"event_loop": "event loop", "discovery": "discovery"}[thread]
    dead = [line for line in lines if line.startswith("[ERROR]") and "DDS has failed" in line]
    assert dead and f"RustDDS {name} thread ended" in dead[0], out


def test_rustdds_log_lines_reach_the_output():
    # RustDDS's records in the node's console format: WARN and above by default (none in a
    # clean start and stop), more with a named --log-level, as for any ROS 2 logger.
    code, out = run_node(until="started on ROS_DOMAIN_ID")
    assert code == 0, out
    # No ERROR from them. (A WARN can come from other participants on the machine: a
    # reader GUID a peer names that this node no longer has.)
    library = [
        line
        for line in out.splitlines()
        if ("] [rustdds." in line or "] [ros2_client." in line) and not line.startswith("[WARN]")
    ]
    assert not library, library
    code, out = run_node("--log-level", "rustdds:=info", until="started on ROS_DOMAIN_ID")
    assert code == 0, out
    started = [line for line in out.splitlines() if "Discovery started" in line]
    assert started and started[0].startswith("[INFO] ["), out
    assert "] [rustdds.dds.participant]: Discovery started. Participant constructed." in started[0]
