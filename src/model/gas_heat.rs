//! Heat exchange of the accumulator gas with its shell by a thermal time constant (beyond
//! the paper, whose eq. 9 takes the gas as adiabatic). The thermal time-constant model of
//! Rotthaeuser, "Verfahren zur Berechnung und Untersuchung hydropneumatischer Speicher"
//! (1993), and Pourmovahed & Otis, "An experimental thermal time-constant correlation for
//! hydraulic accumulators", J. Dyn. Syst. Meas. Control 112(1) (1990).
//!
//! ```text
//! Ideal gas. Model pressures p are gauge, p_abs = p + p_atm (p_atm = P_ATM); the precharge
//! P0 is gauge too, at V0 and the precharge temperature T0. The shell stays at T_w = T0.
//!   m_g*R = (P0 + p_atm)*V0/T0        (J/K; m_g = (P0 + p_atm)*V0/(R*T0), R drops out below)
//!   p_abs = m_g*R*T/V_gas,  p = p_abs - p_atm
//!   kappa = c_p/c_v = n (accumulator.polytropic_index, > 1),  m_g*c_v = m_g*R/(kappa - 1)
//! Energy of the closed gas, Newton's cooling with time constant tau:
//!   m_g*c_v*dT/dt = -p_abs*dV_gas/dt - Q_w,   Q_w = m_g*c_v*(T - T_w)/tau   (W, > 0 to the shell)
//!   => dT/dt = -(kappa - 1)*T/V_gas*dV_gas/dt + (T_w - T)/tau
//! Limits: tau -> inf: adiabatic, p_abs*V_gas^kappa = const, T = T0*(V0/V_gas)^(kappa - 1);
//!         tau -> 0:   isothermal, p_abs*V_gas = const.
//! tau = 0 is a switch, not that limit: "off", the paper's eq. 9 P*V^n = const on gauge P
//!   (model::accumulator) stays and nothing here is used. Off (with kappa = n) and tau -> inf
//!   differ by the atmosphere only: (P0 + p_atm)*(V0/V)^n - p_atm against P0*(V0/V)^n, i.e.
//!   p_atm*((V0/V)^n - 1): 0.6 bar at 150 bar (1.3 bar at 210 bar) from a 92.3 bar precharge.
//! Partials for the Rosenbrock Jacobian (V' = dV_gas/dt, f = dT/dt):
//!   df/dT = -(kappa - 1)*V'/V - 1/tau,  df/dV = (kappa - 1)*T*V'/V^2,  df/dV' = -(kappa - 1)*T/V
//!   dp/dT = p_abs/T,  dp/dV = -p_abs/V,  dQ_w/dT = m_g*c_v/tau
//! Gas held at the chamber pressure (no inlet throttle: p = p_a, V_gas algebraic; states p_a, T):
//!   V_gas = m_g*R*T/p_abs
//!   dV_gas/dt = -C_gas*dp_a/dt + q_th,  C_gas = V_gas/(kappa*p_abs),
//!                                        q_th = m_g*R*(T_w - T)/(kappa*tau*p_abs)
//!   dT/dt = (T_w - T)/(kappa*tau) + (kappa - 1)/kappa*T/p_abs*dp_a/dt
//!   so chamber A reads (C_A + C_gas)*dp_a/dt = q_v + q_th - q_l - A_p*v.
//!   dC_gas/dp = -2*C_gas/p_abs, dC_gas/dT = C_gas/T, dq_th/dp = -q_th/p_abs,
//!   dq_th/dT = -m_g*R/(kappa*tau*p_abs); for dT/dt (g): dg/dT = -1/(kappa*tau) + (kappa - 1)/kappa*p_a'/p_abs,
//!   dg/dp = -(kappa - 1)/kappa*T*p_a'/p_abs^2, dg/dp_a' = (kappa - 1)/kappa*T/p_abs
//! Empty (V_gas = V0): dT/dt = (T_w - T)/tau at constant volume, and the accumulator takes
//!   oil again once p_a > P_gas(V0, T), which is P0 only at T = T0.
//! Energy audit (J, from precharge): the oil's gauge work on the gas splits as
//!   -integral p dV_gas = E_gas + Q,   Q = integral Q_w dt (heat to the shell, lost),
//!   E_gas = m_g*c_v*(T - T0) - p_atm*(V0 - V_gas)   (the atmosphere's share p_atm*dV leaves)
//! ```

