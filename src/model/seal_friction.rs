//! Seal friction on the piston (beyond the paper, whose only friction is the load's
//! viscous B*v, eq. 14): Coulomb friction with a Stribeck breakaway peak, smoothed through
//! v = 0 so the stiff solver sees a finite, continuous slope. The static map of
//! Armstrong-Helouvry, Dupont & Canudas de Wit, "A survey of models, analysis tools and
//! compensation methods for the control of machines with friction", Automatica 30(7)
//! (1994), with the tanh regularisation of e.g. Andersson, Soederberg & Bjoerklund,
//! "Friction models for sliding dry, boundary and mixed lubricated contacts", Tribology
//! International 40(4) (2007).
//!
//! ```text
//!   F_f(v) = g(v)*tanh(v/v_eps),  g(v) = F_c + F_st*exp(-(v/v_s)^2)       (N, along v)
//!     F_c: Coulomb force, F_st: Stribeck excess (breakaway F_c + F_st, i.e. the brief's
//!     F_s - F_c), v_s: Stribeck velocity, v_eps: smoothing velocity
//!   dF_f/dv = g'(v)*tanh(v/v_eps) + g(v)/(v_eps*cosh^2(v/v_eps)),
//!     g'(v) = -2*v/v_s^2*F_st*exp(-(v/v_s)^2);   at v = 0: (F_c + F_st)/v_eps
//!   P_f = F_f(v)*v >= 0 (W, dissipated: F_f is odd and has the sign of v),
//!     dP_f/dv = F_f + v*dF_f/dv
//!   |v| >> v_s, v_eps: F_f = F_c*sign(v) (errors F_st*exp(-(v/v_s)^2), 2*F_c*exp(-2|v|/v_eps))
//!   F_c = F_st = 0: off, F_f = dF_f/dv = P_f = 0.0 exactly, v_s and v_eps unread.
//!   Piston (for the integrator): m*dv/dt = F - B*v - F_f(v).
//! ```
//! Smoothing: sign(v) jumps by 2*(F_c + F_st) at v = 0, which a Rosenbrock step with an
//! analytic Jacobian cannot follow (it chatters or its step collapses); stick-slip with a
//! sticking mode would need events. tanh is smooth, odd and bounded by 1, so the force
//! never exceeds the unsmoothed map, and it reaches sign(v) exponentially, where the
//! algebraic v/sqrt(v^2 + v_eps^2) leaves a 1/v^2 tail (v_eps^2/(2*v^2) of F_c) at every
//! speed. The price: near v = 0 the seal acts as a damper of (F_c + F_st)/v_eps, so a
//! force below breakaway makes the piston creep at v = v_eps*atanh(F/(F_c + F_st))
//! instead of sticking, and the stiffness (F_c + F_st)/(m*v_eps) grows as v_eps shrinks.
//! v_eps must stay well below v_s, or the tanh rises after the Stribeck excess has decayed:
//! with F_c = 0 the peak of F_f reaches 93 % of F_st at v_eps = v_s/10 (the defaults),
//! 99.8 % at v_s/100, only 38 % at v_eps = v_s.

use crate::params::actuator::CylinderParams;

/// Seal friction F_f(v).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SealFriction {
    /// F_c (N), >= 0
    pub coulomb: f64,
    /// F_st (N), >= 0: breakaway force above Coulomb
    pub stribeck: f64,
    /// v_s (m/s), > 0
    pub stribeck_velocity: f64,
    /// v_eps (m/s), > 0
    pub smoothing_velocity: f64,
}

impl From<&CylinderParams> for SealFriction {
    fn from(p: &CylinderParams) -> Self {
        SealFriction {
            coulomb: p.coulomb_friction,
            stribeck: p.stribeck_friction,
            stribeck_velocity: p.stribeck_velocity,
            smoothing_velocity: p.friction_smoothing_velocity,
        }
    }
}

impl SealFriction {
    /// From the settings: `None` while both forces are 0 (off).
    pub fn from_params(p: &CylinderParams) -> Option<Self> {
        let f = SealFriction::from(p);
        (!f.is_off()).then_some(f)
    }

