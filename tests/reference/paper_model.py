"""Independent reference solution of the paper's model (eq. 1-14), with scipy.

Written from the paper (Section II, Table II) and the README / doc comments of
hopper_actuator, not from its Rust implementation.

The jump: the load starts at rest at x = 0, the servo valve is fully open (u = 1) from
t = 0, oil is incompressible (paper assumptions 1-3).

Valve (eq. 1-5 with u = 1):   q_v = q_n*sqrt((p_s - p_a)/p_n)          (P -> A)
                              p_b = p_t + (q_b/q_n)^2*p_n,  q_b = alpha*A_p*v
  (eq. 5 as printed has q_a^2 in the denominator; the rated flow q_n is meant, as eq. 3-4
  and the valve's doc comment say.)
Cylinder (eq. 6, 8, 13):      A_p = pi*D^2/4, alpha = (D^2 - d^2)/D^2,
                              q_a = A_p*v,  F = p_a*A_p - p_b*alpha*A_p
Load (eq. 14):                m*dv/dt = F - B*v
Accumulator (eq. 7, 9, 10):   P_gas*V_gas^n = P0*V0^n; the state is V_gas.
  holding (V_gas < V0):       p_a = P_gas(V_gas), dV_gas/dt = q_c = A_p*v - q_v
  empty (V_gas = V0):         the valve alone feeds A: q_v = A_p*v, so by eq. 4
                              p_a = p_s - (A_p*v/q_n)^2*p_n; it holds oil again once that
                              rises above P0. Below 0 chamber A would cavitate.
  no accumulator:             always as empty.

Events (each a zero of a function falling through 0, located by solve_ivp on DOP853's
7th-order dense output):
  - accumulator empty: V0 - V_gas -> 0 (then the empty phase starts);
  - accumulator charging again (empty phase): P0 - p_a(valve only) -> 0;
  - separation: net push F - B*v -> 0 (the piston can push but not pull), or chamber A
    would cavitate when the accumulator empties (valve-only p_a < 0);
  - stroke end: stroke - x -> 0.
The jump ends at separation or stroke end; the load keeps its velocity.

Outputs: takeoff velocity, kinetic energy 0.5*m*v^2, separation time and position, end
reason, accumulator-empty time, supply energy = integral of p_s*q_v, friction energy
= integral of B*v^2, and the work amplification = kinetic energy over that of the same
settings without accumulator.

Conventions taken from the implementation (not in the paper or the docs):
  - with the accumulator empty and chamber A cavitating (valve-only p_a < 0), p_a is held
    at 0 in F (the net push is then negative: the load separates at once);
  - at t = 0 the accumulator holds no oil (V_gas = V0) and starts holding at once (the
    valve alone would put chamber A at p_s > P0).
"""

import math

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import minimize_scalar

from params import Params, Result

RTOL = 1e-12

X, V, GAS, E_SUPPLY, E_FRICTION = range(5)




