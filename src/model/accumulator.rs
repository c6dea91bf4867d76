//! Gas-charged accumulator on chamber A (paper eq. 9-12).
//!
//! ```text
//!   P0*V0^n = P_gas*V_gas^n = const                 (eq. 9)
//!   q_c = dV_gas/dt                                 (eq. 10; q_c > 0 when it gives oil)
//!   dP_gas/dt = -n*P_gas/V_gas * q_c                (eq. 12)
//! ```
//! The gas volume V_gas is the state; the pressure follows from eq. 9, so it is exact at
//! every switch (no drift between P and V). The accumulator holds oil only while
//! V_gas < V0; at V_gas = V0 it is out of the circuit until the chamber pressure rises
//! above P0 again.

use crate::params::actuator::AccumulatorParams;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Accumulator {
    /// V0 (m^3)
    pub volume: f64,
    /// P0 (Pa)
    pub precharge: f64,
    /// n (-)
    pub polytropic_index: f64,
    /// ln V0: eq. 9 as P0*exp(n*(ln V0 - ln V_gas)) in the paper model
    /// ([`Accumulator::gas_pressure_fast`]).
    ln_volume: f64,
}

impl From<&AccumulatorParams> for Accumulator {
    fn from(p: &AccumulatorParams) -> Self {
        Accumulator::new(p.volume, p.precharge_pressure, p.polytropic_index)
    }
}

impl Accumulator {
    pub fn new(volume: f64, precharge: f64, polytropic_index: f64) -> Self {
        Accumulator {
            volume,
            precharge,
            polytropic_index,
            ln_volume: volume.ln(),
        }
    }

    /// P_gas(V_gas) from eq. 9 (Pa).
    #[inline]
    pub fn gas_pressure(&self, gas_volume: f64) -> f64 {
        self.precharge * super::pow_pos(self.volume / gas_volume, self.polytropic_index)
    }

    /// P_gas(V_gas) from eq. 9 as P0*exp(n*(ln V0 - ln V_gas)): no division before the
    /// logarithm, which the paper model's right-hand side waits on at every stage. Equal
    /// to [`Accumulator::gas_pressure`] to about 1e-15 relative (exactly P0 at V0). The
    /// compressible model keeps `gas_pressure`, so its numbers stay as they were.
    #[inline]
    pub fn gas_pressure_fast(&self, gas_volume: f64) -> f64 {
        self.precharge * (self.polytropic_index * (self.ln_volume - gas_volume.ln())).exp()
    }

    /// dP_gas/dt on the polytrope (eq. 9) at `gas_volume`, where the pressure is `p`,
    /// the volume changing at `volume_rate`: -n p V'/V (Pa/s).
    #[inline]
    pub fn gas_pressure_rate(&self, gas_volume: f64, p: f64, volume_rate: f64) -> f64 {
        -self.polytropic_index * p / gas_volume * volume_rate
    }

    /// Gas volume at pressure `p` (Pa) on the same polytrope (m^3), for p >= P0.
    pub fn gas_volume_at(&self, p: f64) -> f64 {
        self.volume * (self.precharge / p).powf(1.0 / self.polytropic_index)
    }

    /// Oil held (m^3).
    #[inline]
    pub fn oil_volume(&self, gas_volume: f64) -> f64 {
        self.volume - gas_volume
    }

    /// Energy stored in the gas relative to precharge: -integral of P dV from V0 (J).
    /// n != 1: P0*V0/(n-1) * ((V0/V)^(n-1) - 1); n = 1: P0*V0*ln(V0/V).
    pub fn stored_energy(&self, gas_volume: f64) -> f64 {
        let n = self.polytropic_index;
        let r = self.volume / gas_volume;
        let pv = self.precharge * self.volume;
        if (n - 1.0).abs() < 1e-12 {
            pv * r.ln()
        } else {
            // expm1/ln_1p keep precision when V is close to V0.
            pv / (n - 1.0) * ((n - 1.0) * r.ln()).exp_m1()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::accuracy::{close, rel_err, within};

    #[test]
    fn polytrope_and_energy() {
        let a = Accumulator::new(40e-6, 92.3e5, 1.4);
        assert_eq!(a.gas_pressure(40e-6), 92.3e5);
        assert_eq!(a.gas_pressure_fast(40e-6), 92.3e5);
        let fast = [39e-6, 30e-6, 20e-6, 10e-6, 41e-6]
            .map(|v| rel_err(a.gas_pressure_fast(v), a.gas_pressure(v)))
            .into_iter()
            .fold(0.0, f64::max);
        within("fast gas pressure against powf (relative)", fast, 4e-15);
        let v = a.gas_volume_at(150e5);
        close(
            "pressure at the volume of 150 bar",
            a.gas_pressure(v),
            150e5,
            2e-15,
        );
        // Stored energy equals the numerical integral of P dV.
        let n = 20_000;
        let mut e = 0.0;
        for k in 0..n {
            let v0 = 40e-6 - (40e-6 - v) * k as f64 / n as f64;
            let v1 = 40e-6 - (40e-6 - v) * (k + 1) as f64 / n as f64;
            e += 0.5 * (a.gas_pressure(v0) + a.gas_pressure(v1)) * (v0 - v1);
        }
        // The trapezoids' error: measured 8.7e-11.
        close(
            "stored energy against the trapezoids",
            a.stored_energy(v),
            e,
            9e-10,
        );
        let iso = Accumulator::new(a.volume, a.precharge, 1.0);
        close(
            "isothermal stored energy, P0*V0*ln 2",
            iso.stored_energy(20e-6),
            92.3e5 * 40e-6 * 2f64.ln(),
            2e-15,
        );
    }
}
