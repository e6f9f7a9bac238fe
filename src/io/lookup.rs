//! The BRDF of a run at any pair of directions, interpolated from its table: what the renderer
//! exports ([`super::rgl`], [`super::merl`]) resample.
//!
//! The table holds bin averages, one table per simulated incident direction. For an isotropic
//! surface the BRDF depends on the outgoing azimuth only through φo − φi, so a table measured at
//! any φi serves every φi. The scheme, for f(wi, wo):
//!
//! - **Within one incident direction** ([`BrdfLookup::at_incident`]): bilinear in (θo, φo)
//!   between bin centres, periodic in φo. Between the pole and the first ring of centres
//!   (θo < Δθ/2) it interpolates linearly in θo toward the pole value, the mean of the first
//!   ring; beyond the last ring of centres (θo > 90° − Δθ/2) it keeps the last ring's value.
//!   At a bin centre it returns the bin's value exactly.
//! - **Symmetry** ([`BrdfLookup::at_incident_even`], used by [`BrdfLookup::eval`] and the
//!   exports): the BRDF of an isotropic surface is even in φo − φi and, at θi = 0, independent
//!   of φo; the table is so only up to noise. The even value is the mean of the values at
//!   ±(φo − φi), and at θi = 0 the mean over the ring of φo. (This also makes the exported
//!   file indifferent to readers that mirror (wi, wo) into one quadrant before looking up an
//!   isotropic material, as Mitsuba 3's `measured` plugin does.)
//! - **Across incident directions** ([`BrdfLookup::eval`]): linear in θi between the two
//!   simulated θi that bracket θ(wi). Outside the simulated range, reciprocity
//!   (f(wi, wo) = f(wo, wi)) is used when θ(wo) lies inside it; otherwise θi is clamped to the
//!   nearest simulated θi.
//!
//! [`BrdfLookup::new`] accepts isotropic surfaces (αx = αy) with distinct simulated θi; an
//! anisotropic table is looked up per simulated direction only ([`BrdfLookup::any_surface`],
//! [`BrdfLookup::at_table`]), the RGL export blending its directions itself.

use crate::report::RunTable;
use crate::{Error, Result};
use glam::DVec3;
use std::f64::consts::{FRAC_PI_2, TAU};

/// A run's table, ready to be evaluated at any (wi, wo).
pub struct BrdfLookup<'a> {
    table: &'a RunTable,
    /// Indices of `table.incidents`, sorted by θi.
    order: Vec<usize>,
    /// θi of `order`, radians.
    theta_i: Vec<f64>,
    /// Per incident direction (table order), the mean over φo of every θo ring, ring-major
    /// (ring × channels + channel). Ring 0's is also the pole's value.
    ring_mean: Vec<Vec<f64>>,
}

/// The value at polar angle `theta_o` of rows interpolated linearly between their centres
/// (`nt` rows of width π/(2 nt)): toward `pole(c)` below the first centre, the last row's value
/// above the last. `row(k, c)` is row k's value for channel c.
fn along_theta(
    nt: usize,
    theta_o: f64,
    pole: impl Fn(usize) -> f64,
    row: impl Fn(usize, usize) -> f64,
    out: &mut [f64],
) {
    let y = theta_o.clamp(0.0, FRAC_PI_2) / (FRAC_PI_2 / nt as f64) - 0.5;
    for (c, o) in out.iter_mut().enumerate() {
        *o = if y < 0.0 {
            // Between the pole (y = -0.5) and the first ring of centres.
            let t = (y + 0.5) / 0.5;
            (1.0 - t) * pole(c) + t * row(0, c)
        } else if y >= (nt - 1) as f64 {
            row(nt - 1, c)
        } else {
            let y0 = y.floor();
            let wy = y - y0;
            let k = y0 as usize;
            (1.0 - wy) * row(k, c) + wy * row(k + 1, c)
        };
    }
}

