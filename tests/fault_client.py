"""A jump client in its own process, for the fault tests (tests/faults.py starts it,
usually under the faultnet LD_PRELOAD shim).

    python tests/fault_client.py [--vendor rclpy|cyclone] [--ns /hopper_actuator]

It subscribes to ~/pressures, ~/flows, ~/piston_state (reliable, volatile, keep_last
5000) and ~/jump_result (reliable, transient local, keep_last 10), publishes ~/jump
(reliable, volatile, keep_last 10), and speaks JSON lines:
  stdin  "jump T"   publish a max-effort JumpCommand with target T (echoed in its result)
         "matched"  report whether the node's endpoints are matched now
         "stats"    report the state samples received so far, per stream and jump
         "quit"
  stdout {"ready": ...}, {"result": {...}, "t": monotonic}, {"sent": T, "t": ...},
         {"matched": bool}, {"stats": {stream: {jump_id: {count, distinct, in_order},
         "_jumps_in_order": bool, "_last_rx": monotonic time of its latest sample}}}
The domain is ROS_DOMAIN_ID. With --vendor cyclone the client is Eclipse Cyclone DDS
(tests/cyclone_client.py) instead of rclpy with Fast DDS.
"""

import argparse
import json
import os
import sys
import threading
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

OUT = threading.Lock()


def emit(obj):
    with OUT:
        sys.stdout.write(json.dumps(obj) + "\n")
        sys.stdout.flush()


class Streams:
    """State samples per stream: (jump_id, time) in arrival order."""

    def __init__(self):
        self.lock = threading.Lock()
        self.samples = {"pressures": [], "flows": [], "piston_state": []}
        self.last_rx = {}  # stream -> monotonic time of its latest sample

    def add(self, stream, jump_id, t):
        with self.lock:
            self.samples[stream].append((jump_id, t))
            self.last_rx[stream] = time.monotonic()

    def stats(self):
        out = {}
        with self.lock:
            for stream, xs in self.samples.items():
                per_jump = {}
                for jid, t in xs:
                    per_jump.setdefault(str(jid), []).append(t)
                out[stream] = {
                    jid: {
                        "count": len(ts),
                        "distinct": len(set(ts)),
                        "in_order": all(b > a for a, b in zip(ts, ts[1:])),
                    }
                    for jid, ts in per_jump.items()
                }
                # jump ids never go back within a stream
                ids = [j for j, _ in xs]
                out[stream]["_jumps_in_order"] = all(b >= a for a, b in zip(ids, ids[1:]))
                out[stream]["_last_rx"] = self.last_rx.get(stream)
        return out


def result_dict(r):
    return {
        "jump_id": int(r.jump_id),
        "success": bool(r.success),
        "message": str(r.message),
        "target": float(r.target),
        "kinetic_energy": float(r.kinetic_energy),
        "sample_count": int(r.sample_count),
    }


class RclpyClient:
    def __init__(self, ns, streams):
        import rclpy
        from hopper_actuator.msg import Flows, JumpCommand, JumpResult, PistonState, Pressures
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

        self.JumpCommand = JumpCommand
        self.rclpy = rclpy
        self.ctx = rclpy.context.Context()
        rclpy.init(context=self.ctx, domain_id=int(os.environ.get("ROS_DOMAIN_ID", "0")))
        self.node = rclpy.create_node(f"fault_client_{os.getpid()}", context=self.ctx)

        def qos(durability, depth):
            return QoSProfile(reliability=ReliabilityPolicy.RELIABLE, durability=durability,
                              history=HistoryPolicy.KEEP_LAST, depth=depth)

        state = qos(DurabilityPolicy.VOLATILE, 5000)
        n = self.node
        self.subs = []
        for name, typ in (("pressures", Pressures), ("flows", Flows), ("piston_state", PistonState)):
            self.subs.append(n.create_subscription(
                typ, f"{ns}/{name}", lambda m, s=name: streams.add(s, m.jump_id, m.time), state))
        self.results = n.create_subscription(
            JumpResult, f"{ns}/jump_result",
            lambda m: emit({"result": result_dict(m), "t": time.monotonic()}),
            qos(DurabilityPolicy.TRANSIENT_LOCAL, 10))
        self.subs.append(self.results)
        self.pub = n.create_publisher(JumpCommand, f"{ns}/jump", qos(DurabilityPolicy.VOLATILE, 10))
        self.executor = SingleThreadedExecutor(context=self.ctx)
        self.executor.add_node(n)
        threading.Thread(target=self._spin, daemon=True).start()

    def _spin(self):
        while self.ctx.ok():
            try:
                self.executor.spin_once(timeout_sec=0.05)
            except Exception:  # shutting down
                if not self.ctx.ok():
                    return
                raise

    def matched(self):
        return self.pub.get_subscription_count() > 0 and all(s.get_publisher_count() > 0 for s in self.subs)

    def jump(self, target):
        cmd = self.JumpCommand()
        cmd.mode = 0
        cmd.target = float(target)
        self.pub.publish(cmd)

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()
        self.rclpy.shutdown(context=self.ctx)


class CycloneClient:
    """The same client on Eclipse Cyclone DDS (tests/cyclone_client.py): ~/pressures
    counted, results emitted."""

    def __init__(self, ns, streams):
        import cyclone_client

        self.dds = cyclone_client.Client(
            int(os.environ.get("ROS_DOMAIN_ID", "0")), ns, ("pressures",),
            lambda name, got: [streams.add(name, p.jump_id, p.time) for p in got],
            lambda r: emit({"result": result_dict(r), "t": time.monotonic()}))

    def matched(self):
        return self.dds.matched()

    def jump(self, target):
        self.dds.jump(target)

    def close(self):
        self.dds.close()


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--vendor", choices=["rclpy", "cyclone"], default="rclpy")
    ap.add_argument("--ns", default="/hopper_actuator")
    ap.add_argument("--ready-timeout", type=float, default=30.0)
    args = ap.parse_args()
    streams = Streams()
    client = (RclpyClient if args.vendor == "rclpy" else CycloneClient)(args.ns, streams)
    deadline = time.monotonic() + args.ready_timeout
    while not client.matched() and time.monotonic() < deadline:
        time.sleep(0.02)
    emit({"ready": client.matched()})
    for line in sys.stdin:
        cmd = line.split()
        if not cmd:
            continue
        if cmd[0] == "jump":
            client.jump(float(cmd[1]))
            emit({"sent": float(cmd[1]), "t": time.monotonic()})
        elif cmd[0] == "matched":
            emit({"matched": client.matched()})
        elif cmd[0] == "stats":
            emit({"stats": streams.stats()})
        elif cmd[0] == "quit":
            break
    client.close()


if __name__ == "__main__":
    main()
