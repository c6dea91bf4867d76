"""Independent reference of the paper-fidelity leg with a controller, with scipy: the
horizontal jump with a target-velocity cutoff and the vertical hopping leg (stance,
flight, touchdown, landing, several hops), with any valve opening and tank pressure.

Written from the paper (eq. 1-14, Table II), docs/hopping.md, docs/hopper_sim.md,
docs/node.md's parameter table and the `//!` headers of src/model/valve.rs,
paper_actuator.rs, accumulator.rs, load.rs and src/scenario/hop.rs, not from the Rust code.

Valve (valve.rs header; eq. 1-5): each metering edge q = u*q_n*sign(dp)*sqrt(|dp|/p_n),
  u > 0: P->A and B->T; u < 0: P->B and A->T; u = 0: no flow.
  Chamber B (incompressible, q_b = alpha*A_p*v out of B):
    u > 0: p_b = p_t + sign(v)*(alpha*A_p*v/(u*q_n))^2*p_n
    u < 0: p_b = p_s + sign(v)*(alpha*A_p*v/(|u|*q_n))^2*p_n   (above p_s when extending)
  Chamber A, accumulator holding (V_gas < V0): p_a = P0*(V0/V_gas)^n (eq. 9), the valve's
    flow into A q_v from the edge law, dV_gas/dt = A_p*v - q_v (eq. 7, 8, 10);
    empty (V_gas = V0): q_v = A_p*v, p_a by inverting the edge law (held at 0 below 0:
    cavitation), and it holds oil again once that p_a rises above P0.
  Supply flow: u > 0 the P->A edge, u < 0 the P->B edge (-alpha*A_p*v).
Load (eq. 13, 14): F = p_a*A_p - p_b*alpha*A_p; horizontal m*dv/dt = F - B*v;
  vertical stance m*dv/dt = F - B*v - m*g.
Controller (hop.rs header, hopping.md): valve open at the push opening (u = 1, fully
  open, unless hopper_sim's --opening says less) from the push's start;
  target velocity v_c (target height h: v_c = sqrt(2*g*h)): it closes when the load's
  velocity reaches v_c and the load leaves at v_c ("valve_cutoff").
  The push ends at separation (F - B*v falls to 0, or chamber A cavitates when the
  accumulator empties), at the stroke end, or at the cutoff.
Vertical leg, one hop:
  - stance: foot on the ground, body height z = x;
  - flight: body ballistic (z'' = -g); the massless piston moves at the v_p where
    F(v_p) = B*v_p (solved here by Brent's method on the monotone F(v) - B*v); the valve
    is reversed (u = -leg.reposition_opening) until x reaches leg.landing_extension, then
    closed (leg locked); a leg that took off at or below the landing extension is locked
    at once. THE STROKE ENDS ARE HARD STOPS (hopping.md: the cylinder's usable stroke):
    if the charged gas out-pushes the reversed valve at x = stroke, the piston rests on
    the stop (v_p = 0) while chamber A drains to tank, until F(0) falls to 0.
  - touchdown: foot height z - x falls to 0; the massless leg takes the body's velocity;
  - landing: valve closed, chamber A's oil goes into the accumulator (dV_gas/dt = A_p*v),
    chamber B is blocked and expands (cavitates: p_b = 0); m*dv/dt = F - B*v - m*g until
    v = 0 (the bottom), where the next push starts.
Per hop (sim/leg.rs docs): takeoff time, velocity, extension, height; apex (height above
  the takeoff point, time); touchdown time and velocity; supply energy from this push's
  start to the next push's (or the end); peak landing force (largest hydraulic leg force
  F in the landing); landing energy recovered (gas energy gained from touchdown to the
  bottom; gas energy (P*V - P0*V0)/(n - 1), eq. 11); peaks of F*v_p, p_a, p_b, P_gas
  from this push's start to the next one's.
The run ends at the bottom of the last hop's landing.

Conventions taken from the implementation's output (the trace), not from the docs:
  - in flight with the valve closed (leg locked) p_b is reported as 0 (chamber B blocked)
    and p_a as P_gas while the accumulator holds, 0 when it is empty; F = p_a*A_p - p_b*alpha*A_p
    with those values;
  - in the landing chamber B is at 0 (as derived above).
"""

