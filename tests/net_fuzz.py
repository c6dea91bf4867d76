"""Network-level fuzzing of hopper_node (issue 12, item 6b): random, truncated and
bit-flipped RTPS datagrams, mutated from real ones captured on the loopback interface,
sent to the node's own unicast ports on 127.0.0.1 only (never to a multicast group or
any other address), with a bounded count, rate and duration; then a jump from a fresh
process (launch_scripts/send_jump.py), the node's RSS, and SIGINT. tests/test_net_fuzz.py
runs 100,000 datagrams in the suite. By hand, against a node it starts (HOPPER_NODE_BIN
for another build, e.g. a before/after):

    python tests/net_fuzz.py [--datagrams 100000] [--rate 5000] [--seconds 120] [--seed 12]

Capturing needs a packet socket on `lo` (root, or CAP_NET_RAW); without one the seeds
are built from scratch (an RTPS header and real submessage ids), which is said in the
output.
"""

import os
import random
import socket
import struct
import threading
import time

LOOPBACK = "127.0.0.1"
ETH_P_ALL = 0x0003


def node_unicast_ports(pid):
    """The UDP ports the process `pid` has bound on a unicast address (0.0.0.0 or
    127.0.0.1): its RTPS discovery and user-traffic unicast ports. Multicast ports (7400
    + 250 d, 7401 + 250 d) are left out: only the node's own ports are targets."""
    inodes = set()
    fd_dir = f"/proc/{pid}/fd"
    for fd in os.listdir(fd_dir):
        try:
            link = os.readlink(os.path.join(fd_dir, fd))
        except OSError:
            continue
        if link.startswith("socket:["):
            inodes.add(link[8:-1])
    ports = set()
    with open("/proc/net/udp") as f:
        next(f)
        for line in f:
            cols = line.split()
            local, inode = cols[1], cols[9]
            if inode not in inodes:
                continue
            ip_hex, port_hex = local.split(":")
            port = int(port_hex, 16)
            ports.add(port)
    # RTPS: 7400 + 250 d (+1) are the multicast ports; all others are participant unicast.
    return sorted(p for p in ports if (p - 7400) % 250 not in (0, 1))


def domain_ports(domain_id):
    """The UDP ports RTPS uses on ROS domain `domain_id` (7400 + 250 d, the next 250):
    its multicast ports and every participant's unicast ones."""
    base = 7400 + 250 * domain_id
    return range(base, base + 250)


class Capture:
    """Collects RTPS payloads of UDP datagrams seen on `lo` (both directions) while
    running, for seeds: only those to or from a port of `domain_id`. Others on the
    machine (another test run, a soak) must not become seeds: a mutated copy of their
    discovery announcements would make the node under test find them and publish to
    them across domains."""

    def __init__(self, domain_id, limit=2000):
        self.ports = domain_ports(domain_id)
        self.limit = limit
        self.payloads = []
        self.error = None
        self._stop = False
        try:
            self.sock = socket.socket(socket.AF_PACKET, socket.SOCK_RAW, socket.ntohs(ETH_P_ALL))
            self.sock.bind(("lo", 0))
            self.sock.settimeout(0.1)
        except (PermissionError, OSError, AttributeError) as e:
            self.sock = None
            self.error = e
            return
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self):
        while not self._stop and len(self.payloads) < self.limit:
            try:
                frame = self.sock.recv(65535)
            except socket.timeout:
                continue
            # lo frames: 14-byte Ethernet header, then IPv4.
            if len(frame) < 14 + 20 + 8 or frame[12:14] != b"\x08\x00":
                continue
            ip = frame[14:]
            ihl = (ip[0] & 0x0F) * 4
            if ip[9] != 17:  # UDP
                continue
            udp = ip[ihl:]
            sport, dport = struct.unpack("!HH", udp[:4])
            if sport not in self.ports and dport not in self.ports:
                continue
            payload = udp[8:]
            if payload[:4] == b"RTPS":
                self.payloads.append(bytes(payload))

    def stop(self):
        self._stop = True
        if self.sock is not None:
            self.thread.join(timeout=2)
            self.sock.close()
        return self.payloads


