#!/usr/bin/env python3
"""Soak: hopper_node jumping back to back for N minutes, nothing lost, memory flat.

    source launch_scripts/ros_env.sh && python3 tests/soak.py --minutes 60

Runs target/release/hopper_node at `state_rate_hz:=1000.0 real_time_factor:=1.0` with
`record.path` set (and `record.max_bag_duration`, `--max-bag-duration`, 60 s unless told:
every jump is flushed as a closed chunk, whose index entry the MCAP writer keeps until
the file closes, and a split closes it). The client is Eclipse Cyclone DDS in this process
(the types of tests/test_interop_cyclone.py), which takes the samples in batches: rclpy's
executor, one callback a sample, keeps up with about 900 samples a second, less than the
3 x 74 samples of 5 jumps a second. It subscribes to every stream the node publishes
(Pressures, Flows, PistonState at 1 kHz, JumpResult), sends default jumps at `--rate`
jumps a second (5 unless told; each once the last one is answered, never faster than the
rate), counts every state sample by its jump_id, until N minutes are up, and reports:
- samples published (JumpResult.sample_count per stream) and received, and the difference
  (lost: must be 0);
- the node's resident memory (VmRSS from /proc) every minute, and its growth after the
  first minute (the least-squares slope through those samples), extrapolated to an hour (must be under 0.5 MiB per hour; judged only on
  runs of 5 minutes or more, where a page or two of allocator slack is not the trend);
- the node's CPU time per jump (utime + stime from /proc);
- the bag's message count per topic (metadata.yaml, over all its files), which must equal
  what was published.
Exits 1 if anything is lost, the bag disagrees, or the memory grows. Not collected by
pytest (no test_ prefix); tests/run_all.sh runs it for 1 minute.
"""

import argparse
import os
import sys
import tempfile
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import yaml  # noqa: E402

import cyclone_client  # noqa: E402
import faults  # noqa: E402
from conftest import DOMAIN_ID  # noqa: E402

TICK = os.sysconf("SC_CLK_TCK")
MIB = 1024 * 1024
STREAMS = ("pressures", "flows", "piston_state")


class Client:
    """The node's streams counted by jump_id, its results by target, and a jump writer
    (a Cyclone DDS client: tests/cyclone_client.py)."""

    def __init__(self, ns):
        self.lock = threading.Lock()
        self.counts = {name: {} for name in STREAMS}
        self.results = {}  # target -> JumpResult
        self.dds = cyclone_client.Client(DOMAIN_ID, ns, STREAMS, self._samples, self._result)

    def _samples(self, name, got):
        with self.lock:
            c = self.counts[name]
            for m in got:
                c[m.jump_id] = c.get(m.jump_id, 0) + 1

    def _result(self, m):
        with self.lock:
            self.results[m.target] = m

    def matched(self):
        return self.dds.matched()

    def jump(self, target):
        self.dds.jump(target)

    def result(self, target, timeout):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            with self.lock:
                if target in self.results:
                    return self.results.pop(target)
            time.sleep(0.001)
        raise AssertionError(f"jump {target} not answered within {timeout} s")

    def snapshot(self):
        with self.lock:
            return {name: dict(c) for name, c in self.counts.items()}

    def close(self):
        self.dds.close()


def cpu_seconds(pid):
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / TICK  # utime, stime


def rss_bytes(pid):
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) * 1024
    raise RuntimeError("no VmRSS")


