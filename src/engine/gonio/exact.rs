//! The exact table of the NDF-only configuration (shadowing and masking off, one bounce).
//!
//! Every facet t is lit with weight a_t = A_t max(0, wi·n_t) and sends it, times its
//! reflectance, to the mirror direction wo_t = 2(wi·n_t)n_t − wi. So the expected BRDF of bin b
//! is f_b = Σ_{t: wo_t ∈ b} a_t R(wi·n_t) / (A_macro cos θi Ω⊥_b), with nothing random in it:
//! the simulation of that configuration must agree with it up to sampling noise.

use super::path::facet_reflectance;
use crate::fresnel::Fresnel;
use crate::mesh::Mesh;
use crate::table::Binning;
use glam::DVec3;

/// Expected BRDF (1/sr) per bin of channel `channel` for light from `wi`, and the fraction of
/// the incident flux reflected below the horizon (lost: counted as terminated).
pub fn ndf_only_brdf(
    mesh: &Mesh,
    wi: DVec3,
    fresnel: &Fresnel,
    channel: usize,
    binning: Binning,
) -> (Vec<f64>, f64) {
    let mut p = vec![0.0; binning.len()];
    let mut below = 0.0;
    for t in 0..mesh.triangles.len() {
        let a = (0.5 * mesh.cross(t).dot(wi)).max(0.0);
        if a == 0.0 {
            continue;
        }
        let n = mesh.normal(t);
        let c = wi.dot(n);
        let wo = 2.0 * c * n - wi;
        let e = a * facet_reflectance(fresnel, c, channel) / wi.z;
        if wo.z > 0.0 {
            p[binning.bin_of(wo)] += e;
        } else {
            below += e;
        }
    }
    for (b, v) in p.iter_mut().enumerate() {
        *v /= binning.projected_solid_angle(b / binning.phi_bins);
    }
    (p, below)
}