def synthetic_seeds():
    """RTPS datagrams built by hand, when nothing could be captured: the header and one
    submessage of each kind the node parses (DATA 0x15, DATA_FRAG 0x16, HEARTBEAT 0x07,
    ACKNACK 0x06, GAP 0x08, INFO_TS 0x09, INFO_DST 0x0e)."""
    header = b"RTPS" + bytes([2, 3, 1, 15]) + os.urandom(12)
    seeds = []
    for sid in (0x15, 0x16, 0x07, 0x06, 0x08, 0x09, 0x0E):
        body = os.urandom(random.randrange(0, 64))
        seeds.append(header + bytes([sid, 0x01]) + struct.pack("<H", len(body)) + body)
    return seeds


def mutate(rng, seed):
    """One hostile datagram from a real one."""
    d = bytearray(seed)
    kind = rng.randrange(6)
    if kind == 0 and len(d) > 1:  # truncated
        del d[rng.randrange(1, len(d)):]
    elif kind == 1:  # bit flips
        for _ in range(rng.randrange(1, 9)):
            i = rng.randrange(len(d))
            d[i] ^= 1 << rng.randrange(8)
    elif kind == 2:  # random bytes overwritten (past the RTPS header, mostly)
        for _ in range(rng.randrange(1, 17)):
            d[rng.randrange(min(20, len(d) - 1), len(d))] = rng.randrange(256)
    elif kind == 3:  # a 16- or 32-bit field (lengths, counts, ids) made extreme
        if len(d) >= 24:
            i = rng.randrange(20, len(d) - 3) & ~1
            v = rng.choice([0, 0xFFFF, 0x7FFF, 0xFFFFFFFF, 0x80000000, rng.randrange(1 << 32)])
            if rng.random() < 0.5:
                d[i:i + 2] = struct.pack("<H", v & 0xFFFF)
            else:
                d[i:i + 4] = struct.pack("<I", v & 0xFFFFFFFF)
    elif kind == 4:  # random tail / junk appended
        d += os.urandom(rng.randrange(1, 256))
    else:  # pure random after a valid RTPS header
        d = d[:20] + os.urandom(rng.randrange(0, 512))
    return bytes(d[:65000])


def campaign(ports, seeds, datagrams=100_000, seconds=120.0, rng_seed=12, progress=None,
             rate=5000.0):
    """Sends `datagrams` mutated datagrams round-robin to `ports` on 127.0.0.1 at about
    `rate` per second, stopping early after `seconds`; calls `progress(sent)` every
    10,000. Returns (sent, elapsed s)."""
    assert ports and seeds
    rng = random.Random(rng_seed)
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sent = 0
    t0 = time.monotonic()
    try:
        while sent < datagrams and time.monotonic() - t0 < seconds:
            d = mutate(rng, rng.choice(seeds))
            try:
                sock.sendto(d, (LOOPBACK, ports[sent % len(ports)]))
            except OSError:
                time.sleep(0.001)  # e.g. ENOBUFS; the datagram is not counted
                continue
            sent += 1
            if sent % 100 == 0:  # pace: the node reads them rather than the kernel dropping them
                ahead = t0 + sent / rate - time.monotonic()
                if ahead > 0:
                    time.sleep(ahead)
            if progress is not None and sent % 10_000 == 0:
                progress(sent)
    finally:
        sock.close()
    return sent, time.monotonic() - t0


def node_pid(pid):
    """`pid`, or the hopper_node process below it when the binary is started through a
    wrapper (HOPPER_NODE_BIN=a script running e.g. heaptrack)."""
    todo = [pid]
    while todo:
        p = todo.pop()
        try:
            with open(f"/proc/{p}/comm") as f:
                if f.read().strip() == "hopper_node":
                    return p
            with open(f"/proc/{p}/task/{p}/children") as f:
                todo += [int(c) for c in f.read().split()]
        except OSError:
            continue
    return pid


def rss_kib(pid):
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    raise RuntimeError("no VmRSS")


