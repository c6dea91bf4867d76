"""Soak test of hopper_node (issue 12, item 5). Not part of the pytest suite; CI runs
`python tests/soak.py --minutes 1` (tests/run_all.sh). Run after `cargo build --release`
and `source launch_scripts/ros_env.sh`:

    python tests/soak.py --minutes 60

The node jumps back to back at 1 kHz in real time (real_time_factor 1, the defaults)
with recording on (record.path), and an rclpy subscriber (default executor, the
conftest QoS) on every stream counts what arrives. Reported: samples published (the
results' sample_count) and received per stream, lost (must be 0), the node's RSS at
every minute (growth after the first minute must stay under 1 MiB per hour), its CPU
time per jump, and the bag's message count per topic (must equal what was published).
Exits 1 if a check fails.
"""

import argparse
import os
import signal
import sys
import tempfile
import time
from pathlib import Path

import yaml

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
import conftest  # noqa: E402


def proc_stat(pid):
    """(RSS KiB, CPU seconds user+system) of a process."""
    with open(f"/proc/{pid}/status") as f:
        rss = next(int(line.split()[1]) for line in f if line.startswith("VmRSS:"))
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    ticks = os.sysconf("SC_CLK_TCK")
    return rss, (int(fields[11]) + int(fields[12])) / ticks


def soak(minutes, workdir):
    bag = Path(workdir) / "soak_bag"
    ros = conftest.Ros(single_threaded=True)
    h = conftest.HopperNode(ros, ["-p", f"record.path:={bag}"])
    streams = {"pressures": h.pressures, "flows": h.flows, "piston_state": h.piston}

    def of_jump(rec, jump_id):
        with rec.lock:
            return sum(1 for m in rec.messages if m.jump_id == jump_id)

    pid = h.proc.pid
    t0 = time.monotonic()
    rss0, cpu0 = proc_stat(pid)
    minute_marks = [(0.0, rss0, cpu0, 0)]
    commands = results = published = 0
    received = {k: 0 for k in streams}
    failures = []
    next_mark = 60.0
    try:
        while time.monotonic() - t0 < minutes * 60:
            # Each jump's messages are counted, then dropped (an hour is ~2.6 M per stream).
            h.clear()
            commands += 1
            h.send()  # the paper's jump, in real time
            r = h.wait_results(1, timeout=10.0)[-1]
            results += 1
            if not r.success:
                failures.append(f"command {commands}: {r.message}")
                continue
            published += r.sample_count
            try:
                conftest.wait_for(lambda: all(of_jump(s, r.jump_id) >= r.sample_count for s in streams.values()),
                                  10, f"jump {r.jump_id}'s samples")
            except AssertionError:
                pass  # counted as lost below
            for k, rec in streams.items():
                received[k] += of_jump(rec, r.jump_id)
            elapsed = time.monotonic() - t0
            if elapsed >= next_mark:
                rss, cpu = proc_stat(pid)
                minute_marks.append((elapsed, rss, cpu, commands))
                print(f"  {elapsed / 60:5.1f} min: {commands} jumps, RSS {rss} KiB, "
                      f"CPU {cpu - cpu0:.1f} s", flush=True)
                next_mark += 60.0
        elapsed = time.monotonic() - t0
        rss, cpu = proc_stat(pid)
        if minute_marks[-1][0] < elapsed - 1:
            minute_marks.append((elapsed, rss, cpu, commands))
    finally:
        code, out = h.stop(signal.SIGINT, timeout=60)
        ros.shutdown()
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    in_bag = {t["topic_metadata"]["name"]: t["message_count"] for t in meta["topics_with_message_count"]}
    return dict(
        minutes=elapsed / 60, commands=commands, published=published, received=received,
        lost={k: published - v for k, v in received.items()}, failures=failures, marks=minute_marks,
        exit_code=code, in_bag=in_bag, ns=h.ns, results=results, log_tail=out[-2000:],
    )


def report(r):
    ok = True
    print(f"soak: {r['minutes']:.1f} min, {r['commands']} jumps back to back at 1 kHz real time, recording on")
    print(f"samples published per stream: {r['published']}; received: {r['received']}; lost: {r['lost']}")
    if any(r["lost"].values()) or r["failures"]:
        ok = False
        print(f"FAIL: lost samples or refused commands {r['failures'][:5]}")
    marks = r["marks"]
    print("node RSS (KiB) per minute: " + ", ".join(f"{m[1]}" for m in marks))
    if len(marks) >= 3:
        (t1, rss1, _, _), (t2, rss2, _, _) = marks[1], marks[-1]
        growth = (rss2 - rss1) / 1024 / ((t2 - t1) / 3600)
        print(f"RSS growth after the first minute: {growth:+.2f} MiB/h")
        if growth >= 1.0:
            ok = False
            print("FAIL: RSS grows by 1 MiB/h or more")
    else:
        print("RSS growth: needs at least 2 minutes")
    (_, _, cpu_a, n_a), (_, _, cpu_b, n_b) = marks[0], marks[-1]
    if n_b > n_a:
        print(f"node CPU per jump: {(cpu_b - cpu_a) / (n_b - n_a) * 1e3:.2f} ms "
              f"({(cpu_b - cpu_a) / (marks[-1][0] - marks[0][0]) * 100:.1f} % of a core)")
    ns = r["ns"]
    want = {f"{ns}/{s}": r["published"] for s in ("pressures", "flows", "piston_state")}
    want[f"{ns}/jump_result"] = r["results"]
    want[f"{ns}/jump"] = r["commands"]
    got = {t: r["in_bag"].get(t) for t in want}
    print(f"bag message counts: {got} (published: {want})")
    if got != want:
        ok = False
        print("FAIL: the bag does not hold what was published")
    if r["exit_code"] != 0:
        ok = False
        print(f"FAIL: the node exited {r['exit_code']}:\n{r['log_tail']}")
    print("soak: OK" if ok else "soak: FAILED")
    return ok


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--minutes", type=float, default=1.0)
    ap.add_argument("--dir", help="where the bag goes (default: a temporary directory, removed after)")
    args = ap.parse_args()
    if not conftest.NODE_BIN.exists():
        sys.exit(f"{conftest.NODE_BIN} missing: cargo build --release")
    if args.dir:
        ok = report(soak(args.minutes, args.dir))
    else:
        with tempfile.TemporaryDirectory(prefix="hopper_soak_") as d:
            ok = report(soak(args.minutes, d))
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