class PaperModel:
    def __init__(self, p: Params):
        self.p = p
        self.area = math.pi * p.piston_diameter**2 / 4.0
        self.alpha = (p.piston_diameter**2 - p.rod_diameter**2) / p.piston_diameter**2
        self.k = p.polytropic_index

    # --- algebraic relations -------------------------------------------------------------
    def gas_pressure(self, gas_volume):  # eq. 9
        return self.p.precharge * (self.p.volume / gas_volume) ** self.k

    def valve_flow(self, p_a):  # eq. 1, 3 (u = 1)
        p = self.p
        return p.rated_flow * math.sqrt(max(p.supply_pressure - p_a, 0.0) / p.rated_pressure_drop)

    def valve_only_pressure_a(self, v):  # eq. 4 with q_v = q_a = A_p*v
        p = self.p
        return p.supply_pressure - (self.area * v / p.rated_flow) ** 2 * p.rated_pressure_drop

    def pressure_b(self, v):  # eq. 5, 6
        p = self.p
        return p.tank_pressure + (self.alpha * self.area * v / p.rated_flow) ** 2 * p.rated_pressure_drop

    def chamber_a(self, y, holding):
        """(p_a, q_v) in the accumulator's mode."""
        if holding:
            p_a = self.gas_pressure(y[GAS])
            return p_a, self.valve_flow(p_a)
        return max(self.valve_only_pressure_a(y[V]), 0.0), self.area * y[V]

    def net_push(self, y, holding):  # eq. 13, 14: F - B*v
        p_a, _ = self.chamber_a(y, holding)
        force = p_a * self.area - self.pressure_b(y[V]) * self.alpha * self.area
        return force - self.p.viscous_friction * y[V]

    def rhs(self, t, y, holding):
        p_a, q_v = self.chamber_a(y, holding)
        v = y[V]
        dy = np.zeros(5)
        dy[X] = v
        dy[V] = self.net_push(y, holding) / self.p.mass
        dy[GAS] = self.area * v - q_v if holding else 0.0  # eq. 7, 8, 10
        dy[E_SUPPLY] = self.p.supply_pressure * q_v
        dy[E_FRICTION] = self.p.viscous_friction * v * v
        return dy

    # --- the hybrid jump -----------------------------------------------------------------
    def jump(self, rtol=RTOL, max_time=2.0):
        p = self.p
        y = np.zeros(5)
        y[GAS] = p.volume
        t = 0.0
        has_acc = p.accumulator
        holding = has_acc and self.valve_only_pressure_a(0.0) > p.precharge
        empty_time = None
        events = []
        if self.net_push(y, holding) <= 0.0:
            raise ValueError("the actuator cannot move the load")
        v_scale = p.rated_flow / self.area
        e_scale = p.supply_pressure * self.area * p.stroke
        atol = np.array([p.stroke, v_scale, p.volume, e_scale, e_scale]) * rtol * 1e-2

        while True:
            def stroke_end(t, y):
                return p.stroke - y[X]

            def separation(t, y, holding=holding):
                return self.net_push(y, holding)

            def accumulator(t, y, holding=holding):
                if holding:
                    return p.volume - y[GAS]
                return p.precharge - self.valve_only_pressure_a(y[V])

            evs = [stroke_end, separation] + ([accumulator] if has_acc else [])
            for e in evs:
                e.terminal, e.direction = True, -1
            sol = solve_ivp(lambda t, y: self.rhs(t, y, holding), (t, max_time), y,
                            method="DOP853", rtol=rtol, atol=atol, events=evs)
            if sol.status != 1:
                raise RuntimeError(f"no event before {max_time} s: {sol.message}")
            hit = min((te[0], i) for i, te in enumerate(sol.t_events) if len(te))
            t, which = hit
            y = sol.y_events[which][0].copy()
            kind = evs[which].__name__
            if kind == "stroke_end":
                y[X] = p.stroke
                events.append(("stroke_end", t))
                end = "stroke_end"
                break
            if kind == "separation":
                events.append(("separation", t))
                end = "separation"
                break
            if holding:  # the gas is back at V0: the accumulator is empty
                y[GAS] = p.volume
                holding = False
                if empty_time is None:
                    empty_time = t
                events.append(("accumulator_empty", t))
                if self.valve_only_pressure_a(y[V]) < 0.0 or self.net_push(y, False) <= 0.0:
                    events.append(("separation", t))
                    end = "separation"
                    break
            else:
                holding = True
                events.append(("accumulator_charging", t))

        v = y[V]
        return Result(
            takeoff_velocity=v,
            kinetic_energy=0.5 * p.mass * v * v,
            separation_time=t,
            separation_position=y[X],
            end_reason=end,
            accumulator_empty_time=empty_time,
            supply_energy=y[E_SUPPLY],
            friction_energy=y[E_FRICTION],
            events=events,
        )


def jump(p: Params, rtol=RTOL):
    return PaperModel(p).jump(rtol=rtol)


def jump_with_amplification(p: Params, rtol=RTOL):
    """(result, baseline kinetic energy without accumulator, work amplification)."""
    r = jump(p, rtol)
    base = jump(p.replace(accumulator=False), rtol).kinetic_energy if p.accumulator else r.kinetic_energy
    return r, base, r.kinetic_energy / base


def optimal_precharge(p: Params, volume, lo=1e5, hi=None, scan=60, xatol=1.0, rtol=RTOL):
    """Precharge in [lo, hi] that maximises the kinetic energy for `volume` (m^3).

    A coarse scan first (the kinetic energy over precharge can have a second hump at low
    precharge), then scipy's bounded Brent search on the scan's best bracket to `xatol` Pa.
    Returns (precharge, kinetic energy)."""
    hi = hi if hi is not None else p.supply_pressure * (1.0 - 1e-6)
    q = p.replace(accumulator=True, volume=volume)

    def energy(p0):
        return jump(q.replace(precharge=float(p0)), rtol).kinetic_energy

    grid = np.linspace(lo, hi, scan)
    values = [energy(g) for g in grid]
    i = int(np.argmax(values))
    a, b = grid[max(i - 1, 0)], grid[min(i + 1, scan - 1)]
    res = minimize_scalar(lambda p0: -energy(p0), bounds=(a, b), method="bounded",
                          options={"xatol": xatol})
    return float(res.x), -float(res.fun)