def udp_drops(ports):
    """The kernel's drop counters of the sockets bound to `ports` (datagrams that found
    the receive buffer full), summed: sent minus this is what the node read."""
    total = 0
    with open("/proc/net/udp") as f:
        next(f)
        for line in f:
            cols = line.split()
            if int(cols[1].split(":")[1], 16) in ports:
                total += int(cols[-1])
    return total


def fresh_process_jump(repo, domain_id, timeout=30.0):
    """One max-effort jump sent by a new process (launch_scripts/send_jump.py, as a user's
    `ros2 topic pub` would be: a new participant, GUIDs the campaign never saw). Returns
    its JumpResult fields as strings, or None with the process's output."""
    import subprocess
    import sys

    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id))
    r = subprocess.run(
        [sys.executable, str(repo / "launch_scripts" / "send_jump.py"), "--timeout", str(timeout)],
        env=env, capture_output=True, text=True, timeout=timeout + 15,
    )
    fields = dict(line.split(": ", 1) for line in r.stdout.splitlines() if ": " in line)
    return (fields if r.returncode == 0 else None), r.stdout + r.stderr


def run(datagrams=100_000, seconds=120.0, rng_seed=12, rate=5000.0, log=print):
    """The whole campaign against a node it starts: a jump, the datagrams, then a jump from
    a fresh process. Returns a dict of what was measured."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import conftest

    ros = conftest.Ros(single_threaded=True)
    cap = Capture(conftest.DOMAIN_ID)
    h = conftest.HopperNode(ros, ["-p", "real_time_factor:=0.0"])
    out = {}
    try:
        before, *_ = h.jump()
        seeds = cap.stop() or synthetic_seeds()
        out["seeds"] = len(seeds)
        out["seeds_captured"] = cap.error is None
        pid = node_pid(h.proc.pid)
        ports = node_unicast_ports(pid)
        out["ports"] = ports
        rss0 = rss_kib(pid)
        drops0 = udp_drops(ports)
        rss_trace = []

        def progress(n):
            rss_trace.append((n, rss_kib(pid)))
            log(f"  {n} sent, RSS {rss_trace[-1][1]} KiB")

        sent, el = campaign(ports, seeds, datagrams, seconds, rng_seed, progress, rate)
        time.sleep(1.0)
        out.update(sent=sent, seconds=el, dropped=udp_drops(ports) - drops0)
        out.update(rss0_kib=rss0, rss1_kib=rss_kib(pid), rss_trace=rss_trace)
        out["alive"] = h.proc.poll() is None
        out["before"] = before
        out["after"], out["after_output"] = fresh_process_jump(conftest.REPO, conftest.DOMAIN_ID)
        log(f"seeds: {len(seeds)} ({'captured' if cap.error is None else f'synthetic: {cap.error}'})")
        log(f"ports {ports}: {sent} datagrams in {el:.1f} s, {out['dropped']} dropped by the "
            f"kernel (buffer full), {sent - out['dropped']} read; node alive: {out['alive']}")
        log(f"RSS {rss0} -> {out['rss1_kib']} KiB")
        a = out["after"]
        log(f"jump before: takeoff {before.takeoff_velocity!r} m/s; jump after, from a fresh "
            f"process: {('takeoff ' + a['takeoff_velocity'] + ' m/s') if a else 'FAILED'}")
        if a is None:
            log(out["after_output"])
    finally:
        # SIGINT must still stop it (conftest kills it and raises after 10 s).
        try:
            h.stop()
            out["stopped_by_sigint"] = True
        except AssertionError:
            out["stopped_by_sigint"] = False
        log(f"stopped by SIGINT: {out['stopped_by_sigint']}")
        ros.shutdown()
    return out


def main():
    import argparse

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--datagrams", type=int, default=100_000)
    ap.add_argument("--seconds", type=float, default=120.0)
    ap.add_argument("--seed", type=int, default=12, help="the mutation RNG's seed")
    ap.add_argument("--rate", type=float, default=5000.0, help="datagrams per second")
    args = ap.parse_args()
    run(args.datagrams, args.seconds, args.seed, args.rate, log=lambda m: print(m, flush=True))


if __name__ == "__main__":
    main()