import math

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq, minimize_scalar

from params import Params

RTOL = 1e-12
GRAVITY = 9.80665
X, V, GAS, Z, VZ, E_SUPPLY, E_FRICTION = range(7)


class Segment:
    """One smooth piece of the run: its solution (dense) and its mode."""

    def __init__(self, t0, t1, sol, mode):
        self.t0, self.t1, self.sol, self.mode = t0, t1, sol, mode


class PaperLeg:
    def __init__(self, p: Params, vertical=False, target_velocity=None, target_height=None,
                 hops=1, landing_extension=0.08, reposition_opening=1.0, gravity=GRAVITY,
                 stroke_stops=True, push_opening=1.0):
        self.p = p
        self.push_opening = push_opening
        self.vertical = vertical
        self.g = gravity if vertical else 0.0
        self.area = math.pi * p.piston_diameter**2 / 4.0
        self.alpha = (p.piston_diameter**2 - p.rod_diameter**2) / p.piston_diameter**2
        self.n = p.polytropic_index
        self.cutoff = target_velocity
        if target_height is not None:
            self.cutoff = math.sqrt(2.0 * self.g * target_height)
        self.hops = hops
        self.landing_extension = landing_extension
        self.reposition = reposition_opening
        self.stroke_stops = stroke_stops

    # --- component laws ----------------------------------------------------------------
    def gas_pressure(self, vg):
        return self.p.precharge * (self.p.volume / vg) ** self.n

    def gas_energy(self, vg):
        p = self.p
        if self.n == 1.0:
            return p.precharge * p.volume * math.log(p.volume / vg)
        return (self.gas_pressure(vg) * vg - p.precharge * p.volume) / (self.n - 1.0)

    def edge(self, u, dp):  # q = |u|*q_n*sign(dp)*sqrt(|dp|/p_n)
        p = self.p
        return abs(u) * p.rated_flow * math.copysign(math.sqrt(abs(dp) / p.rated_pressure_drop), dp)

    def inverse(self, u, q):  # dp with edge(u, dp) = q
        p = self.p
        return math.copysign((q / (abs(u) * p.rated_flow)) ** 2 * p.rated_pressure_drop, q)

    def hydraulics(self, v, vg, u, holding, landing=False):
        """(p_a, p_b, q_v into A, supply flow) at piston velocity v."""
        p, a, ab = self.p, self.area, self.alpha * self.area
        if u == 0.0:
            p_a = self.gas_pressure(vg) if holding else 0.0
            return p_a, 0.0, 0.0, 0.0
        if u > 0.0:
            p_b = p.tank_pressure + self.inverse(u, ab * v)
        else:
            p_b = p.supply_pressure - self.inverse(u, -ab * v)
        if holding:
            p_a = self.gas_pressure(vg)
            q_v = self.edge(u, p.supply_pressure - p_a) if u > 0 else -self.edge(u, p_a - p.tank_pressure)
        else:
            q_v = a * v
            if u > 0:
                p_a = p.supply_pressure - self.inverse(u, q_v)
            else:
                p_a = p.tank_pressure + self.inverse(u, -q_v)
            p_a = max(p_a, 0.0)
        supply = q_v if u > 0 else -ab * v
        if u > 0 and not holding and p_a == 0.0:
            supply = q_v = self.edge(u, p.supply_pressure)
        return p_a, p_b, q_v, supply

    def force(self, p_a, p_b):  # eq. 13
        return p_a * self.area - p_b * self.alpha * self.area

    def valve_only_pa(self, v, u):  # chamber A fed by the valve alone (accumulator empty)
        p = self.p
        if u > 0:
            return p.supply_pressure - self.inverse(u, self.area * v)
        return p.tank_pressure + self.inverse(u, -self.area * v)

    def piston_velocity(self, vg, u, holding):
        """Flight: the massless piston's v_p with F(v_p) = B*v_p (F - B*v is decreasing)."""
        def g(v):
            p_a, p_b, _, _ = self.hydraulics(v, vg, u, holding)
            return self.force(p_a, p_b) - self.p.viscous_friction * v
        lo, hi = -1.0, 1.0
        while g(lo) < 0.0:
            lo *= 2.0
        while g(hi) > 0.0:
            hi *= 2.0
        return brentq(g, lo, hi, xtol=1e-16, rtol=8.9e-16, maxiter=200)

    # --- the state in a mode -----------------------------------------------------------
    def outputs(self, y, m):
        """Everything about state y in mode m: dict of the trace's quantities."""
        p = self.p
        phase, u, holding = m["phase"], m["u"], m["holding"]
        vg = y[GAS]
        if phase == "flight":
            if u == 0.0 or m.get("at_stop"):
                v = 0.0
            else:
                v = self.piston_velocity(vg, u, holding)
        else:
            v = y[V]
        if phase == "landing":
            p_a, p_b, q_v, supply = self.gas_pressure(vg), 0.0, 0.0, 0.0
        else:
            p_a, p_b, q_v, supply = self.hydraulics(v, vg, u, holding)
        f = self.force(p_a, p_b)
        if phase == "flight":
            body_v = y[VZ]
            acc = -self.g
        else:
            body_v = v
            acc = (f - p.viscous_friction * v) / p.mass - self.g
            if phase == "stance" and y[X] <= 0.0 and v <= 0.0 and acc < 0.0:
                acc = 0.0
        return dict(v=v, p_a=p_a, p_b=p_b, q_v=q_v, supply=supply, force=f, acc=acc,
                    p_gas=self.gas_pressure(vg) if p.accumulator else 0.0,
                    q_c=(self.area * v - q_v) if holding else 0.0, body_v=body_v,
                    power=f * v)

    def rhs(self, t, y, m):
        o = self.outputs(y, m)
        dy = np.zeros(7)
        dy[X] = o["v"]
        dy[GAS] = o["q_c"] if m["holding"] else 0.0
        if m["phase"] == "landing":
            dy[GAS] = self.area * o["v"]
        if m["phase"] == "flight":
            dy[Z], dy[VZ] = y[VZ], -self.g
        else:
            dy[V] = o["acc"]
            dy[Z], dy[VZ] = o["v"], o["acc"]
        dy[E_SUPPLY] = self.p.supply_pressure * o["supply"]
        dy[E_FRICTION] = self.p.viscous_friction * o["v"] ** 2
        return dy

    # --- the run -------------------------------------------------------------------------
    def run(self, rtol=RTOL, max_time=20.0):
        p = self.p
        y = np.zeros(7)
        y[GAS] = p.volume
        t = 0.0
        segments, events, hops = [], [], []
        v_scale = p.rated_flow / self.area
        e_scale = p.supply_pressure * self.area * p.stroke
        atol = np.array([p.stroke, v_scale, p.volume, p.stroke, v_scale, e_scale, e_scale]) * rtol * 1e-2
        has_acc = p.accumulator
        u0 = self.push_opening
        m = dict(phase="stance", u=u0,
                 holding=has_acc and self.valve_only_pa(0.0, u0) > p.precharge)
        hop = dict(index=1, push_start_time=0.0, e_supply0=0.0)
        apex_done = False
        while True:
            evs = self.event_functions(m, apex_done)
            for e in evs:
                e.terminal, e.direction = True, -1
            sol = solve_ivp(lambda t, y, m=m: self.rhs(t, y, m), (t, max_time), y, method="DOP853",
                            rtol=rtol, atol=atol, events=evs, dense_output=True)
            if sol.status != 1:
                raise RuntimeError(f"no event before {max_time} s in {m}: {sol.message}")
            t_hit, which = min((te[0], i) for i, te in enumerate(sol.t_events) if len(te))
            segments.append(Segment(t, t_hit, sol.sol, dict(m)))
            t = t_hit
            y = sol.y_events[which][0].copy()
            kind = evs[which].__name__
            m = dict(m)
            if kind in ("stroke_end", "separation", "cutoff", "cavitation"):
                reason = {"stroke_end": "stroke_end", "cutoff": "valve_cutoff"}.get(kind, "separation")
                if kind == "stroke_end":
                    y[X] = p.stroke
                if kind == "cutoff":
                    y[V] = self.cutoff
                events.append((reason, t))
                hop.update(takeoff_time=t, takeoff_velocity=y[V], takeoff_reason=reason,
                           takeoff_extension=y[X], takeoff_height=y[X],
                           kinetic_energy=0.5 * p.mass * y[V] ** 2,
                           gas_energy_at_takeoff=self.gas_energy(y[GAS]) if has_acc else 0.0)
                if not self.vertical:
                    hop["e_supply1"] = y[E_SUPPLY]
                    hops.append(hop)
                    break
                y[Z], y[VZ] = y[X], y[V]
                y[V] = 0.0
                u = -self.reposition if y[X] > self.landing_extension else 0.0
                m = dict(phase="flight", u=u, holding=m["holding"], at_stop=False)
                apex_done = False
            elif kind == "accumulator":
                if m["holding"]:
                    y[GAS] = p.volume
                    m["holding"] = False
                    events.append(("accumulator_empty", t))
                    if m["phase"] == "stance":
                        o = self.outputs(y, m)
                        if self.valve_only_pa(y[V], m["u"]) < 0.0 or o["force"] - p.viscous_friction * y[V] <= 0.0:
                            # chamber A would cavitate: the load separates at once
                            evs.append(self.named("cavitation"))
                            which = len(evs) - 1
                            kind = "cavitation"
                            events.append(("separation", t))
                            hop.update(takeoff_time=t, takeoff_velocity=y[V], takeoff_reason="separation",
                                       takeoff_extension=y[X], takeoff_height=y[X],
                                       kinetic_energy=0.5 * p.mass * y[V] ** 2, gas_energy_at_takeoff=0.0)
                            if not self.vertical:
                                hop["e_supply1"] = y[E_SUPPLY]
                                hops.append(hop)
                                break
                            y[Z], y[VZ], y[V] = y[X], y[V], 0.0
                            u = -self.reposition if y[X] > self.landing_extension else 0.0
                            m = dict(phase="flight", u=u, holding=False, at_stop=False)
                            apex_done = False
                else:
                    m["holding"] = True
                    events.append(("accumulator_charging", t))
            elif kind == "retracted":
                y[X] = self.landing_extension
                m["u"] = 0.0
                events.append(("retracted", t))
            elif kind == "stroke_stop":
                y[X] = p.stroke
                m["at_stop"] = True
                events.append(("stroke_stop", t))
            elif kind == "release":
                m["at_stop"] = False
                events.append(("release", t))
            elif kind == "apex":
                apex_done = True
                hop.update(apex_time=t, apex_height=y[Z] - hop["takeoff_height"])
                events.append(("apex", t))
            elif kind == "touchdown":
                hop.update(touchdown_time=t, touchdown_velocity=y[VZ])
                events.append(("touchdown", t))
                y[V] = y[VZ]
                m = dict(phase="landing", u=0.0, holding=has_acc)
                if not has_acc:
                    raise NotImplementedError("landing without accumulator")
                hop["gas_energy_at_touchdown"] = self.gas_energy(y[GAS])
                hop["landing_start"] = len(segments)
            elif kind == "bottom":
                y[V] = 0.0
                events.append(("bottom", t))
                hop.update(landing_bottom_extension=y[X],
                           landing_energy_recovered=self.gas_energy(y[GAS]) - hop["gas_energy_at_touchdown"],
                           landing_segments=segments[hop["landing_start"]:])
                hop["e_supply1"] = y[E_SUPPLY]
                hop["end_time"] = t
                hops.append(hop)
                if hop["index"] == self.hops:
                    break
                hop = dict(index=hop["index"] + 1, push_start_time=t, e_supply0=y[E_SUPPLY])
                m = dict(phase="stance", u=u0, holding=y[GAS] < p.volume or
                         self.valve_only_pa(0.0, u0) > p.precharge)
            elif kind == "bottomed":
                raise RuntimeError("the leg bottomed out in the landing")
            else:
                raise AssertionError(kind)
        self.segments, self.events, self.end_time, self.final = segments, events, t, y
        for h in hops:
            h["supply_energy"] = h["e_supply1"] - h["e_supply0"]
            t1 = h.get("end_time", t)
            h.update(self.peaks(h["push_start_time"], t1))
            if "landing_segments" in h:
                h["peak_landing_force"] = self.peak(h["landing_segments"], lambda o, y: o["force"],
                                                    h["touchdown_time"], t1)
        self.hops_result = hops
        return self

    @staticmethod
    def named(name):
        def f(t, y):
            return 1.0
        f.__name__ = name
        return f

    def event_functions(self, m, apex_done):
        p = self.p
        evs = []
        phase = m["phase"]

        def ev(fn, name):
            fn.__name__ = name
            evs.append(fn)

        if phase == "stance":
            ev(lambda t, y: p.stroke - y[X], "stroke_end")
            ev(lambda t, y: self.outputs(y, m)["force"] - p.viscous_friction * y[V], "separation")
            if self.cutoff is not None:
                ev(lambda t, y: self.cutoff - y[V], "cutoff")
            if p.accumulator:
                if m["holding"]:
                    ev(lambda t, y: p.volume - y[GAS], "accumulator")
                else:
                    ev(lambda t, y: p.precharge - self.valve_only_pa(y[V], m["u"]), "accumulator")
        elif phase == "flight":
            if m["u"] != 0.0 and not m.get("at_stop"):
                ev(lambda t, y: y[X] - self.landing_extension, "retracted")
                if self.stroke_stops:
                    ev(lambda t, y: p.stroke - y[X], "stroke_stop")
                if p.accumulator:
                    if m["holding"]:
                        ev(lambda t, y: p.volume - y[GAS], "accumulator")
                    else:
                        ev(lambda t, y: p.precharge - self.valve_only_pa(self.outputs(y, m)["v"], m["u"]),
                           "accumulator")
            if m.get("at_stop"):
                def release(t, y):
                    o = self.hydraulics(0.0, y[GAS], m["u"], m["holding"])
                    return self.force(o[0], o[1])
                ev(release, "release")
                if m["holding"]:
                    ev(lambda t, y: p.volume - y[GAS], "accumulator")
            if not apex_done:
                ev(lambda t, y: y[VZ], "apex")
            ev(lambda t, y: y[Z] - y[X], "touchdown")
        else:  # landing
            ev(lambda t, y: -y[V], "bottom")
            ev(lambda t, y: y[X], "bottomed")
        return evs

    # --- trace and peaks ---------------------------------------------------------------
    def segment_at(self, t):
        for s in self.segments:
            if s.t0 <= t < s.t1:
                return s
        return self.segments[-1]

    def sample(self, t):
        s = self.segment_at(t)
        y = s.sol(min(max(t, s.t0), s.t1))
        o = self.outputs(y, s.mode)
        return dict(position_m=y[X], velocity_m_per_s=o["v"], p_a_Pa=o["p_a"], p_b_Pa=o["p_b"],
                    p_gas_Pa=o["p_gas"], gas_volume_m3=y[GAS], force_N=o["force"],
                    power_W=o["power"], q_valve_m3_per_s=o["q_v"],
                    height_m=(y[Z] if s.mode["phase"] == "flight" else y[X]),
                    body_velocity_m_per_s=o["body_v"], valve_opening=s.mode["u"],
                    phase=s.mode["phase"])

    def peak(self, segments, fn, t0, t1, n=120):
        best = -math.inf
        for s in segments:
            a, b = max(s.t0, t0), min(s.t1, t1)
            if b <= a:
                continue

            def value(t, s=s):
                y = s.sol(t)
                return fn(self.outputs(y, s.mode), y)
            ts = np.linspace(a, b, n)
            vals = [value(x) for x in ts]
            i = int(np.argmax(vals))
            best = max(best, vals[i])
            lo, hi = ts[max(i - 1, 0)], ts[min(i + 1, n - 1)]
            if hi > lo:
                r = minimize_scalar(lambda x: -value(x), bounds=(lo, hi), method="bounded",
                                    options={"xatol": 1e-13 * max(1.0, hi)})
                best = max(best, -r.fun)
        return best

    def peaks(self, t0, t1):
        return {
            "peak_power": self.peak(self.segments, lambda o, y: o["power"], t0, t1),
            "peak_chamber_a_pressure": self.peak(self.segments, lambda o, y: o["p_a"], t0, t1),
            "peak_chamber_b_pressure": self.peak(self.segments, lambda o, y: o["p_b"], t0, t1),
            "peak_gas_pressure": self.peak(self.segments, lambda o, y: o["p_gas"], t0, t1),
        }

    def friction_energy(self):
        return self.final[E_FRICTION]

    def supply_energy(self):
        return self.final[E_SUPPLY]