use super::P_ATM;
use crate::params::actuator::AccumulatorParams;

/// Specific gas constant of nitrogen (J/(kg*K)), for [`GasHeat::gas_mass`] only: the
/// dynamics need m_g*R, not R.
pub const R_NITROGEN: f64 = 296.8;

/// The accumulator gas with heat exchange to its shell.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GasHeat {
    /// V0 (m^3)
    pub volume: f64,
    /// P0, gauge (Pa)
    pub precharge: f64,
    /// T0 = T_w: precharge and shell temperature (K)
    pub temperature: f64,
    /// kappa = c_p/c_v (-), the accumulator's polytropic index n
    pub kappa: f64,
    /// tau (s), > 0; f64::INFINITY is the adiabatic gas
    pub time_constant: f64,
}

/// Partials of dT/dt = f(T, V_gas, V') with respect to each argument.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TemperatureRatePartials {
    /// df/dT (1/s)
    pub temperature: f64,
    /// df/dV_gas (K/(s*m^3))
    pub volume: f64,
    /// df/dV' (K/m^3)
    pub volume_rate: f64,
}

/// The gas held at the chamber pressure p (no inlet throttle): its volume, compliance and
/// the volume flow its heat exchange drives, with their partials (see the module header).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeldGas {
    /// V_gas = m_g*R*T/p_abs (m^3)
    pub volume: f64,
    /// C_gas = V_gas/(kappa*p_abs) (m^3/Pa)
    pub compliance: f64,
    /// q_th = m_g*R*(T_w - T)/(kappa*tau*p_abs) (m^3/s; > 0 when a cool gas gives oil)
    pub thermal_flow: f64,
    /// dC_gas/dp (m^3/Pa^2)
    pub compliance_dp: f64,
    /// dC_gas/dT (m^3/(Pa*K))
    pub compliance_dt: f64,
    /// dq_th/dp (m^3/(s*Pa))
    pub thermal_flow_dp: f64,
    /// dq_th/dT (m^3/(s*K))
    pub thermal_flow_dt: f64,
}

/// Partials of the held gas's dT/dt = g(p, T, dp/dt).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeldRatePartials {
    /// dg/dp (K/(s*Pa))
    pub pressure: f64,
    /// dg/dT (1/s)
    pub temperature: f64,
    /// dg/d(dp/dt) (K/Pa)
    pub pressure_rate: f64,
}

impl GasHeat {
    /// From the settings: `None` while the accumulator is disabled or its
    /// `thermal_time_constant` is 0 (off: the polytrope of [`crate::model::accumulator::Accumulator`] stays).
    pub fn from_params(p: &AccumulatorParams) -> Option<Self> {
        (p.enabled && p.thermal_time_constant > 0.0).then_some(GasHeat {
            volume: p.volume,
            precharge: p.precharge_pressure,
            temperature: p.gas_temperature,
            kappa: p.polytropic_index,
            time_constant: p.thermal_time_constant,
        })
    }

    /// m_g*R = (P0 + p_atm)*V0/T0 (J/K).
    #[inline]
    pub fn gas_constant(&self) -> f64 {
        (self.precharge + P_ATM) * self.volume / self.temperature
    }

    /// m_g*c_v = m_g*R/(kappa - 1) (J/K).
    #[inline]
    pub fn heat_capacity(&self) -> f64 {
        self.gas_constant() / (self.kappa - 1.0)
    }

    /// m_g (kg) for a gas of specific gas constant `r` (J/(kg*K)), e.g. [`R_NITROGEN`].
    pub fn gas_mass(&self, r: f64) -> f64 {
        self.gas_constant() / r
    }

    /// The state to add at precharge: T = T0 (K), at V_gas = V0 and p = P0.
    #[inline]
    pub fn initial_temperature(&self) -> f64 {
        self.temperature
    }

