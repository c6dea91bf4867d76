//! Double-acting single-rod cylinder (paper eq. 6, 8, 13).
//!
//! ```text
//!   A_p = pi*D^2/4,  alpha = (D^2 - d^2)/D^2         (chamber B area = alpha*A_p)
//!   q_a = A_p*dx_p/dt,  q_b = alpha*A_p*dx_p/dt       (eq. 8, 6; incompressible oil)
//!   F = p_a*A_p - p_b*alpha*A_p                       (eq. 13)
//! ```

use crate::params::actuator::CylinderParams;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cylinder {
    /// A_p (m^2)
    pub area_a: f64,
    /// alpha (-)
    pub alpha: f64,
    /// stroke (m)
    pub stroke: f64,
}

impl From<&CylinderParams> for Cylinder {
    fn from(p: &CylinderParams) -> Self {
        let d2 = p.piston_diameter * p.piston_diameter;
        Cylinder {
            area_a: std::f64::consts::PI / 4.0 * d2,
            alpha: (d2 - p.rod_diameter * p.rod_diameter) / d2,
            stroke: p.stroke,
        }
    }
}

impl Cylinder {
    /// alpha*A_p (m^2)
    #[inline]
    pub fn area_b(&self) -> f64 {
        self.alpha * self.area_a
    }

    /// Hydraulic force on the piston (N), eq. 13.
    #[inline]
    pub fn force(&self, p_a: f64, p_b: f64) -> f64 {
        p_a * self.area_a - p_b * self.area_b()
    }

    /// Flow into chamber A at piston velocity v (m^3/s), eq. 8.
    #[inline]
    pub fn flow_a(&self, v: f64) -> f64 {
        self.area_a * v
    }

    /// Flow out of chamber B at piston velocity v (m^3/s), eq. 6.
    #[inline]
    pub fn flow_b(&self, v: f64) -> f64 {
        self.area_b() * v
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::accuracy::close;

    #[test]
    fn paper_geometry() {
        let c = Cylinder::from(&CylinderParams {
            piston_diameter: 0.025,
            rod_diameter: 0.016,
            stroke: 0.1,
            ..crate::params::actuator::ActuatorParams::default().cylinder
        });
        close("piston area", c.area_a, 4.908738521234052e-4, 2e-15);
        close("area ratio", c.alpha, 0.5904, 2e-15);
        // 10308.35 N to its last digit.
        close(
            "stall force at 210 bar",
            c.force(210e5, 0.0),
            10308.35,
            0.005 / 10308.35,
        );
    }
}
