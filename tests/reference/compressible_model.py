"""Independent reference solution of hopper_actuator's compressible model, with scipy.

Written from the equations in the `//!` header of src/model/compressible.rs, the doc
comments of src/fidelity.rs and README.md ("Fidelity beyond the paper"), not from the
Rust implementation. Pressures are gauge (Pa), everything SI.

Oil with entrained air (Merritt's mixture law), p_abs = p + p_atm,
  R = X0/(1 - X0)*(p_atm/p_abs)^(1/n_air),
  beta_eff(p) = (1 + R)/(1/beta_l + R/(n_air*p_abs))           (X0 = 0: beta_l)
Chamber volumes: V_A = V_dA + V_line + A_p*x (V_line only with the accumulator connected),
                 V_B = V_dB + alpha*A_p*(L - x)
Chamber nodes:   C_A*dp_a/dt = q_v + q_c - q_l - A_p*v,  C_A = V_A/beta_eff(p_a)
                 C_B*dp_b/dt = q_l + alpha*A_p*v - q_bt, C_B = V_B/beta_eff(p_b)
  no throttle, accumulator holding: q_c = -C_gas*dp_a/dt, so
                 (C_A + C_gas)*dp_a/dt = q_v - q_l - A_p*v,  C_gas = V_gas/(n*p_a),
                 V_gas = V0*(P0/p_a)^(1/n)  (eq. 9 on the polytrope at p_a)
  throttle:      dV_gas/dt = q_c = -K_t*dp/(dp^2 + p_lam^2)^(1/4), dp = p_a - P_gas(V_gas),
                 K_t = q_r/sqrt(dp_r)
  accumulator holding while p_a > P0 (no throttle) or while V_gas < V0 or p_a > P0
  (throttle); empty (V_gas = V0, p_a <= P0): q_c = 0.
  Cavitation: p >= 0 gauge; dp/dt is clipped at 0 while p <= 0 (and p_a, p_b are used
  clipped at 0 in every flow and force).
Valve edges (eq. 1-3 with a laminar region of width p_lam around dp = 0):
  q = u*K_v*dp/(dp^2 + p_lam^2)^(1/4),  K_v = q_n/sqrt(p_n),  u = clamp(x_v/x_vmax, -1, 1)
  u >= 0: q_v = u*Q(p_s - p_a) (P -> A), q_bt = u*Q(p_b - p_t) (B -> T)
Spool (optional): u'' = w_n^2*(u_cmd - u) - 2*zeta*w_n*u', w_n = 2*pi*f_n, u_cmd = 1;
  otherwise u = u_cmd = 1.
Leakage (optional): q_l = c_l*(p_a - p_b).
Load (eq. 13, 14): F = p_a*A_p - p_b*alpha*A_p, m*dv/dt = F - B*v while F - B*v > 0.

Gas heat exchange (accumulator.thermal_time_constant tau > 0; header of
src/model/gas_heat.rs and compressible_actuator.rs), no throttle: the gas temperature T is
a state, m_g*R = (P0 + p_atm)*V0/T0, kappa = n, shell T_w = T0,
  holding: V_gas = m_g*R*T/p_abs(p_a), C_gas = V_gas/(kappa*p_abs),
           q_th = m_g*R*(T_w - T)/(kappa*tau*p_abs),
           (C_A + C_gas)*dp_a/dt = q_v + q_th - q_l - A_p*v,  q_c = -C_gas*dp_a/dt + q_th,
           dT/dt = (T_w - T)/(kappa*tau) + (kappa - 1)/kappa*T/p_abs*dp_a/dt
  empty:   V_gas = V0, dT/dt = (T_w - T)/tau; it holds oil again once p_a > P_gas(V0, T)
           = m_g*R*T/V0 - p_atm, and empties when V_gas reaches V0;
  heat to the shell Q_w = m_g*c_v*(T - T_w)/tau, m_g*c_v = m_g*R/(kappa - 1)
  (energy.gas_heat = integral Q_w dt); the gas's energy m_g*c_v*(T - T0) - p_atm*(V0 - V_gas).
Seal friction (seal_friction.rs header): F_f(v) = (F_c + F_st*exp(-(v/v_s)^2))*tanh(v/v_eps),
  m*dv/dt = F - B*v - F_f(v), separation when F - B*v - F_f(v) falls to 0,
  energy.seal_friction = integral F_f(v)*v dt.

Events (each a zero of its function falling through 0; solve_ivp locates them on the
integrator's dense output and the integration restarts there):
  - stroke end: L - x;
  - separation: F - B*v (armed once it has been positive: the jump starts from rest with
    zero chamber pressures, so the net push starts at exactly 0);
  - accumulator starts holding oil: P0 - p_a; it gives back the last of it: p_a - P0
    (no throttle) or V0 - V_gas (throttle). The right-hand side switches there.
  - the spool opening's clamp u = 1 (a kink of the right-hand side; the integration
    restarts there so that no step straddles it; not a model switch), while the spool's
    ringing around u = 1 is above 1e-12.

Conventions taken from the implementation (not stated in the docs):
  - p_lam = 1e4 Pa (0.1 bar) for the valve edges and the accumulator inlet throttle
    (LAMINAR_PRESSURE in src/model/compressible.rs);
  - p_atm = 101325 Pa;
  - initial state: at rest at x = 0, both chambers at tank pressure, gas at V0, spool at
    u = 0 with u' = 0 (with spool dynamics; else u = u_cmd);
  - when the accumulator switches, chamber A is set to exactly P0 (no throttle: holding
    <-> empty at p_a = P0; throttle: starting to hold at p_a = P0 with V_gas = V0), and
    V_gas to exactly V0 when it empties;
  - at rest on the end stop (x <= 0, v <= 0) a negative net push gives no acceleration;
  - the no-accumulator baseline for the work amplification is the same compressible
    model without accumulator (so also without the line volume).
"""