def soak(minutes, bag, max_bag_duration, rate):
    args = ["-p", "state_rate_hz:=1000.0", "-p", "real_time_factor:=1.0", "-p", f"record.path:={bag}",
            "-p", f"record.max_bag_duration:={float(max_bag_duration)}"]
    node = faults.Node(DOMAIN_ID, args)
    client = Client(node.ns)
    try:
        deadline = time.monotonic() + 30
        while not client.matched():
            assert time.monotonic() < deadline and node.proc.poll() is None, "no match:\n" + node.output()
            time.sleep(0.05)
        pid = node.proc.pid
        expected = {}  # jump_id -> sample_count of each stream
        jumps = refused = 0
        rss = [(0.0, rss_bytes(pid))]
        t0 = time.monotonic()
        c0 = cpu_seconds(pid)
        next_mark = 60.0
        while time.monotonic() - t0 < minutes * 60.0:
            # Paced: jump k is sent at t0 + k / rate at the earliest.
            k = jumps + refused
            wait = t0 + k / rate - time.monotonic()
            if wait > 0:
                time.sleep(wait)
            client.jump(float(k + 1))
            result = client.result(float(k + 1), 30.0)
            if not result.success:
                refused += 1
                continue
            jumps += 1
            expected[result.jump_id] = result.sample_count
            elapsed = time.monotonic() - t0
            if elapsed >= next_mark:
                rss.append((elapsed, rss_bytes(pid)))
                counts = client.snapshot()
                missing = sum(n - counts[s].get(j, 0) for s in STREAMS for j, n in expected.items()
                              if j != result.jump_id)
                print(
                    f"{elapsed / 60:5.1f} min: {jumps} jumps ({jumps / elapsed:.2f}/s), "
                    f"RSS {rss[-1][1] / MIB:.2f} MiB, samples not yet in {missing}",
                    flush=True,
                )
                next_mark += 60.0
        cpu = cpu_seconds(pid) - c0
        wall = time.monotonic() - t0
        rss.append((wall, rss_bytes(pid)))
        # The last samples may still be on their way.
        deadline = time.monotonic() + 10.0
        while time.monotonic() < deadline:
            counts = client.snapshot()
            if all(counts[s].get(j, 0) >= n for s in STREAMS for j, n in expected.items()):
                break
            time.sleep(0.05)
        time.sleep(0.2)  # anything beyond would be a duplicate
        counts = client.snapshot()
    finally:
        client.close()
        code = node.stop()
    assert code == 0, node.output()
    published = {s: sum(expected.values()) for s in STREAMS}
    received = {s: sum(counts[s].get(j, 0) for j in expected) for s in STREAMS}
    extra = {s: sum(n for j, n in counts[s].items() if j not in expected) for s in STREAMS}
    return dict(
        jumps=jumps, refused=refused, published=published, received=received, extra=extra, rss=rss, cpu=cpu,
        wall=wall, ns=node.ns
    )


def bag_counts(bag):
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    return {t["topic_metadata"]["name"]: t["message_count"] for t in meta["topics_with_message_count"]}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=1.0, help="how long to jump (min)")
    ap.add_argument("--rate", type=float, default=5.0, help="jumps a second at most")
    ap.add_argument("--max-bag-duration", type=float, default=60.0,
                    help="record.max_bag_duration (s): split the bag this often; 0 = one file")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        bag = Path(tmp) / "soak"
        r = soak(args.minutes, bag, args.max_bag_duration, args.rate)
        counts = bag_counts(bag)
        size = sum(f.stat().st_size for f in bag.iterdir())
        files = len(list(bag.glob("*.mcap")))

    ok = True
    sent, got = sum(r["published"].values()), sum(r["received"].values())
    print(
        f"{r['jumps']} jumps in {r['wall'] / 60:.1f} min ({r['jumps'] / r['wall']:.2f}/s, {r['refused']} "
        f"refused); samples published {sent}, received {got}, lost {sent - got}, "
        f"duplicated or unknown {sum(r['extra'].values())}"
    )
    ok &= sent == got and r["refused"] == 0 and sum(r["extra"].values()) == 0
    print(f"node CPU {r['cpu'] / max(r['jumps'], 1) * 1e3:.1f} ms per jump ({r['cpu'] / r['wall'] * 100:.1f} % of a core)")
    print("RSS " + ", ".join(f"{t / 60:.0f} min {b / MIB:.2f} MiB" for t, b in r["rss"]))
    # The trend: a least-squares line through the samples from the first minute on (the
    # heap is trimmed every 30 s, so single samples scatter by a few hundred KiB).
    pts = [(t, b) for t, b in r["rss"] if t >= 60.0]
    if len(pts) >= 2 and pts[-1][0] - pts[0][0] >= 240.0:
        mt = sum(t for t, _ in pts) / len(pts)
        mb = sum(b for _, b in pts) / len(pts)
        slope = sum((t - mt) * (b - mb) for t, b in pts) / sum((t - mt) ** 2 for t, _ in pts)
        growth = slope * 3600.0
        print(f"RSS growth after the first minute (least squares over {len(pts)} samples): "
              f"{growth / MIB:+.3f} MiB per hour (limit 0.5)")
        ok &= growth < 0.5 * MIB
    else:
        print("RSS growth: not judged (under 5 minutes)")
    for name in STREAMS:
        topic = f"{r['ns']}/{name}"
        n = counts.get(topic, 0)
        print(f"bag {topic}: {n} messages, published {r['published'][name]}")
        ok &= n == r["published"][name]
    n = counts.get(f"{r['ns']}/jump_result", 0)
    print(f"bag {r['ns']}/jump_result: {n}, jumps {r['jumps'] + r['refused']}; bag {size / 1e6:.1f} MB "
          f"in {files} file(s)")
    ok &= n == r["jumps"] + r["refused"]
    print("soak OK" if ok else "SOAK FAILED")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