    /// Gauge gas pressure p = m_g*R*T/V_gas - p_atm (Pa).
    #[inline]
    pub fn pressure(&self, gas_volume: f64, temperature: f64) -> f64 {
        self.gas_constant() * temperature / gas_volume - P_ATM
    }

    /// (p, dp/dT, dp/dV_gas) (Pa, Pa/K, Pa/m^3).
    #[inline]
    pub fn pressure_with_partials(&self, gas_volume: f64, temperature: f64) -> (f64, f64, f64) {
        let p_abs = self.gas_constant() * temperature / gas_volume;
        (p_abs - P_ATM, p_abs / temperature, -p_abs / gas_volume)
    }

    /// V_gas at gauge pressure p and temperature T (m^3).
    #[inline]
    pub fn gas_volume_at(&self, pressure: f64, temperature: f64) -> f64 {
        self.gas_constant() * temperature / (pressure + P_ATM)
    }

    /// dT/dt (K/s) at V_gas (m^3), V' = dV_gas/dt (m^3/s; > 0 while the gas expands) and T (K).
    #[inline]
    pub fn temperature_rate(&self, gas_volume: f64, volume_rate: f64, temperature: f64) -> f64 {
        -(self.kappa - 1.0) * temperature / gas_volume * volume_rate
            + (self.temperature - temperature) / self.time_constant
    }

    /// Partials of [`GasHeat::temperature_rate`].
    #[inline]
    pub fn temperature_rate_partials(
        &self,
        gas_volume: f64,
        volume_rate: f64,
        temperature: f64,
    ) -> TemperatureRatePartials {
        let k1 = self.kappa - 1.0;
        TemperatureRatePartials {
            temperature: -k1 * volume_rate / gas_volume - 1.0 / self.time_constant,
            volume: k1 * temperature * volume_rate / (gas_volume * gas_volume),
            volume_rate: -k1 * temperature / gas_volume,
        }
    }

    /// Q_w = m_g*c_v*(T - T_w)/tau: heat flow from the gas into the shell (W). Its integral
    /// is the heat the energy audit books as lost.
    #[inline]
    pub fn heat_flow(&self, temperature: f64) -> f64 {
        self.heat_capacity() * (temperature - self.temperature) / self.time_constant
    }

    /// dQ_w/dT = m_g*c_v/tau (W/K).
    #[inline]
    pub fn heat_flow_slope(&self) -> f64 {
        self.heat_capacity() / self.time_constant
    }

    /// m_g*c_v*(T - T0): internal energy above precharge (J).
    #[inline]
    pub fn internal_energy(&self, temperature: f64) -> f64 {
        self.heat_capacity() * (temperature - self.temperature)
    }

    /// E_gas = m_g*c_v*(T - T0) - p_atm*(V0 - V_gas): the gauge work the oil has put into
    /// the gas and can get back (J), so that -integral p dV_gas = E_gas + integral Q_w dt.
    /// The counterpart of [`crate::model::accumulator::Accumulator::stored_energy`].
    #[inline]
    pub fn stored_energy(&self, gas_volume: f64, temperature: f64) -> f64 {
        self.internal_energy(temperature) - P_ATM * (self.volume - gas_volume)
    }

    /// The gas held at gauge pressure p (Pa) and temperature T (K), see [`HeldGas`].
    #[inline]
    pub fn held(&self, pressure: f64, temperature: f64) -> HeldGas {
        let mr = self.gas_constant();
        let p_abs = pressure + P_ATM;
        let volume = mr * temperature / p_abs;
        let compliance = volume / (self.kappa * p_abs);
        let kt = self.kappa * self.time_constant * p_abs;
        let thermal_flow = mr * (self.temperature - temperature) / kt;
        HeldGas {
            volume,
            compliance,
            thermal_flow,
            compliance_dp: -2.0 * compliance / p_abs,
            compliance_dt: compliance / temperature,
            thermal_flow_dp: -thermal_flow / p_abs,
            thermal_flow_dt: -mr / kt,
        }
    }