impl<'a> BrdfLookup<'a> {
    /// The lookup of `table`. `what` names the export in errors. Refuses an anisotropic surface
    /// (`surface.alpha_x` ≠ `surface.alpha_y`) and two incident directions with the same θi.
    pub fn new(table: &'a RunTable, what: &str) -> Result<Self> {
        if !table.isotropic() {
            return Err(Error::field(
                "surface.alpha_x",
                format!(
                    "{} (alpha_y = {})",
                    table.scene.surface.alpha_x, table.scene.surface.alpha_y
                ),
                format!(
                    "an isotropic surface (alpha_x = alpha_y) for {what}: its table depends on \
                     phi_o - phi_i alone"
                ),
            ));
        }
        let mut l = Self::any_surface(table, what)?;
        let mut order: Vec<usize> = (0..table.incidents.len()).collect();
        order.sort_by(|&a, &b| {
            let (x, y) = (
                table.incidents[a].incident.theta_i_deg,
                table.incidents[b].incident.theta_i_deg,
            );
            x.total_cmp(&y)
        });
        for w in order.windows(2) {
            let (a, b) = (&table.incidents[w[0]], &table.incidents[w[1]]);
            if a.incident.theta_i_deg == b.incident.theta_i_deg {
                return Err(Error::field(
                    "beam.theta_i_deg",
                    a.incident.theta_i_deg,
                    format!(
                        "one incident direction per theta_i for {what} (phi_i = {}° and {}° \
                         share it; an isotropic surface needs one)",
                        a.incident.phi_i_deg, b.incident.phi_i_deg
                    ),
                ));
            }
        }
        l.theta_i = order
            .iter()
            .map(|&k| table.incidents[k].incident.theta_i_deg.to_radians())
            .collect();
        l.order = order;
        Ok(l)
    }

    /// The lookup of any surface's table, for [`Self::at_table`] (an anisotropic table is
    /// looked up per simulated direction only). Its θi list is the table's, in the table's
    /// order.
    pub fn any_surface(table: &'a RunTable, what: &str) -> Result<Self> {
        super::check_channels(table, what)?;
        let order: Vec<usize> = (0..table.incidents.len()).collect();
        let theta_i = table
            .incidents
            .iter()
            .map(|r| r.incident.theta_i_deg.to_radians())
            .collect();
        let b = table.binning;
        let (nt, np, nc) = (b.theta_bins, b.phi_bins, table.channels().len());
        let ring_mean = table
            .incidents
            .iter()
            .map(|r| {
                (0..nt * nc)
                    .map(|i| {
                        let (row, c) = (i / nc, i % nc);
                        (0..np)
                            .map(|p| r.brdf[(row * np + p) * nc + c])
                            .sum::<f64>()
                            / np as f64
                    })
                    .collect()
            })
            .collect();
        Ok(Self {
            table,
            order,
            theta_i,
            ring_mean,
        })
    }

    /// Number of channels.
    pub fn channels(&self) -> usize {
        self.table.channels().len()
    }

    /// The simulated θi, radians: ascending for [`Self::new`], in the table's order for
    /// [`Self::any_surface`].
    pub fn theta_i(&self) -> &[f64] {
        &self.theta_i
    }

    /// The BRDF (1/sr) of the `k`-th simulated direction in ascending θi, at outgoing polar
    /// angle `theta_o` and azimuth `dphi` = φo − φi (radians), per channel into `out`.
    pub fn at_incident(&self, k: usize, theta_o: f64, dphi: f64, out: &mut [f64]) {
        self.at_table(self.order[k], theta_o, dphi, out);
    }

    /// [`Self::at_incident`] of the table's own `index`-th incident direction.
    pub fn at_table(&self, index: usize, theta_o: f64, dphi: f64, out: &mut [f64]) {
        let r = &self.table.incidents[index];
        let b = self.table.binning;
        let (nt, np, nc) = (b.theta_bins, b.phi_bins, self.channels());
        let dp = TAU / np as f64;
        let phi = (r.incident.phi_i_deg.to_radians() + dphi).rem_euclid(TAU);
        // Columns: the two φ centres around phi, periodically.
        let x = phi / dp - 0.5;
        let x0 = x.floor();
        let wx = x - x0;
        let c0 = (x0 as i64).rem_euclid(np as i64) as usize;
        let c1 = (c0 + 1) % np;
        let value = |row: usize, c: usize| {
            (1.0 - wx) * r.brdf[(row * np + c0) * nc + c] + wx * r.brdf[(row * np + c1) * nc + c]
        };
        let mean = &self.ring_mean[index];
        along_theta(nt, theta_o, |c| mean[c], value, &mut out[..nc]);
    }