    /// F_c = F_st = 0.
    #[inline]
    pub fn is_off(&self) -> bool {
        self.coulomb == 0.0 && self.stribeck == 0.0
    }

    /// F_c + F_st: the unsmoothed breakaway force (N).
    pub fn breakaway_force(&self) -> f64 {
        self.coulomb + self.stribeck
    }

    /// F_f(v) (N) at piston velocity v (m/s): along v, so it enters the piston's equation
    /// of motion with a minus sign.
    #[inline]
    pub fn force(&self, v: f64) -> f64 {
        if self.is_off() {
            return 0.0;
        }
        let r = v / self.stribeck_velocity;
        (self.coulomb + self.stribeck * (-r * r).exp()) * (v / self.smoothing_velocity).tanh()
    }

    /// (F_f(v), dF_f/dv) (N, N/(m/s)).
    #[inline]
    pub fn force_with_slope(&self, v: f64) -> (f64, f64) {
        if self.is_off() {
            return (0.0, 0.0);
        }
        let (vs, ve) = (self.stribeck_velocity, self.smoothing_velocity);
        let r = v / vs;
        let excess = self.stribeck * (-r * r).exp();
        let g = self.coulomb + excess;
        let dg = -2.0 * r / vs * excess;
        let x = v / ve;
        let s = x.tanh();
        // sech^2 = 1/cosh^2: no cancellation as 1 - tanh^2 has; 0 once cosh overflows.
        let c = x.cosh();
        (g * s, dg * s + g / (ve * c * c))
    }

    /// P_f = F_f(v)*v >= 0: power the seal dissipates (W), for the energy audit.
    #[inline]
    pub fn power(&self, v: f64) -> f64 {
        if self.is_off() {
            return 0.0;
        }
        // F_f has the sign of v (tanh keeps it in floating point), so the product is >= 0.
        self.force(v) * v
    }

