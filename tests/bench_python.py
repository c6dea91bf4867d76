"""Speed of the Python package, in one run (a benchmark, not a test; docs/python.md has
the figures):

1. ``jump()`` from Python against the same Rust call (``simulate_with_baseline``, timed
   inside the extension over the same number of calls): the binding's cost per jump;
2. ``sweep()`` of the 7,604-jump Fig. 3 grid (10, 20, 40, 80 mL x 10 to 200 bar by 0.1 bar)
   against ``hopper_sim sweep`` of the same grid (to a CSV file, process start included);
3. ``HopperEnv.step`` at a 1 ms control period, pinned to one core: steps per second on
   the paper model and with every fidelity effect on, under an open/close hopping policy.

Each figure is the best of ``--rounds`` rounds (the machine is shared: the best round is
the one least disturbed).

    .venv/bin/python tests/bench_python.py [--rounds 5]
"""

import argparse
import os
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

import hopper_actuator as ha
from hopper_actuator import _native
from hopper_actuator.gym import HopperEnv

REPO = Path(__file__).resolve().parent.parent
SIM = Path(os.environ.get("HOPPER_SIM_BIN", REPO / "target" / "release" / "hopper_sim"))


def best(f, rounds):
    return min(f() for _ in range(rounds))


def bench_jump(rounds, n=3000):
    def python():
        t = time.perf_counter()
        for _ in range(n):
            ha.jump()
        return (time.perf_counter() - t) / n

    py, rust = [], []
    for _ in range(rounds):  # interleaved, so both see the same load
        py.append(python())
        rust.append(_native._time_rust_jump(None, n))
    return min(py), min(rust)


def bench_sweep(rounds):
    volumes = "10mL,20mL,40mL,80mL"
    precharge = "10bar:200bar:0.1bar"
    with tempfile.TemporaryDirectory() as d:
        csv = Path(d) / "fig3.csv"
        cli = [str(SIM), "sweep", "--volumes", volumes, "--precharge", precharge, "--csv", str(csv)]
        subprocess.run(cli, check=True, capture_output=True)
        rows = sum(1 for _ in open(csv)) - 1
        grid = np.loadtxt(csv, delimiter=",", skiprows=1, usecols=(0, 1))
    vols = sorted(set(grid[:, 0]))
    pres = list(grid[: rows // len(vols), 1])
    assert len(vols) * len(pres) == rows == 7604, rows

    def python():
        t = time.perf_counter()
        ha.sweep(None, vols, pres)
        return time.perf_counter() - t

    def sim():
        with tempfile.TemporaryDirectory() as d:
            t = time.perf_counter()
            subprocess.run(cli[:-1] + [str(Path(d) / "fig3.csv")], check=True, capture_output=True)
            return time.perf_counter() - t

    py, cl = [], []
    for _ in range(rounds):
        py.append(python())
        cl.append(sim())
    return rows, min(py), min(cl)


def hop_policy(obs):
    """Open in stance while extending, retract in flight, closed otherwise."""
    phase, x, v = obs[7], obs[0], obs[1]
    if phase == 0 and v >= 0:
        return OPEN
    return RETRACT if phase == 1 and x > 0.08 else CLOSED


OPEN, CLOSED, RETRACT = (np.array([u], dtype=np.float32) for u in (1.0, 0.0, -1.0))


def bench_env(params, rounds, seconds=1.0):
    env = HopperEnv(params, max_hops=10**6, max_time=1e6)

    def run():
        obs, _ = env.reset(seed=0)
        n, t = 0, time.perf_counter()
        while time.perf_counter() - t < seconds:
            for _ in range(1000):
                obs, r, terminated, truncated, info = env.step(hop_policy(obs))
                if terminated or truncated:
                    obs, _ = env.reset()
            n += 1000
        return -n / (time.perf_counter() - t)

    rate = -best(run, rounds)
    return rate, env.core.hops


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rounds", type=int, default=5)
    a = ap.parse_args()
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
    print(f"load average before: {os.getloadavg()[0]:.2f} (2 cores)")
    py, rust = bench_jump(a.rounds)
    print(f"jump(): {py * 1e6:.2f} us from Python, {rust * 1e6:.2f} us in Rust: +{(py - rust) * 1e6:.2f} us")
    # The sweep runs on every core (as hopper_sim does): lift the pin for it.
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, range(os.cpu_count()))
    rows, py_s, cli_s = bench_sweep(a.rounds)
    print(f"sweep() of {rows} jumps: {py_s * 1e3:.1f} ms; hopper_sim sweep: {cli_s * 1e3:.1f} ms; ratio {py_s / cli_s:.3f}")
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
    for name, params in [("paper model", ha.Params()), ("every fidelity effect", ha.Params.every_effect())]:
        rate, hops = bench_env(params, a.rounds)
        print(f"HopperEnv.step at 1 ms, {name}: {rate:,.0f} steps/s (one core; {hops} hops in the last round)")
    print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
