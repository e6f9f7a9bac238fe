//! Spherical geometry: unit directions from polar and azimuthal angles and back, and a scene's
//! incident direction. Angles are radians unless a name says degrees; θ is measured from +z,
//! φ from +x counter-clockwise.

use glam::DVec3;
use serde::Serialize;

/// The unit direction with polar angle `theta` and azimuth `phi` (radians).
pub fn direction(theta: f64, phi: f64) -> DVec3 {
    let (st, ct) = theta.sin_cos();
    let (sp, cp) = phi.sin_cos();
    DVec3::new(st * cp, st * sp, ct)
}

/// [`direction`] with the angles in degrees.
pub fn direction_deg(theta_deg: f64, phi_deg: f64) -> DVec3 {
    direction(theta_deg.to_radians(), phi_deg.to_radians())
}

/// Polar angle θ ∈ [0, π] and azimuth φ ∈ [0, 2π) (radians) of a unit vector.
pub fn theta_phi(w: DVec3) -> (f64, f64) {
    let theta = w.z.clamp(-1.0, 1.0).acos();
    let mut phi = w.y.atan2(w.x);
    if phi < 0.0 {
        phi += std::f64::consts::TAU;
    }
    (theta, phi)
}

/// One incident direction, in degrees.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Incident {
    /// Polar angle from +z toward the light, in [0, [`crate::scene::MAX_THETA_I_DEG`]] degrees.
    pub theta_i_deg: f64,
    /// Azimuth from +x, counter-clockwise, in [0, 360).
    pub phi_i_deg: f64,
}

impl Incident {
    /// The unit direction toward the light.
    pub fn wi(&self) -> DVec3 {
        direction_deg(self.theta_i_deg, self.phi_i_deg)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn theta_phi_inverts_direction() {
        for (t, p) in [(0.3, 0.2), (1.2, 3.5), (0.01, 6.2), (1.5, 4.0)] {
            let (t2, p2) = theta_phi(direction(t, p));
            assert!((t - t2).abs() < 1e-12 && (p - p2).abs() < 1e-12, "{t} {p}");
        }
        let w = Incident {
            theta_i_deg: 30.0,
            phi_i_deg: 90.0,
        }
        .wi();
        assert!((w - direction(30f64.to_radians(), 90f64.to_radians())).length() == 0.0);
    }
}
