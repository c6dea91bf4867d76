"""Known defects of hopper_sim that the reference catches, kept out of the pytest run
until src/ is fixed (then the case moves into test_widened.py's CASES and BOUNDS).

`python tests/reference/check_defects.py` prints each check and exits 1 while a defect is
still there, 0 once every one is gone.

defect_flight_stroke_end: 250 kg body, 60 mL at 110 bar, 2 hops (paper fidelity). Hop 2
ends at the stroke end with the gas still above alpha*p_s, so with the valve reversed in
flight the gas out-pushes it. The stroke end is a hard stop (the reference, paper_leg.py,
rests the piston on it while chamber A drains to tank); hopper_sim has no flight event at
the stroke end, so its free piston extends past the 100 mm stroke and p_b rises above the
supply.
"""

import csv
import json
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from paper_leg import PaperLeg  # noqa: E402
from params import Params  # noqa: E402

SIM = Path(__file__).resolve().parents[2] / "target" / "release" / "hopper_sim"


def defect_flight_stroke_end():
    """Returns (ok, lines): ok when hopper_sim keeps the piston within the stroke and
    agrees with the reference on the per-hop figures and the run's energies."""
    p = Params(mass=250.0, volume=60e-6, precharge=110e5)
    args = [str(SIM), "hop", "--hops", "2", *p.cli_args(), "--rtol", "1e-12"]
    d = json.loads(subprocess.run(args + ["--json"], capture_output=True, text=True, check=True).stdout)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "trace.csv"
        subprocess.run(args + ["--csv", str(path)], capture_output=True, check=True)
        rows = list(csv.DictReader(open(path)))
    ref = PaperLeg(p, vertical=True, hops=2).run()
    x_max = max(float(r["position_m"]) for r in rows)
    pb_max = max(float(r["p_b_Pa"]) for r in rows)
    lines = [f"hopper_sim: largest extension {x_max * 1e3:.2f} mm (stroke {p.stroke * 1e3:.0f} mm), "
             f"largest p_b {pb_max / 1e5:.1f} bar (supply {p.supply_pressure / 1e5:.0f} bar)"]
    h2 = ref.hops_result[1]
    lines.append(f"reference: hop 2 {h2['takeoff_reason']} at {h2['takeoff_time']:.6f} s, gas "
                 f"{ref.gas_pressure(ref.segment_at(h2['takeoff_time'] + 1e-9).sol(h2['takeoff_time'] + 1e-9)[2]) / 1e5:.1f} bar; "
                 f"events {[(k, round(float(t), 6)) for k, t in ref.events if k in ('stroke_stop', 'release', 'retracted')]}")
    worst = 0.0
    for s, h in zip(d["hops"], ref.hops_result):
        for k in ("takeoff_velocity", "apex_height", "touchdown_velocity", "supply_energy",
                  "landing_energy_recovered", "peak_chamber_b_pressure"):
            e = abs(s[k] - h[k]) / abs(h[k])
            worst = max(worst, e)
            if e > 1e-9:
                lines.append(f"  hop {h['index']} {k}: hopper_sim {s[k]:.10g}, reference {h[k]:.10g} (rel {e:.1e})")
    for k, ours in (("supply", ref.supply_energy()), ("friction", ref.friction_energy())):
        e = abs(d["energy"][k] - ours) / abs(ours)
        worst = max(worst, e)
        lines.append(f"  run {k}: hopper_sim {d['energy'][k]:.6f} J, reference {ours:.6f} J (rel {e:.1e})")
    ok = x_max <= p.stroke * (1 + 1e-12) and pb_max <= p.supply_pressure and worst < 1e-9
    return ok, lines


if __name__ == "__main__":
    failed = 0
    for check in (defect_flight_stroke_end,):
        ok, lines = check()
        print(f"{check.__name__}: {'fixed' if ok else 'DEFECT PRESENT'}")
        for line in lines:
            print("  " + line)
        failed += not ok
    sys.exit(1 if failed else 0)
