"""hopper_node on a lossy network, before/after in one run (not a pass/fail test).

    cargo build --release --bins && source launch_scripts/ros_env.sh
    python tests/bench_faults.py [--before OTHER_HOPPER_NODE] [--jumps 200] [--jumps-both 50]

The node and an rclpy client (Fast DDS) run in separate processes under the faultnet
LD_PRELOAD shim (tests/faultnet/faultnet.c). Each build (target/release/hopper_node, and
--before's if given) is measured in turn, setting by setting, in the same run:

1. Latency: jump command -> JumpResult at the client, with the node's default settings
   (real time), at 0 %, 20 % and 40 % loss of the node's outgoing datagrams, and at 20 %
   and 40 % both ways (both processes' outgoing datagrams). p50 / p90 / p99 / max and
   commands unanswered within 10 s. A command the client loses waits for Fast DDS's own
   heartbeat (3 s), so both-ways p99 is the client's, not the node's.
2. Idle traffic: datagrams/s the node sends (and the client), matched, 20 s, no jumps.
3. The 1 kHz stream after a 2 s blackout of the node in the middle of a jump (real time
   x 0.1): its last state sample and its JumpResult, after the blackout's end.
4. A 25 s blackout of the node (Fast DDS's lease is 20 s): commands then sent every 3 s
   by the same client, 8 of them, and how many are answered.
"""

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import faults  # noqa: E402

DOMAIN = int(os.environ.get("HOPPER_TEST_DOMAIN_ID", 1 + os.getpid() % 100))


def ms(v):
    return "-" if v is None else f"{v * 1e3:.0f} ms"


def session(binary, workdir, node_faults=None, client_faults=None, ros_args=()):
    nf = faults.Faults(workdir, "node", **(node_faults or {}))
    cf = faults.Faults(workdir, "client", **(client_faults or {}))
    node = faults.Node(DOMAIN, ros_args, env=nf.env, binary=binary)
    try:
        client = faults.Client(DOMAIN, node.ns, env=cf.env, ready_timeout=60)
    except BaseException:
        node.stop()
        raise
    return node, client, nf, cf


def latency(binary, workdir, n, node_loss, client_loss, seed):
    node, client, _, _ = session(binary, workdir, {"send_loss": node_loss, "seed": seed},
                                 {"send_loss": client_loss, "seed": seed + 1})
    lat, lost = [], 0
    try:
        for i in range(1, n + 1):
            t0 = client.jump(float(i))
            got = client.wait_result(float(i), 10)
            if got:
                lat.append(got[1] - t0)
            else:
                lost += 1
            time.sleep(0.02)
    finally:
        client.close()
        node.stop()
    return lat, lost


def idle(binary, workdir, seconds=20.0):
    node, client, nf, cf = session(binary, workdir)
    try:
        time.sleep(3.0)
        a, ca = nf.stats(), cf.stats()
        t0 = time.monotonic()
        time.sleep(seconds)
        b, cb = nf.stats(), cf.stats()
        dt = time.monotonic() - t0
    finally:
        client.close()
        node.stop()
    return (b["sent"] - a["sent"]) / dt, (cb["sent"] - ca["sent"]) / dt


def blackout_mid_jump(binary, workdir):
    node, client, nf, _ = session(binary, workdir, ros_args=["-p", "real_time_factor:=0.1"])
    try:
        client.jump(1.0)
        time.sleep(0.2)
        nf.blackout(True)
        time.sleep(2.0)
        nf.blackout(False)
        end = time.monotonic()
        got = client.wait_result(1.0, 10)
        n = got[0]["sample_count"] if got else 0
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline:
            st = client.stats()
            if all(st[s].get("1", {}).get("count", 0) >= n for s in ("pressures", "flows", "piston_state")):
                break
            time.sleep(0.05)
        last = max(st[s]["_last_rx"] or 0 for s in ("pressures", "flows", "piston_state"))
        counts = [st[s].get("1", {}).get("count", 0) for s in ("pressures", "flows", "piston_state")]
    finally:
        client.close()
        node.stop()
    return (got[1] - end if got else None), last - end, counts, n


def outage(binary, workdir, seconds=25.0, commands=8):
    node, client, nf, _ = session(binary, workdir)
    try:
        client.jump(1.0)
        client.wait_result(1.0, 10)
        nf.blackout(True)
        time.sleep(seconds)
        nf.blackout(False)
        end = time.monotonic()
        first = None
        for i in range(2, 2 + commands):
            client.jump(float(i))
            got = client.wait_result(float(i), 3.0)
            if got and first is None:
                first = got[1] - end
        time.sleep(3.0)
        answered = [r for r, t in client.results if t > end]
    finally:
        client.close()
        node.stop()
    return len(answered), sum(r["success"] for r in answered), first


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--before", help="another hopper_node build to measure beside this one")
    ap.add_argument("--jumps", type=int, default=200, help="jumps per node-side setting")
    ap.add_argument("--jumps-both", type=int, default=50, help="jumps per both-ways setting")
    ap.add_argument("--skip", default="", help="comma-separated parts to skip: latency,idle,blackout,outage")
    args = ap.parse_args()
    builds = [("after", str(faults.NODE_BIN))]
    if args.before:
        builds.insert(0, ("before", args.before))
    skip = set(args.skip.split(","))
    workdir = tempfile.mkdtemp(prefix="bench_faults_")
    print(f"ROS_DOMAIN_ID {DOMAIN}; builds: {builds}", flush=True)

    if "latency" not in skip:
        settings = [("0 %", 0.0, 0.0, args.jumps), ("node 20 %", 0.2, 0.0, args.jumps),
                    ("node 40 %", 0.4, 0.0, args.jumps), ("both 20 %", 0.2, 0.2, args.jumps_both),
                    ("both 40 %", 0.4, 0.4, args.jumps_both)]
        print("\nlatency, jump command -> JumpResult (real time):")
        print("| loss | build | n | p50 | p90 | p99 | max | unanswered |")
        print("|---|---|---|---|---|---|---|---|")
        for k, (name, nl, cl, n) in enumerate(settings):
            for label, binary in builds:
                lat, lost = latency(binary, workdir, n, nl, cl, seed=100 + k)
                p = (lambda q: faults.pct(lat, q)) if lat else (lambda q: None)
                print(f"| {name} | {label} | {n} | {ms(p(50))} | {ms(p(90))} | {ms(p(99))} | "
                      f"{ms(max(lat) if lat else None)} | {lost} |", flush=True)

    if "idle" not in skip:
        print("\nidle traffic, datagrams/s sent (20 s, matched, no jumps):")
        for label, binary in builds:
            node_rate, client_rate = idle(binary, workdir)
            print(f"  {label}: node {node_rate:.1f}/s, client {client_rate:.1f}/s", flush=True)

    if "blackout" not in skip:
        print("\n2 s blackout of the node mid-jump (real time x 0.1), after its end:")
        for label, binary in builds:
            for _ in range(3):
                res, last, counts, n = blackout_mid_jump(binary, workdir)
                print(f"  {label}: JumpResult {ms(res)}, last state sample {ms(last)}, "
                      f"samples {counts} of {n} per stream", flush=True)

    if "outage" not in skip:
        print("\n25 s blackout of the node, then 8 commands 3 s apart from the same client:")
        for label, binary in builds:
            answered, ok, first = outage(binary, workdir)
            print(f"  {label}: {answered} of 8 answered ({ok} jumped, the rest refused while a "
                  f"jump ran); first answer {ms(first)} after the end", flush=True)


if __name__ == "__main__":
    main()
