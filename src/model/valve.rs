//! Servo valve: a critically lapped 4-way flow valve, each metering edge a turbulent
//! orifice (paper eq. 1-5).
//!
//! ```text
//!   q = C_d*w*x_v*sqrt(2/rho*dp)                      (eq. 1, 2)
//!   q_n = C_d*w*x_vmax*sqrt(2/rho*p_n)                (eq. 3)
//!   => q = u*q_n*sqrt(dp/p_n),  u = x_v/x_vmax        (u in [-1, 1])
//!   => dp = (q/(u*q_n))^2 * p_n                       (eq. 4, 5; eq. 5's denominator is q_n^2)
//! ```
//! For u > 0 the valve connects P->A and B->T, for u < 0 P->B and A->T. A closed valve
//! (u = 0) passes no flow. Flow reverses with the sign of the pressure drop, so the
//! square root never sees a negative argument.

use crate::params::actuator::ValveParams;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ServoValve {
    /// q_n (m^3/s)
    pub rated_flow: f64,
    /// p_n (Pa)
    pub rated_pressure_drop: f64,
    /// q_n/sqrt(p_n) (m^3/s/Pa^0.5): eq. 4 as q = u*k*sqrt(dp), with no division on the
    /// right-hand side's critical path.
    flow_gain: f64,
}

impl From<&ValveParams> for ServoValve {
    fn from(p: &ValveParams) -> Self {
        ServoValve::new(p.rated_flow, p.rated_pressure_drop)
    }
}

impl ServoValve {
    pub fn new(rated_flow: f64, rated_pressure_drop: f64) -> Self {
        ServoValve {
            rated_flow,
            rated_pressure_drop,
            flow_gain: rated_flow / rated_pressure_drop.sqrt(),
        }
    }

    /// Flow (m^3/s) through one metering edge of opening |u| from `p_up` to `p_down` (Pa).
    /// Positive from `p_up` to `p_down`.
    #[inline]
    pub fn edge_flow(&self, opening: f64, p_up: f64, p_down: f64) -> f64 {
        let dp = p_up - p_down;
        let q = opening.abs() * (dp.abs().sqrt() * self.flow_gain);
        q.copysign(dp)
    }

    /// Pressure drop (Pa) that drives `flow` (m^3/s) through one edge of opening |u| (eq. 4, 5).
    /// Signed like the flow. Infinite when the edge is closed and a flow is asked of it.
    #[inline]
    pub fn edge_pressure_drop(&self, opening: f64, flow: f64) -> f64 {
        let open_flow = opening.abs() * self.rated_flow;
        if flow == 0.0 {
            return 0.0;
        }
        if open_flow == 0.0 {
            return f64::INFINITY.copysign(flow);
        }
        let r = flow / open_flow;
        r * r.abs() * self.rated_pressure_drop
    }

    /// d/dt of [`ServoValve::edge_pressure_drop`] at a fixed opening, the flow changing
    /// at `flow_rate` (Pa/s): dp = p_n (q/(u q_n))^2 sign(q), so
    /// d(dp)/dt = 2 p_n |q| q' / (u q_n)^2.
    #[inline]
    pub fn edge_pressure_drop_rate(&self, opening: f64, flow: f64, flow_rate: f64) -> f64 {
        let open_flow = opening.abs() * self.rated_flow;
        if open_flow == 0.0 {
            return 0.0;
        }
        2.0 * self.rated_pressure_drop * flow.abs() * flow_rate / (open_flow * open_flow)
    }

    /// The pressure-flow limit of the fully open valve into a chamber at pressure `p`
    /// from supply `p_s`: q_max(p) = q_n*sqrt((p_s - p)/p_n) (the green line of Fig. 4).
    pub fn limit_flow(&self, p_supply: f64, p_chamber: f64) -> f64 {
        self.edge_flow(1.0, p_supply, p_chamber)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::accuracy::{close, rel_err, within};

    fn valve() -> ServoValve {
        ServoValve::new(5e-4, 210e5)
    }

    #[test]
    fn rated_point_and_inverse() {
        let v = valve();
        close("rated flow", v.edge_flow(1.0, 210e5, 0.0), 5e-4, 2e-15);
        close("half open", v.edge_flow(0.5, 210e5, 0.0), 2.5e-4, 2e-15);
        close("reversed", v.edge_flow(1.0, 0.0, 210e5), -5e-4, 2e-15);
        assert_eq!(v.edge_flow(0.0, 210e5, 0.0), 0.0);
        let mut worst: f64 = 0.0;
        for &(u, q) in &[(1.0, 3e-4), (0.3, -1e-4), (-0.7, 2e-4)] {
            let dp = v.edge_pressure_drop(u, q);
            worst = worst.max(rel_err(v.edge_flow(u, dp, 0.0), q));
        }
        within("flow -> pressure drop -> flow (relative)", worst, 2e-15);
        assert!(v.edge_pressure_drop(0.0, 1e-4).is_infinite());
    }
}