    /// [`Self::at_incident`] made even in `dphi` (the mean at ±`dphi`), and at θi = 0 the mean
    /// over the ring of azimuths (the table's φo bin centres), per channel into `out`;
    /// `scratch` holds one value per channel.
    pub fn at_incident_even(
        &self,
        k: usize,
        theta_o: f64,
        dphi: f64,
        out: &mut [f64],
        scratch: &mut [f64],
    ) {
        let nc = self.channels();
        if self.theta_i[k] == 0.0 {
            // The mean over the ring of the bilinear value is the θ interpolation of the rings'
            // means.
            let mean = &self.ring_mean[self.order[k]];
            let nt = self.table.binning.theta_bins;
            let row = |row: usize, c: usize| mean[row * nc + c];
            along_theta(nt, theta_o, |c| mean[c], row, &mut out[..nc]);
            return;
        }
        self.at_incident(k, theta_o, dphi, out);
        self.at_incident(k, theta_o, -dphi, scratch);
        for (o, s) in out.iter_mut().zip(scratch.iter()).take(nc) {
            *o = (*o + s) / 2.0;
        }
    }

    /// The BRDF (1/sr) at (wi, wo), both unit directions above the horizon, per channel into
    /// `out`, by the scheme of the module notes (even in φo − φi). `scratch` holds two values
    /// per channel.
    pub fn eval(&self, wi: DVec3, wo: DVec3, out: &mut [f64], scratch: &mut [f64]) {
        let theta = |w: DVec3| w.z.clamp(-1.0, 1.0).acos();
        let (lo, hi) = (self.theta_i[0], self.theta_i[self.theta_i.len() - 1]);
        let inside = |t: f64| (lo..=hi).contains(&t);
        let (a, b) = if !inside(theta(wi)) && inside(theta(wo)) {
            (wo, wi)
        } else {
            (wi, wo)
        };
        let ti = theta(a).clamp(lo, hi);
        let dphi = b.y.atan2(b.x) - a.y.atan2(a.x);
        let to = theta(b);
        let k = self.theta_i.partition_point(|&t| t <= ti).max(1) - 1;
        let nc = self.channels();
        let (other, tmp) = scratch.split_at_mut(nc);
        if k + 1 >= self.theta_i.len() {
            self.at_incident_even(self.theta_i.len() - 1, to, dphi, out, tmp);
            return;
        }
        let w = (ti - self.theta_i[k]) / (self.theta_i[k + 1] - self.theta_i[k]);
        self.at_incident_even(k, to, dphi, out, tmp);
        self.at_incident_even(k + 1, to, dphi, other, tmp);
        for (o, s) in out.iter_mut().zip(other.iter()) {
            *o = (1.0 - w) * *o + w * s;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::direction as dir;
    use crate::report::RunTable;

    /// A one-channel table with brdf = 1 + θo(deg)/90 + cos(φo) at the bin centres.
    fn table() -> RunTable {
        let mut t =
            crate::fixtures::tables::synthetic_table(0.3, &[(50.0, 30.0), (10.0, 0.0)], (9, 12));
        let b = t.binning;
        let (dt, dp) = (90.0 / b.theta_bins as f64, 360.0 / b.phi_bins as f64);
        for r in &mut t.incidents {
            for row in 0..b.theta_bins {
                for col in 0..b.phi_bins {
                    let th = (row as f64 + 0.5) * dt;
                    let ph = ((col as f64 + 0.5) * dp).to_radians();
                    r.brdf[row * b.phi_bins + col] = 1.0 + th / 90.0 + ph.cos();
                }
            }
        }
        t
    }

    #[test]
    fn a_bin_centre_returns_the_bin_and_between_centres_is_linear() {
        let t = table();
        let l = BrdfLookup::new(&t, "a test").unwrap();
        // Sorted by θi: 10° (table index 1) comes first.
        assert_eq!(l.order, [1, 0]);
        let b = t.binning;
        let (dt, dp) = (FRAC_PI_2 / b.theta_bins as f64, TAU / b.phi_bins as f64);
        let mut out = [0.0];
        let r = &t.incidents[0];
        let phi_i = r.incident.phi_i_deg.to_radians();
        // A centre: row 2, column 3.
        l.at_incident(1, 2.5 * dt, 3.5 * dp - phi_i, &mut out);
        let want = r.brdf[2 * b.phi_bins + 3];
        assert!((out[0] - want).abs() < 1e-12, "{} vs {want}", out[0]);
        // Halfway between rows 2 and 3 at a column centre: the mean of the two.
        l.at_incident(1, 3.0 * dt, 3.5 * dp - phi_i, &mut out);
        let mean = (r.brdf[2 * b.phi_bins + 3] + r.brdf[3 * b.phi_bins + 3]) / 2.0;
        assert!((out[0] - mean).abs() < 1e-12);
    }

    #[test]
    fn the_pole_is_the_first_rings_mean_and_phi_wraps() {
        let t = table();
        let l = BrdfLookup::new(&t, "a test").unwrap();
        let (mut a, mut b) = ([0.0], [0.0]);
        l.at_incident(0, 0.0, 0.3, &mut a);
        l.at_incident(0, 0.0, 2.0, &mut b);
        assert!((a[0] - b[0]).abs() < 1e-12, "the pole has one value");
        let ring0 = &t.incidents[1].brdf[..t.binning.phi_bins];
        let mean = ring0.iter().sum::<f64>() / ring0.len() as f64;
        assert!((a[0] - mean).abs() < 1e-12);
        // φ and φ + 2π are the same azimuth.
        l.at_incident(0, 0.7, 0.1, &mut a);
        l.at_incident(0, 0.7, 0.1 + TAU, &mut b);
        assert!((a[0] - b[0]).abs() < 1e-12);
    }

    #[test]
    fn eval_interpolates_in_theta_i_and_uses_reciprocity_outside_the_range() {
        let t = table();
        let l = BrdfLookup::new(&t, "a test").unwrap();
        let (mut out, mut s, mut a, mut b, mut t) = ([0.0], [0.0; 2], [0.0], [0.0], [0.0]);
        // θi = 30°, halfway between 10° and 50°.
        let wi = dir(30f64.to_radians(), 0.0);
        let wo = dir(0.6, 2.0);
        l.eval(wi, wo, &mut out, &mut s);
        l.at_incident_even(0, 0.6, 2.0, &mut a, &mut t);
        l.at_incident_even(1, 0.6, 2.0, &mut b, &mut t);
        assert!((out[0] - (a[0] + b[0]) / 2.0).abs() < 1e-12);
        // Even in φo − φi.
        let mut c = [0.0];
        l.eval(wi, dir(0.6, -2.0), &mut c, &mut s);
        assert!((c[0] - out[0]).abs() < 1e-12);
        // θ(wi) = 70° is outside [10°, 50°] and θ(wo) = 0.6 rad inside: the roles swap.
        let wi = dir(70f64.to_radians(), 0.0);
        l.eval(wi, wo, &mut out, &mut s);
        let mut swapped = [0.0];
        l.eval(wo, wi, &mut swapped, &mut s);
        assert_eq!(out, swapped);
    }

    #[test]
    fn normal_incidence_is_the_mean_over_the_ring() {
        let t = crate::fixtures::tables::synthetic_table(0.3, &[(0.0, 0.0), (30.0, 0.0)], (9, 12));
        let l = BrdfLookup::new(&t, "a test").unwrap();
        let (mut a, mut b, mut s) = ([0.0], [0.0], [0.0]);
        l.at_incident_even(0, 0.4, 0.0, &mut a, &mut s);
        l.at_incident_even(0, 0.4, 1.3, &mut b, &mut s);
        assert!((a[0] - b[0]).abs() < 1e-12);
        let np = t.binning.phi_bins;
        let mean = (0..np)
            .map(|c| {
                l.at_incident(0, 0.4, (c as f64 + 0.5) * TAU / np as f64, &mut s);
                s[0]
            })
            .sum::<f64>()
            / np as f64;
        assert!((a[0] - mean).abs() < 1e-12);
    }

    #[test]
    fn an_anisotropic_surface_is_refused_with_the_field() {
        let mut t = table();
        t.scene.surface.alpha_y *= 2.0;
        let e = BrdfLookup::new(&t, "the test export")
            .err()
            .unwrap()
            .to_string();
        assert!(
            e.contains("surface.alpha_x") && e.contains("isotropic"),
            "{e}"
        );
    }
}