    /// (P_f, dP_f/dv) (W, W/(m/s)).
    #[inline]
    pub fn power_with_slope(&self, v: f64) -> (f64, f64) {
        if self.is_off() {
            return (0.0, 0.0);
        }
        let (f, df) = self.force_with_slope(v);
        (f * v, f + v * df)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::accuracy::{close, close_over, plausible, within};
    use crate::params::actuator::ActuatorParams;

    fn seal() -> SealFriction {
        SealFriction {
            coulomb: 150.0,
            stribeck: 100.0,
            stribeck_velocity: 0.01,
            smoothing_velocity: 1e-4,
        }
    }

    /// Velocities from -2 m/s to 2 m/s, dense around 0 and v_s.
    fn speeds() -> Vec<f64> {
        let mut v: Vec<f64> = (-400..=400)
            .map(|k| 2.0 * (k as f64 / 400.0).powi(3))
            .collect();
        v.extend([1e-9, 1e-6, 5e-5, 1e-4, 3e-4, 0.005, 0.01, 0.02, 0.05]);
        v
    }

    #[test]
    fn off_is_exactly_zero() {
        let f = SealFriction::from(&ActuatorParams::default().cylinder);
        assert!(f.is_off());
        assert_eq!(
            SealFriction::from_params(&ActuatorParams::default().cylinder),
            None
        );
        // Even with velocities that would make the smoothed law NaN (0/0).
        let odd = SealFriction {
            stribeck_velocity: 0.0,
            smoothing_velocity: 0.0,
            ..f
        };
        for g in [f, odd] {
            for v in speeds().into_iter().chain([0.0, -0.0, f64::MAX, -1e300]) {
                assert_eq!(g.force(v).to_bits(), 0.0f64.to_bits(), "{v}");
                assert_eq!(g.force_with_slope(v), (0.0, 0.0));
                assert_eq!(g.power(v).to_bits(), 0.0f64.to_bits());
                assert_eq!(g.power_with_slope(v), (0.0, 0.0));
            }
        }
    }

    #[test]
    fn odd_and_dissipative() {
        let mut largest: f64 = 0.0;
        for f in [
            seal(),
            SealFriction {
                coulomb: 0.0,
                ..seal()
            },
            SealFriction {
                stribeck: 0.0,
                ..seal()
            },
        ] {
            assert_eq!(f.force(0.0), 0.0);
            for v in speeds() {
                let (fv, dfv) = f.force_with_slope(v);
                assert_eq!(fv, f.force(v));
                assert_eq!(f.force(-v), -fv, "odd at {v}");
                assert_eq!(f.force_with_slope(-v).1, dfv, "even slope at {v}");
                assert!(f.power(v) >= 0.0 && f.power_with_slope(v).0 == f.power(v));
                assert!(fv * v >= 0.0, "opposes the motion at {v}");
                largest = largest.max(fv.abs() / f.breakaway_force());
            }
        }
        plausible("|F| over the breakaway force, largest", largest, 0.0, 1.0);
    }

    #[test]
    fn limits() {
        let f = seal();
        // |v| >> v_s: Coulomb, to rounding.
        let (mut coulomb, mut slope): (f64, f64) = (0.0, 0.0);
        for v in [0.1, 0.5, 2.0] {
            coulomb = coulomb
                .max((f.force(v) - 150.0).abs())
                .max((f.force(-v) + 150.0).abs());
            slope = slope.max(f.force_with_slope(v).1.abs());
        }
        within(
            "|v| >> v_s: force against F_c (of F_c)",
            coulomb / 150.0,
            2e-15,
        );
        within("|v| >> v_s: slope (N s/m)", slope, 2e-15);
        // Near v = 0 a damper of (F_c + F_st)/v_eps ...
        let (_, slope0) = f.force_with_slope(0.0);
        assert_eq!(slope0, 250.0 / 1e-4);
        // tanh's cubic term, (v/v_eps)^2/3 = 3.3e-11 (measured the same).
        close(
            "F(1 nm/s)/v against the slope at 0",
            f.force(1e-9) / 1e-9,
            slope0,
            4e-10,
        );
        // ... and at v_eps << |v| << v_s the breakaway force.
        close(
            "F(2 mm/s) against F_c + F_st*exp(-(v/v_s)^2)",
            f.force(2e-3),
            150.0 + 100.0 * (-0.04f64).exp(),
            2e-15,
        );
        // The peak with v_eps = v_s/10 and F_c = 0: 93 % of F_st (module header).
        let st = SealFriction {
            coulomb: 0.0,
            smoothing_velocity: 1e-3,
            ..f
        };
        let peak = (1..20_000)
            .map(|k| st.force(k as f64 * 1e-6))
            .fold(0.0, f64::max);
        close_over(
            "the peak over F_st against 0.9297 (its last digit)",
            peak / 100.0,
            0.9297,
            1.0,
            5e-5,
        );
    }

    #[test]
    fn slopes_match_finite_differences() {
        let f = seal();
        // Relative error beyond the rounding allowance of the difference.
        let beyond = |d: f64, rounding: f64, scale: f64| {
            let excess = (d.abs() - rounding).max(0.0);
            if excess == 0.0 {
                0.0
            } else {
                excess / scale.abs()
            }
        };
        let (mut force, mut power): (f64, f64) = (0.0, 0.0);
        for v in speeds() {
            if v == 0.0 {
                continue;
            }
            let h = 1e-7 * v.abs().max(1e-4);
            // Truncation ~1e-14 relative; rounding of the difference ~eps*|F|/h.
            let rounding = 1e-15 / h;
            let (_, df) = f.force_with_slope(v);
            let fd = (f.force(v + h) - f.force(v - h)) / (2.0 * h);
            force = force.max(beyond(df - fd, rounding * f.breakaway_force(), df));
            let (_, dp) = f.power_with_slope(v);
            let fd = (f.power(v + h) - f.power(v - h)) / (2.0 * h);
            power = power.max(beyond(dp - fd, rounding * f.power(v).abs().max(1.0), dp));
        }
        // Measured: none beyond the round-off.
        within("dF/dv against central differences (relative)", force, 2e-15);
        within("dP/dv against central differences (relative)", power, 2e-15);
    }
}
