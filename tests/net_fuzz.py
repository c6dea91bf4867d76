"""Network-level fuzzing of hopper_node (issue 12, item 6b): random, truncated and
bit-flipped RTPS datagrams, mutated from real ones captured on the loopback interface,
sent to the node's own unicast ports on 127.0.0.1 only (never to a multicast group or
any other address), with a bounded count and duration. Not yet a test of the suite: the campaign still
takes the node to ~2 GB and unresponsive (README, "DDS robustness"). Run it against a
node it starts:

    python tests/net_fuzz.py [--datagrams 100000] [--seconds 120]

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


class Capture:
    """Collects RTPS payloads of UDP datagrams seen on `lo` (both directions) while
    running, for seeds."""

    def __init__(self, limit=2000):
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


def campaign(ports, seeds, datagrams=100_000, seconds=120.0, rng_seed=12):
    """Sends `datagrams` mutated datagrams round-robin to `ports` on 127.0.0.1, stopping
    early after `seconds`. Returns (sent, elapsed s)."""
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
            if sent % 2000 == 0:
                time.sleep(0.01)  # let the node's socket drain now and then
    finally:
        sock.close()
    return sent, time.monotonic() - t0


def rss_kib(pid):
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    raise RuntimeError("no VmRSS")


def main():
    import argparse
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import conftest

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--datagrams", type=int, default=100_000)
    ap.add_argument("--seconds", type=float, default=120.0)
    args = ap.parse_args()
    ros = conftest.Ros(single_threaded=True)
    cap = Capture()
    h = conftest.HopperNode(ros, ["-p", "real_time_factor:=0.0"])
    try:
        before, *_ = h.jump()
        seeds = cap.stop() or synthetic_seeds()
        ports = node_unicast_ports(h.proc.pid)
        rss0 = rss_kib(h.proc.pid)
        sent, el = campaign(ports, seeds, args.datagrams, args.seconds)
        time.sleep(1.0)
        rss1 = rss_kib(h.proc.pid)
        after, p, f, x = h.jump()
        print(f"seeds: {len(seeds)} ({'captured' if cap.error is None else f'synthetic: {cap.error}'})")
        print(f"ports {ports}: {sent} datagrams in {el:.1f} s; node alive: {h.proc.poll() is None}")
        print(f"RSS {rss0} -> {rss1} KiB; jump after: success {after.success}, "
              f"takeoff {after.takeoff_velocity} m/s (before {before.takeoff_velocity}), {len(p)} samples")
    finally:
        h.stop()
        ros.shutdown()


if __name__ == "__main__":
    main()