    /// dT/dt (K/s) of the gas held at gauge pressure p (Pa), temperature T (K), while the
    /// pressure changes at dp/dt (Pa/s). Equals [`GasHeat::temperature_rate`] at
    /// V_gas = [`HeldGas::volume`] and V' = -C_gas*dp/dt + q_th.
    #[inline]
    pub fn held_temperature_rate(
        &self,
        pressure: f64,
        temperature: f64,
        pressure_rate: f64,
    ) -> f64 {
        let p_abs = pressure + P_ATM;
        (self.temperature - temperature) / (self.kappa * self.time_constant)
            + (self.kappa - 1.0) / self.kappa * temperature / p_abs * pressure_rate
    }

    /// Partials of [`GasHeat::held_temperature_rate`].
    #[inline]
    pub fn held_temperature_rate_partials(
        &self,
        pressure: f64,
        temperature: f64,
        pressure_rate: f64,
    ) -> HeldRatePartials {
        let p_abs = pressure + P_ATM;
        let r = (self.kappa - 1.0) / self.kappa;
        HeldRatePartials {
            pressure: -r * temperature * pressure_rate / (p_abs * p_abs),
            temperature: -1.0 / (self.kappa * self.time_constant) + r * pressure_rate / p_abs,
            pressure_rate: r * temperature / p_abs,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::accuracy::{close, close_over, rel_err, within};
    use crate::params::actuator::ActuatorParams;

    /// The paper's 40 mL at 92.3 bar, nitrogen at 20 degC.
    fn gas(tau: f64) -> GasHeat {
        GasHeat {
            volume: 40e-6,
            precharge: 92.3e5,
            temperature: 293.15,
            kappa: 1.4,
            time_constant: tau,
        }
    }

    /// One classical RK4 step of y' = f(t, y).
    fn rk4<const K: usize>(
        f: &dyn Fn(f64, &[f64; K]) -> [f64; K],
        t: f64,
        y: &[f64; K],
        h: f64,
    ) -> [f64; K] {
        let add = |a: &[f64; K], b: &[f64; K], s: f64| -> [f64; K] {
            let mut out = *a;
            for i in 0..K {
                out[i] += s * b[i];
            }
            out
        };
        let k1 = f(t, y);
        let k2 = f(t + 0.5 * h, &add(y, &k1, 0.5 * h));
        let k3 = f(t + 0.5 * h, &add(y, &k2, 0.5 * h));
        let k4 = f(t + h, &add(y, &k3, h));
        let mut out = *y;
        for i in 0..K {
            out[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        out
    }

    /// Compresses the gas from V0 to V0/2 at a constant rate over `t_end` (s) in `steps`
    /// RK4 steps; calls `check(V, T)` after each step.
    fn compress(g: &GasHeat, t_end: f64, steps: usize, check: &mut dyn FnMut(f64, f64)) {
        let rate = -0.5 * g.volume / t_end;
        let vol = |t: f64| g.volume + rate * t;
        let f = |t: f64, y: &[f64; 1]| [g.temperature_rate(vol(t), rate, y[0])];
        let h = t_end / steps as f64;
        let mut y = [g.temperature];
        for k in 0..steps {
            let t = k as f64 * h;
            y = rk4(&f, t, &y, h);
            check(vol(t + h), y[0]);
        }
    }

    #[test]
    fn precharge_point_and_switch() {
        let g = gas(2.0);
        close(
            "pressure at the precharge point",
            g.pressure(40e-6, 293.15),
            92.3e5,
            2e-15,
        );
        close(
            "volume at the precharge point",
            g.gas_volume_at(92.3e5, 293.15),
            40e-6,
            2e-15,
        );
        assert_eq!(g.initial_temperature(), 293.15);
        // Nitrogen: 40 mL at 93.3 bar abs and 20 degC hold 4.290 g (to its last digit).
        close_over(
            "nitrogen mass (g)",
            g.gas_mass(R_NITROGEN),
            4.290e-3,
            1e-3,
            5e-4,
        );
        // tau = 0 (the default) is off, and so is a disabled accumulator.
        let mut p = ActuatorParams::default().accumulator;
        assert_eq!(p.thermal_time_constant, 0.0);
        assert_eq!(GasHeat::from_params(&p), None);
        p.thermal_time_constant = 2.0;
        let on = GasHeat::from_params(&p).unwrap();
        assert_eq!(on.kappa, p.polytropic_index);
        assert_eq!(on.temperature, p.gas_temperature);
        p.enabled = false;
        assert_eq!(GasHeat::from_params(&p), None);
    }

    #[test]
    fn tau_to_infinity_is_adiabatic() {
        // Halving the volume in 50 ms with tau = inf and tau = 1e9 s: p_abs*V^kappa and
        // T*V^(kappa - 1) stay at their precharge values: measured 3.1e-15 (RK4's error)
        // and 5.6e-12 (the heat of tau = 1e9 s, ~t/tau).
        for (tau, bound) in [(f64::INFINITY, 3e-14), (1e9, 6e-11)] {
            let g = gas(tau);
            let k = g.kappa;
            let pv0 = (g.precharge + P_ATM) * g.volume.powf(k);
            let tv0 = g.temperature * g.volume.powf(k - 1.0);
            let mut worst: f64 = 0.0;
            compress(&g, 0.05, 1000, &mut |v, t| {
                let p_abs = g.pressure(v, t) + P_ATM;
                worst = worst
                    .max((p_abs * v.powf(k) / pv0 - 1.0).abs())
                    .max((t * v.powf(k - 1.0) / tv0 - 1.0).abs());
            });
            within(
                &format!("tau = {tau} s: off the adiabat (relative)"),
                worst,
                bound,
            );
            // The end point: 2^1.4 times the absolute precharge, T0*2^0.4 = 386.81 K.
            let t_end = g.temperature * 2f64.powf(0.4);
            close_over("T0*2^0.4 against 386.81 K (K)", t_end, 386.81, 1.0, 0.005);
            if tau.is_infinite() {
                assert_eq!(g.heat_flow(t_end), 0.0);
            }
        }
    }

    #[test]
    fn tau_to_zero_is_isothermal() {
        // Halving the volume in 1 s with tau = 0.1 ms: p_abs*V stays at (P0 + p_atm)*V0 to
        // the quasi-steady lag T/T_w - 1 = -tau*(kappa - 1)*V'/V <= 4e-5 (V'/V <= 1/s).
        let g = gas(1e-4);
        let pv0 = (g.precharge + P_ATM) * g.volume;
        let rate = -0.5 * g.volume;
        let (mut worst, mut cooler): (f64, f64) = (0.0, 0.0);
        let mut last = (0.0, 0.0);
        compress(&g, 1.0, 100_000, &mut |v, t| {
            let dev = (g.pressure(v, t) + P_ATM) * v / pv0 - 1.0;
            // A compressed gas is never cooler than its shell.
            cooler = cooler.max(-dev);
            worst = worst.max(dev);
            last = (v, t);
        });
        within(
            "isothermal: p_abs*V below its start (relative)",
            cooler,
            2e-15,
        );
        within(
            "isothermal: p_abs*V above its start, of the lag 4.1e-5",
            worst / 4.1e-5,
            1.0,
        );
        let (v, t) = last;
        let lag = -g.time_constant * (g.kappa - 1.0) * rate / v;
        close(
            "the end temperature's lag against -tau*(kappa - 1)*V'/V",
            (t / g.temperature - 1.0) / lag,
            1.0,
            1e-3,
        );
    }

    #[test]
    fn closed_cycle_balances_work_heat_and_internal_energy() {
        // V = V0*(1 - 0.25*(1 - cos(w*t))) over one period at w*tau = 1 (the loss peak).
        // State: T, the absolute work in -integral p_abs dV, the gauge work in
        // -integral p dV and the heat to the shell integral Q_w dt.
        let period = 0.5;
        let w = 2.0 * std::f64::consts::PI / period;
        let g = gas(1.0 / w);
        let vol = |t: f64| g.volume * (1.0 - 0.25 * (1.0 - (w * t).cos()));
        let rate = |t: f64| -0.25 * g.volume * w * (w * t).sin();
        let f = |t: f64, y: &[f64; 4]| {
            let (v, dv) = (vol(t), rate(t));
            let p = g.pressure(v, y[0]);
            [
                g.temperature_rate(v, dv, y[0]),
                -(p + P_ATM) * dv,
                -p * dv,
                g.heat_flow(y[0]),
            ]
        };
        let steps = 20_000;
        let h = period / steps as f64;
        let mut y = [g.temperature, 0.0, 0.0, 0.0];
        let mut scale: f64 = 0.0;
        let (mut absolute, mut gauge): (f64, f64) = (0.0, 0.0);
        for k in 0..steps {
            let t = k as f64 * h;
            y = rk4(&f, t, &y, h);
            scale = scale.max(y[1].abs());
            // The audit holds at every instant, not only around the cycle.
            let [temp, w_abs, w_gauge, q] = y;
            let of = scale.max(1.0);
            absolute = absolute.max((w_abs - q - g.internal_energy(temp)).abs() / of);
            gauge = gauge.max((w_gauge - q - g.stored_energy(vol(t + h), temp)).abs() / of);
        }
        // Measured 9.1e-13 of the swing, and 3.9e-15, 2.5e-15 around the cycle.
        within(
            "W_abs = Q + U at every step (of the swing)",
            absolute,
            1e-11,
        );
        within(
            "W_gauge = Q + stored energy at every step (of the swing)",
            gauge,
            1e-11,
        );
        let [temp, w_abs, w_gauge, q] = y;
        close("the volume after one period", vol(period), g.volume, 2e-15);
        // Around the cycle the atmosphere's share cancels, and the work the gas did not
        // give back is heat: W = Q + dU, W > 0, Q > 0 (of the ~300 J swing).
        close_over(
            "around the cycle: W_abs against W_gauge",
            w_abs,
            w_gauge,
            scale,
            4e-14,
        );
        close_over(
            "around the cycle: W against Q + dU",
            w_abs,
            q + g.internal_energy(temp),
            scale,
            3e-14,
        );
        assert!(
            w_abs > 0.01 * scale && q > 0.0,
            "W = {w_abs}, Q = {q}, swing {scale}"
        );
    }

    /// Central difference of f at x with step h.
    fn fd(f: &dyn Fn(f64) -> f64, x: f64, h: f64) -> f64 {
        (f(x + h) - f(x - h)) / (2.0 * h)
    }

    /// The largest relative difference of analytic partials from their finite
    /// differences.
    #[derive(Default)]
    struct Partials(f64);

    impl Partials {
        fn check(&mut self, analytic: f64, fd: f64) {
            self.0 = self.0.max(rel_err(analytic, fd));
        }
    }

    #[test]
    fn jacobian_entries_match_finite_differences() {
        let g = gas(1.5);
        let mut parts = Partials::default();
        for (v, dv, t) in [
            (30e-6, -2e-4, 340.0),
            (22e-6, 3e-4, 290.0),
            (40e-6, 0.0, 250.0),
        ] {
            let j = g.temperature_rate_partials(v, dv, t);
            parts.check(
                j.temperature,
                fd(&|x| g.temperature_rate(v, dv, x), t, 1e-4 * t),
            );
            parts.check(j.volume, fd(&|x| g.temperature_rate(x, dv, t), v, 1e-6 * v));
            parts.check(
                j.volume_rate,
                fd(&|x| g.temperature_rate(v, x, t), dv, 1e-7),
            );
            let (p, dp_t, dp_v) = g.pressure_with_partials(v, t);
            assert_eq!(p, g.pressure(v, t));
            parts.check(dp_t, fd(&|x| g.pressure(v, x), t, 1e-4 * t));
            parts.check(dp_v, fd(&|x| g.pressure(x, t), v, 1e-6 * v));
            parts.check(g.heat_flow_slope(), fd(&|x| g.heat_flow(x), t, 1e-3));
        }
        // The held gas.
        for (p, t, dp) in [(120e5, 330.0, 4e8), (95e5, 280.0, -2e8)] {
            let h = g.held(p, t);
            let hp = |x: f64| g.held(x, t);
            let ht = |x: f64| g.held(p, x);
            parts.check(h.compliance_dp, fd(&|x| hp(x).compliance, p, 1e-5 * p));
            parts.check(h.compliance_dt, fd(&|x| ht(x).compliance, t, 1e-4 * t));
            parts.check(h.thermal_flow_dp, fd(&|x| hp(x).thermal_flow, p, 1e-5 * p));
            parts.check(h.thermal_flow_dt, fd(&|x| ht(x).thermal_flow, t, 1e-4 * t));
            let r = g.held_temperature_rate_partials(p, t, dp);
            let rate = |p: f64, t: f64, dp: f64| g.held_temperature_rate(p, t, dp);
            parts.check(r.pressure, fd(&|x| rate(x, t, dp), p, 1e-5 * p));
            parts.check(r.temperature, fd(&|x| rate(p, x, dp), t, 1e-4 * t));
            parts.check(r.pressure_rate, fd(&|x| rate(p, t, x), dp, 1e-4 * dp.abs()));
        }
        // Measured 2.0e-10.
        within(
            "analytic partials against central differences (relative)",
            parts.0,
            2e-9,
        );
    }

    #[test]
    fn held_gas_is_the_same_law() {
        // At the chamber pressure: V_gas = m_g*R*T/p_abs, V' = -C_gas*p' + q_th, and the
        // held dT/dt is the general one there; the pressure rate they imply is p'.
        let g = gas(0.8);
        let (mut pressure, mut rate, mut implied_rate) = (0.0f64, 0.0f64, 0.0f64);
        for (p, t, dp) in [
            (120e5, 330.0, 4e8),
            (95e5, 280.0, -2e8),
            (150e5, 293.15, 0.0),
        ] {
            let h = g.held(p, t);
            pressure = pressure.max(rel_err(g.pressure(h.volume, t), p));
            let dv = -h.compliance * dp + h.thermal_flow;
            let dt = g.held_temperature_rate(p, t, dp);
            rate = rate.max(rel_err(dt, g.temperature_rate(h.volume, dv, t)));
            let (_, dp_t, dp_v) = g.pressure_with_partials(h.volume, t);
            let implied = dp_v * dv + dp_t * dt;
            implied_rate = implied_rate.max((implied - dp).abs() / dp.abs().max(1e3));
        }
        // Rounding only (measured 0, 1.4e-16, 1.5e-16).
        within(
            "held gas: pressure at its volume (relative)",
            pressure,
            2e-15,
        );
        within(
            "held gas: dT/dt against the general law (relative)",
            rate,
            2e-15,
        );
        within(
            "held gas: the implied p' against p' (relative)",
            implied_rate,
            2e-15,
        );
        // Adiabatic held gas: the compliance of the polytrope on absolute pressure.
        let a = gas(f64::INFINITY).held(150e5, 380.0);
        assert_eq!(a.thermal_flow, 0.0);
        close(
            "adiabatic compliance against V/(kappa*p_abs)",
            a.compliance,
            a.volume / (1.4 * (150e5 + P_ATM)),
            2e-15,
        );
    }

    #[test]
    fn off_and_adiabatic_differ_by_the_atmosphere() {
        // The polytrope of eq. 9 on gauge pressure against the adiabatic gas here, at the
        // same gas volume: the offset p_atm*((V0/V)^n - 1) of the module header.
        let acc = crate::model::accumulator::Accumulator::new(40e-6, 92.3e5, 1.4);
        let g = gas(f64::INFINITY);
        let v = acc.gas_volume_at(150e5);
        let t = g.temperature * (g.volume / v).powf(g.kappa - 1.0);
        let offset = g.pressure(v, t) - acc.gas_pressure(v);
        let expected = P_ATM * ((40e-6 / v).powf(1.4) - 1.0);
        // Measured 8.7e-15.
        close(
            "offset against p_atm*((V0/V)^n - 1)",
            offset,
            expected,
            9e-14,
        );
        close_over("offset against 0.63 bar (bar)", offset, 0.63e5, 1e5, 0.005);
    }
}
