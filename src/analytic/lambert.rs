//! Lambert's ideal diffuse reflector: f = k_d / π (1/sr), so its albedo is k_d at every
//! incidence.

use super::Brdf;
use glam::DVec3;
use std::f64::consts::FRAC_1_PI;

/// f(wi, wo) = k_d/π for wi, wo above the horizon, else 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lambert {
    /// Diffuse albedo k_d (1 conserves energy exactly).
    pub kd: f64,
}

impl Lambert {
    /// f = k_d/π; `kd` is the albedo at every incidence (unchecked: values above 1 create energy).
    pub fn new(kd: f64) -> Self {
        Self { kd }
    }
}

impl Brdf for Lambert {
    fn eval(&self, wi: DVec3, wo: DVec3) -> f64 {
        if wi.z <= 0.0 || wo.z <= 0.0 {
            return 0.0;
        }
        self.kd * FRAC_1_PI
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analytic::quadrature::integrate;
    use std::f64::consts::FRAC_PI_2;

    #[test]
    fn lambert_albedo_is_kd_and_nothing_leaves_below_the_horizon() {
        let m = Lambert::new(0.8);
        let wi = crate::analytic::direction(0.7, 0.0);
        // ∫ f cos θ dω = 2π ∫ f cos θ sin θ dθ.
        let a = integrate(
            |t| {
                2.0 * std::f64::consts::PI
                    * m.eval(wi, crate::analytic::direction(t, 0.3))
                    * t.cos()
                    * t.sin()
            },
            &[0.0, FRAC_PI_2],
            1e-14,
        );
        assert!((a.value - 0.8).abs() < 1e-13, "{a:?}");
        assert_eq!(m.eval(wi, DVec3::new(1.0, 0.0, 0.0)), 0.0);
        assert_eq!(m.eval(DVec3::new(0.0, 0.6, -0.8), DVec3::Z), 0.0);
    }
}