import math

import numpy as np
from scipy.integrate import solve_ivp

from params import Params, Result

P_ATM = 101325.0
P_LAM = 1e4
RTOL = 1e-10

X, V, PA, PB, U, UDOT, GAS, E_SUPPLY, E_FRICTION, TEMP, E_HEAT, E_SEAL = range(12)
NSTATE = 12




def orifice(k, dp, p_lam=P_LAM):
    return k * dp / (dp * dp + p_lam * p_lam) ** 0.25


class CompressibleModel:
    def __init__(self, p: Params):
        if not p.compressible:
            raise ValueError("the compressible model needs compressible=True")
        self.p = p
        self.area = math.pi * p.piston_diameter**2 / 4.0
        self.alpha = (p.piston_diameter**2 - p.rod_diameter**2) / p.piston_diameter**2
        self.area_b = self.alpha * self.area
        self.k_valve = p.rated_flow / math.sqrt(p.rated_pressure_drop)
        self.has_acc = p.accumulator
        self.throttle = p.throttle and p.accumulator
        self.k_throttle = p.throttle_rated_flow / math.sqrt(p.throttle_rated_pressure_drop)
        self.leak = p.leakage_coefficient if p.leakage else 0.0
        self.dead_a = p.dead_volume_a + (p.line_volume if p.accumulator else 0.0)
        self.air_ratio = p.air_fraction / (1.0 - p.air_fraction)
        self.omega = 2.0 * math.pi * p.spool_frequency
        self.command = 1.0
        self.heat = p.thermal_time_constant > 0.0 and p.accumulator
        self.mgr = (p.precharge + P_ATM) * p.volume / p.gas_temperature
        self.seal = p.coulomb_friction > 0.0 or p.stribeck_friction > 0.0

    def seal_force(self, v):
        p = self.p
        if not self.seal:
            return 0.0
        g = p.coulomb_friction + p.stribeck_friction * math.exp(-(v / p.stribeck_velocity) ** 2)
        return g * math.tanh(v / p.friction_smoothing_velocity)

    def threshold(self, y):
        """Chamber A pressure at which the accumulator starts / stops holding oil."""
        if self.heat:
            return self.mgr * y[TEMP] / self.p.volume - P_ATM
        return self.p.precharge

    def gas_volume(self, y, holding):
        p = self.p
        if not self.has_acc:
            return 0.0
        if not holding:
            return p.volume
        if self.throttle:
            return y[GAS]
        if self.heat:
            return self.mgr * y[TEMP] / (max(y[PA], 0.0) + P_ATM)
        return p.volume * (p.precharge / y[PA]) ** (1.0 / p.polytropic_index)

    def gas_pressure_state(self, y, holding):
        if not self.has_acc:
            return 0.0
        if self.heat:
            return self.mgr * y[TEMP] / self.gas_volume(y, holding) - P_ATM
        if holding and not self.throttle:
            return y[PA]
        return self.gas_pressure(self.gas_volume(y, holding))

    def beta(self, p):
        if self.air_ratio == 0.0:
            return self.p.bulk_modulus
        n = self.p.air_polytropic_index
        p_abs = p + P_ATM
        r = self.air_ratio * (P_ATM / p_abs) ** (1.0 / n)
        return (1.0 + r) / (1.0 / self.p.bulk_modulus + r / (n * p_abs))

    def gas_pressure(self, gas_volume):
        return self.p.precharge * (self.p.volume / gas_volume) ** self.p.polytropic_index

    def opening(self, y):
        return min(max(y[U], -1.0), 1.0)

    def outputs(self, y, holding):
        """(dp_a/dt, dp_b/dt, q_v, q_c, net push, acceleration)."""
        p = self.p
        x, v = y[X], y[V]
        p_a, p_b = max(y[PA], 0.0), max(y[PB], 0.0)
        u = self.opening(y)
        if u >= 0.0:
            q_v = u * orifice(self.k_valve, p.supply_pressure - p_a)
            q_bt = u * orifice(self.k_valve, p_b - p.tank_pressure)
            q_supply = q_v
        else:
            q_v = -abs(u) * orifice(self.k_valve, p_a - p.tank_pressure)
            q_bt = -abs(u) * orifice(self.k_valve, p.supply_pressure - p_b)
            q_supply = -q_bt
        q_l = self.leak * (p_a - p_b)
        c_a = (self.dead_a + self.area * x) / self.beta(p_a)
        c_b = (p.dead_volume_b + self.area_b * (p.stroke - x)) / self.beta(p_b)
        q_c, c_gas, q_th = 0.0, 0.0, 0.0
        if holding:
            if self.heat and not self.throttle:
                kappa, tau = p.polytropic_index, p.thermal_time_constant
                p_abs = p_a + P_ATM
                v_gas = self.mgr * y[TEMP] / p_abs
                c_gas = v_gas / (kappa * p_abs)
                q_th = self.mgr * (p.gas_temperature - y[TEMP]) / (kappa * tau * p_abs)
            elif self.throttle:
                q_c = -orifice(self.k_throttle, p_a - self.gas_pressure(y[GAS]))
            else:
                n = p.polytropic_index
                p_gas = p_a  # on the polytrope at p_a
                v_gas = p.volume * (p.precharge / p_gas) ** (1.0 / n)
                c_gas = v_gas / (n * p_gas)
        dp_a = (q_v + q_c + q_th - q_l - self.area * v) / (c_a + c_gas)
        if y[PA] <= 0.0 and dp_a < 0.0:
            dp_a = 0.0
        if holding and not self.throttle:
            q_c = -c_gas * dp_a + q_th
        dp_b = (q_l + self.area_b * v - q_bt) / c_b
        if y[PB] <= 0.0 and dp_b < 0.0:
            dp_b = 0.0
        force = p_a * self.area - p_b * self.area_b
        net = force - p.viscous_friction * v - self.seal_force(v)
        acc = 0.0 if (x <= 0.0 and v <= 0.0 and net < 0.0) else net / p.mass
        self.last = dict(p_a=p_a, p_b=p_b, q_v=q_v, q_c=q_c, force=force, acc=acc,
                         power=force * v, dp_a=dp_a)
        return dp_a, dp_b, q_c, q_supply, net, acc

    def rhs(self, t, y, holding):
        dp_a, dp_b, q_c, q_supply, _, acc = self.outputs(y, holding)
        p = self.p
        dy = np.zeros(NSTATE)
        dy[X] = y[V]
        dy[V] = acc
        dy[PA] = dp_a
        dy[PB] = dp_b
        if p.spool:
            dy[U] = y[UDOT]
            dy[UDOT] = self.omega**2 * (self.command - y[U]) - 2.0 * p.spool_damping * self.omega * y[UDOT]
        if holding and self.throttle:
            dy[GAS] = q_c
        dy[E_SUPPLY] = p.supply_pressure * q_supply
        dy[E_FRICTION] = p.viscous_friction * y[V] ** 2
        if self.heat:
            kappa, tau, tw = p.polytropic_index, p.thermal_time_constant, p.gas_temperature
            if holding and not self.throttle:
                p_abs = max(y[PA], 0.0) + P_ATM
                dy[TEMP] = (tw - y[TEMP]) / (kappa * tau) + (kappa - 1.0) / kappa * y[TEMP] / p_abs * dp_a
            else:
                dy[TEMP] = (tw - y[TEMP]) / tau
            dy[E_HEAT] = self.mgr / (kappa - 1.0) * (y[TEMP] - tw) / tau
        dy[E_SEAL] = self.seal_force(y[V]) * y[V]
        return dy

    def net_push(self, y):
        p_a, p_b = max(y[PA], 0.0), max(y[PB], 0.0)
        return (p_a * self.area - p_b * self.area_b - self.p.viscous_friction * y[V]
                - self.seal_force(y[V]))

    def is_holding(self, y):
        if not self.has_acc:
            return False
        if self.throttle:
            return y[GAS] < self.p.volume or y[PA] > self.p.precharge
        return y[PA] > self.threshold(y)

    def jump(self, rtol=RTOL, method="Radau", max_time=2.0):
        p = self.p
        y = np.zeros(NSTATE)
        y[PA] = y[PB] = p.tank_pressure
        y[U] = 0.0 if p.spool else self.command
        y[GAS] = p.volume if self.has_acc else 0.0
        y[TEMP] = p.gas_temperature if self.heat else 0.0
        t = 0.0
        segments = []
        holding = self.is_holding(y)
        armed = self.net_push(y) > 0.0
        clamped = y[U] >= 1.0 and p.spool
        # The spool rings around u = 1 with amplitude ~exp(-zeta*w_n*t); once that is below
        # 1e-12 its clamp no longer matters and is not tracked (the crossings would
        # otherwise come ever closer to tangential and be found again at every restart).
        spool_quiet = math.log(1e12) / (p.spool_damping * self.omega)
        empty_time = None
        events = []
        steps = 0
        v_scale = p.rated_flow / self.area
        e_scale = p.supply_pressure * self.area * p.stroke
        scale = np.array([p.stroke, v_scale, p.supply_pressure, p.supply_pressure, 1.0,
                          self.omega, p.volume, e_scale, e_scale, p.gas_temperature, e_scale, e_scale])
        atol = scale * rtol * 1e-2

        while True:
            def stroke_end(t, y):
                return p.stroke - y[X]

            def separation(t, y, armed=armed):
                return self.net_push(y) if armed else 1.0

            def arm(t, y, armed=armed):
                # rises through a small positive push: from then on separation is armed
                return 1.0 if armed else 1e-6 - self.net_push(y)

            def accumulator(t, y, holding=holding):
                if not self.has_acc:
                    return 1.0
                if not holding:
                    return self.threshold(y) - y[PA]
                return p.volume - y[GAS] if self.throttle else y[PA] - self.threshold(y)

            def spool_clamp(t, y, clamped=clamped):
                if not p.spool or t > spool_quiet:
                    return 1.0
                return y[U] - 1.0 if clamped else 1.0 - y[U]

            evs = [stroke_end, separation, arm, accumulator, spool_clamp]
            for e in evs:
                e.terminal, e.direction = True, -1
            sol = solve_ivp(lambda t, y: self.rhs(t, y, holding), (t, max_time), y, method=method,
                            rtol=rtol, atol=atol, events=evs, dense_output=True)
            steps += len(sol.t) - 1
            if sol.status != 1:
                raise RuntimeError(f"no event before {max_time} s: {sol.message}")
            t_hit, which = min((te[0], i) for i, te in enumerate(sol.t_events) if len(te))
            segments.append((t, t_hit, sol.sol, holding))
            t = t_hit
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
            if kind == "arm":
                armed = True
            elif kind == "accumulator":
                if holding:
                    if self.throttle:
                        y[GAS] = p.volume
                    else:
                        y[PA] = self.threshold(y)
                    holding = False
                    if empty_time is None:
                        empty_time = t
                    events.append(("accumulator_empty", t))
                else:
                    y[PA] = self.threshold(y)
                    y[GAS] = p.volume
                    holding = True
                    events.append(("accumulator_charging", t))
            else:  # spool_clamp: only restart the integration at the kink
                y[U] = 1.0
                clamped = y[UDOT] > 0.0

        self.segments, self.final = segments, y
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
            steps=steps,
        )


    def sample(self, t):
        """The trace's quantities at time t (on the integrator's dense output)."""
        for t0, t1, sol, holding in self.segments:
            if t0 <= t < t1:
                break
        y = sol(min(max(t, t0), t1))
        self.outputs(y, holding)
        o = self.last
        return dict(position_m=y[X], velocity_m_per_s=y[V], p_a_Pa=o["p_a"], p_b_Pa=o["p_b"],
                    p_gas_Pa=self.gas_pressure_state(y, holding),
                    gas_volume_m3=self.gas_volume(y, holding), force_N=o["force"], power_W=o["power"])

    def peaks(self, n=150):
        """Largest F*v, p_a, p_b, P_gas over the jump (grid, then bounded Brent)."""
        from scipy.optimize import minimize_scalar
        out = {}
        for key in ("power_W", "p_a_Pa", "p_b_Pa", "p_gas_Pa"):
            best = -math.inf
            for t0, t1, sol, holding in self.segments:
                if t1 <= t0:
                    continue

                def value(t, sol=sol, holding=holding, key=key):
                    y = sol(t)
                    self.outputs(y, holding)
                    if key == "p_gas_Pa":
                        return self.gas_pressure_state(y, holding)
                    return {"power_W": self.last["power"], "p_a_Pa": self.last["p_a"],
                            "p_b_Pa": self.last["p_b"]}[key]
                ts = np.linspace(t0, t1, n)
                vals = [value(x) for x in ts]
                i = int(np.argmax(vals))
                best = max(best, vals[i])
                lo, hi = ts[max(i - 1, 0)], ts[min(i + 1, n - 1)]
                r = minimize_scalar(lambda x: -value(x), bounds=(lo, hi), method="bounded",
                                    options={"xatol": 1e-14})
                best = max(best, -r.fun)
            out[key] = best
        return {"peak_power": out["power_W"], "peak_chamber_a_pressure": out["p_a_Pa"],
                "peak_chamber_b_pressure": out["p_b_Pa"], "peak_gas_pressure": out["p_gas_Pa"]}

    def energies(self):
        y = self.final
        return {"gas_heat": y[E_HEAT], "seal_friction": y[E_SEAL], "friction": y[E_FRICTION],
                "supply": y[E_SUPPLY]}


def jump(p: Params, rtol=RTOL, method="Radau"):
    return CompressibleModel(p).jump(rtol=rtol, method=method)


def jump_with_amplification(p: Params, rtol=RTOL, method="Radau"):
    r = jump(p, rtol, method)
    base = jump(p.replace(accumulator=False), rtol, method).kinetic_energy if p.accumulator else r.kinetic_energy
    return r, base, r.kinetic_energy / base
