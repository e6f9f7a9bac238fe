//! [`TableBrdf`]: a simulated table evaluated at arbitrary (wi, wo), for shading.
//!
//! What it does, exactly (directions in the local frame, +z the macro normal):
//!
//! 1. If wi or wo is at or below the horizon (z ≤ 0) the value is 0.
//! 2. **Choosing simulated incident directions.** The table's incident directions are grouped
//!    into *levels* of equal θi.
//!    - Isotropic surface (αx = αy): all directions form one group. The query is rotated
//!      about +z so that its φi equals each simulated direction's φi (the BRDF of an isotropic
//!      surface depends on azimuths only through φo − φi); several simulated directions at one
//!      θi are averaged.
//!    - Anisotropic surface (axes along x and y): the surface's statistics are unchanged by
//!      the mirrors x → −x and y → −y, so the query and every simulated direction are first
//!      mirrored into the quadrant 0 ≤ φi ≤ 90° (the query's wo with it; a simulated direction's
//!      table is read back through its own mirrors). The simulated directions are grouped by
//!      that folded φi, and the query's folded φi is interpolated linearly between the two
//!      groups that bracket it (outside them, the nearest group alone). Within a group the
//!      query is rotated about +z onto the group's φi, which is exact only at the group's φi.
//!
//!    Within a group, the query's θi is interpolated linearly between the two levels that
//!    bracket it; outside the simulated range the nearest level is used alone (no
//!    extrapolation).
//! 3. **Moving the lobe with θi.** Blending two tables of different θi directly would blend
//!    two specular peaks at different places into two half-height peaks. Instead, each level k
//!    is looked up at the outgoing direction that has, relative to its own incident direction
//!    wi_k, the query's half vector h = normalize(wi + wo): wo_k = 2 (wi_k·h) h − wi_k. At a
//!    simulated direction (wi = wi_k) this is wo itself. Where wo_k falls below the horizon,
//!    the horizon direction of the same azimuth is used (so the value stays continuous).
//! 4. **Within one table**, the value at (θo, φo) is bilinear in θo and φo between the four
//!    nearest bin centres; φo wraps around, and θo outside the first and last row centres takes
//!    the edge row (no extrapolation).
//! 5. **Pooling near the pole.** Bins near θo = 0 are narrow wedges with the smallest
//!    projected solid angles and so the largest noise, which shading turns into a star
//!    around every place where a looked-up direction passes the pole. Before interpolation,
//!    each bin of θ row t is therefore replaced by the mean of the ⌈w⌉ (odd) φ columns centred
//!    on it, w = Δθ / (sin θt · Δφ), so the pooled patch is about as wide on the sphere as it
//!    is tall (rows with w < 2, θt > 14.5° for the default 2° × 4° bins, keep their bins); the first
//!    row, a cap around the normal, is pooled whole. At normal incidence on an isotropic
//!    surface the table cannot depend on φo, so every row is pooled whole (a function of θo
//!    alone). lobes.png and hemisphere.png show the unpooled bins.

use super::Brdf;
use crate::report::{IncidentTable, RunTable};
use crate::table::Binning;
use crate::{Error, Result};
use glam::DVec3;
use std::f64::consts::{FRAC_PI_2, TAU};

/// A simulated table as a BRDF of one channel. See the module documentation for the exact
/// interpolation.
#[derive(Debug, Clone)]
pub struct TableBrdf<'a> {
    table: &'a RunTable,
    /// Groups of incident directions by φi (one group for an isotropic surface).
    groups: Vec<Group>,
    /// Per incident direction: the channel's bin values after pooling (see the module
    /// documentation), index θ row × phi_bins + φ column.
    values: Vec<Vec<f64>>,
    /// Per incident direction: the mirrors (x → −x, y → −y) that fold its φi into [0°, 90°].
    mirrors: Vec<(bool, bool)>,
    isotropic: bool,
}

#[derive(Debug, Clone)]
struct Group {
    /// Folded φi of the group, radians in [0, π/2] (0 for an isotropic surface).
    phi: f64,
    /// Levels of equal θi, ascending.
    levels: Vec<Level>,
}

#[derive(Debug, Clone)]
struct Level {
    /// θi, radians.
    theta: f64,
    /// Indices into the table's incidents.
    members: Vec<usize>,
}

impl<'a> TableBrdf<'a> {
    /// The BRDF of channel `channel` of `table`. An error when the channel does not exist or
    /// the table has no incident direction.
    pub fn new(table: &'a RunTable, channel: usize) -> Result<Self> {
        let channels = table.channels().len();
        if channel >= channels {
            return Err(Error::field(
                "channel",
                channel,
                format!("a channel index below {channels}"),
            ));
        }
        if table.incidents.is_empty() {
            return Err(Error::field(
                "incident",
                "(none)",
                "at least one simulated incident direction",
            ));
        }
        let iso = table.isotropic();
        let mut groups: Vec<Group> = Vec::new();
        let mut mirrors = Vec::with_capacity(table.incidents.len());
        for (k, inc) in table.incidents.iter().enumerate() {
            let (sp, cp) = inc.incident.phi_i_deg.to_radians().sin_cos();
            mirrors.push((cp < -1e-9, sp < -1e-9));
            let phi = if iso { 0.0 } else { sp.abs().atan2(cp.abs()) };
            let theta = inc.incident.theta_i_deg.to_radians();
            let g = match groups.iter_mut().position(|g| (g.phi - phi).abs() < 1e-9) {
                Some(i) => &mut groups[i],
                None => {
                    groups.push(Group {
                        phi,
                        levels: Vec::new(),
                    });
                    groups.last_mut().expect("just pushed")
                }
            };
            match g
                .levels
                .iter_mut()
                .find(|l| (l.theta - theta).abs() < 1e-12)
            {
                Some(l) => l.members.push(k),
                None => g.levels.push(Level {
                    theta,
                    members: vec![k],
                }),
            }
        }
        for g in &mut groups {
            g.levels.sort_by(|a, b| a.theta.total_cmp(&b.theta));
        }
        groups.sort_by(|a, b| a.phi.total_cmp(&b.phi));
        let values = table
            .incidents
            .iter()
            .map(|inc| {
                pooled_bins(
                    inc,
                    table.binning,
                    channel,
                    iso && inc.incident.theta_i_deg == 0.0,
                )
            })
            .collect();
        Ok(Self {
            table,
            groups,
            values,
            mirrors,
            isotropic: iso,
        })
    }

    /// Incident direction `k`'s pooled table at `wo`, bilinear.
    fn lookup(&self, k: usize, wo: DVec3) -> f64 {
        let b = self.table.binning;
        let v = &self.values[k];
        bilinear(b, wo, |t, p| v[t * b.phi_bins + p])
    }

    /// The mean over a level's members of their table at the warped outgoing direction.
    /// For an anisotropic surface `wi` and `wo` are already folded (φi in [0, π/2]).
    fn level_value(&self, level: &Level, wi: DVec3, wo: DVec3) -> f64 {
        let phi_q = wi.y.atan2(wi.x);
        let mut sum = 0.0;
        for &k in &level.members {
            let phi_k = self.table.incidents[k].incident.phi_i_deg.to_radians();
            let (wi_r, wo_r) = if self.isotropic {
                (rotate_z(wi, phi_k - phi_q), rotate_z(wo, phi_k - phi_q))
            } else {
                // Onto the folded φi of direction k, then through k's own mirrors.
                let (mx, my) = self.mirrors[k];
                let (sp, cp) = phi_k.sin_cos();
                let d = sp.abs().atan2(cp.abs()) - phi_q;
                (
                    mirror(rotate_z(wi, d), mx, my),
                    mirror(rotate_z(wo, d), mx, my),
                )
            };
            let (st, ct) = level.theta.sin_cos();
            let wi_k = DVec3::new(st * phi_k.cos(), st * phi_k.sin(), ct);
            let h = (wi_r + wo_r).normalize_or_zero();
            let warped = 2.0 * wi_k.dot(h) * h - wi_k;
            let out = if h == DVec3::ZERO {
                wo_r
            } else if warped.z > 0.0 {
                warped
            } else {
                // Pushed below the horizon: the horizon itself, in the same azimuth.
                DVec3::new(warped.x, warped.y, 0.0).normalize_or(wo_r)
            };
            sum += self.lookup(k, out);
        }
        sum / level.members.len() as f64
    }

    /// A group's value: linear in θi between its bracketing levels.
    fn group_value(&self, g: &Group, wi: DVec3, wo: DVec3) -> f64 {
        let theta = wi.z.clamp(-1.0, 1.0).acos();
        let levels = &g.levels;
        match levels.iter().position(|l| l.theta >= theta) {
            Some(0) => self.level_value(&levels[0], wi, wo),
            None => self.level_value(&levels[levels.len() - 1], wi, wo),
            Some(j) => {
                let (a, b) = (&levels[j - 1], &levels[j]);
                let t = (theta - a.theta) / (b.theta - a.theta);
                (1.0 - t) * self.level_value(a, wi, wo) + t * self.level_value(b, wi, wo)
            }
        }
    }
}

impl Brdf for TableBrdf<'_> {
    fn eval(&self, wi: DVec3, wo: DVec3) -> f64 {
        if wi.z <= 0.0 || wo.z <= 0.0 {
            return 0.0;
        }
        let (wi, wo) = (wi.normalize(), wo.normalize());
        if self.isotropic {
            return self.group_value(&self.groups[0], wi, wo);
        }
        let (mx, my) = (wi.x < 0.0, wi.y < 0.0);
        let (wi, wo) = (mirror(wi, mx, my), mirror(wo, mx, my));
        let phi = wi.y.atan2(wi.x);
        let g = &self.groups;
        match g.iter().position(|g| g.phi >= phi) {
            Some(0) => self.group_value(&g[0], wi, wo),
            None => self.group_value(&g[g.len() - 1], wi, wo),
            Some(j) => {
                let (a, b) = (&g[j - 1], &g[j]);
                let t = (phi - a.phi) / (b.phi - a.phi);
                (1.0 - t) * self.group_value(a, wi, wo) + t * self.group_value(b, wi, wo)
            }
        }
    }
}

/// `v` with x and/or y negated.
fn mirror(v: DVec3, mx: bool, my: bool) -> DVec3 {
    DVec3::new(
        if mx { -v.x } else { v.x },
        if my { -v.y } else { v.y },
        v.z,
    )
}

/// The bins of one channel of `inc`, each θ row averaged over a window of φ columns about as
/// wide on the sphere as a θ row is tall (the whole row for the first row, or for every row
/// when `all`).
fn pooled_bins(inc: &IncidentTable, b: Binning, channel: usize, all: bool) -> Vec<f64> {
    let (nt, np) = (b.theta_bins, b.phi_bins);
    let dtheta = FRAC_PI_2 / nt as f64;
    let dphi = TAU / np as f64;
    let mut out = Vec::with_capacity(nt * np);
    for t in 0..nt {
        let row: Vec<f64> = (0..np).map(|p| inc.brdf(t * np + p, channel)).collect();
        let width = dtheta / (((t as f64 + 0.5) * dtheta).sin() * dphi);
        let half = ((width - 1.0) / 2.0).round().max(0.0) as usize;
        if all || t == 0 || 2 * half + 1 >= np {
            let mean = row.iter().sum::<f64>() / np as f64;
            out.extend(std::iter::repeat_n(mean, np));
        } else if half == 0 {
            out.extend(row);
        } else {
            let n = (2 * half + 1) as f64;
            for p in 0..np {
                let sum: f64 = (0..=2 * half).map(|d| row[(p + np - half + d) % np]).sum();
                out.push(sum / n);
            }
        }
    }
    out
}

/// `v` rotated by `angle` radians about +z.
fn rotate_z(v: DVec3, angle: f64) -> DVec3 {
    let (s, c) = angle.sin_cos();
    DVec3::new(c * v.x - s * v.y, s * v.x + c * v.y, v.z)
}

/// A table bilinear between bin centres in (θo, φo); `at(row, column)` gives a bin's value.
fn bilinear(b: Binning, wo: DVec3, at: impl Fn(usize, usize) -> f64) -> f64 {
    let theta = wo.z.clamp(-1.0, 1.0).acos();
    let phi = wo.y.atan2(wo.x).rem_euclid(TAU);
    let u = theta / FRAC_PI_2 * b.theta_bins as f64 - 0.5;
    let v = phi / TAU * b.phi_bins as f64 - 0.5;
    let (t0, ft) = if u <= 0.0 {
        (0, 0.0)
    } else if u >= (b.theta_bins - 1) as f64 {
        (b.theta_bins - 1, 0.0)
    } else {
        (u.floor() as usize, u - u.floor())
    };
    let t1 = (t0 + 1).min(b.theta_bins - 1);
    let vf = v.floor();
    let fp = v - vf;
    let n = b.phi_bins as i64;
    let p0 = (vf as i64).rem_euclid(n) as usize;
    let p1 = (p0 + 1) % b.phi_bins;
    let row = |t: usize| (1.0 - fp) * at(t, p0) + fp * at(t, p1);
    (1.0 - ft) * row(t0) + ft * row(t1)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixtures::tables::{synthetic_anisotropic, synthetic_table};
    use crate::geometry::direction_deg as direction;

    #[test]
    fn at_a_bin_centre_it_returns_the_bin() {
        // A lobe around the mirror direction of each simulated θi.
        let table = synthetic_table(0.2, &[(0.0, 0.0), (40.0, 0.0)], (18, 36));
        let f = TableBrdf::new(&table, 0).unwrap();
        let b = table.binning;
        let wi = direction(40.0, 0.0);
        for (ti, pi) in [(3, 5), (8, 18), (10, 20), (17, 35)] {
            // (Row 0 is pooled; these rows are not.)
            let wo = direction((ti as f64 + 0.5) * 5.0, (pi as f64 + 0.5) * 10.0);
            let want = table.incidents[1].brdf(ti * b.phi_bins + pi, 0);
            let got = f.eval(wi, wo);
            assert!(
                (got - want).abs() <= 1e-9 * want.max(1e-300),
                "{got} vs {want}"
            );
        }
        assert_eq!(
            f.eval(direction(40.0, 0.0), DVec3::new(1.0, 0.0, -0.1)),
            0.0
        );
    }

    #[test]
    fn between_levels_the_lobe_moves_to_the_new_mirror_direction() {
        let table = synthetic_table(0.15, &[(0.0, 0.0), (40.0, 0.0)], (45, 90));
        let f = TableBrdf::new(&table, 0).unwrap();
        // Query θi = 20° from φi = 30°: the peak should be at θo = 20°, φo = 210°.
        let wi = direction(20.0, 30.0);
        let best = (0..90)
            .map(|t| t as f64)
            .max_by(|&a, &b| {
                f.eval(wi, direction(a, 210.0))
                    .total_cmp(&f.eval(wi, direction(b, 210.0)))
            })
            .unwrap();
        assert!((best - 20.0).abs() <= 2.0, "peak at {best}°");
        // Isotropic: rotating both directions about z changes nothing.
        let (a, b) = (direction(25.0, 10.0), direction(35.0, 170.0));
        let (ra, rb) = (rotate_z(a, 1.0), rotate_z(b, 1.0));
        assert!((f.eval(a, b) - f.eval(ra, rb)).abs() < 1e-9 * f.eval(a, b));
    }

    #[test]
    fn bins_near_the_pole_are_pooled() {
        let table = synthetic_table(0.3, &[(30.0, 0.0)], (18, 36));
        let f = TableBrdf::new(&table, 0).unwrap();
        let inc = &table.incidents[0];
        let wi = direction(30.0, 0.0);
        // Inside the first row: the mean of the whole row, whatever the azimuth.
        let cap = (0..36).map(|p| inc.brdf(p, 0)).sum::<f64>() / 36.0;
        for phi in [5.0, 95.0, 185.0] {
            let v = f.eval(wi, direction(1.0, phi));
            assert!((v - cap).abs() < 1e-12 * cap, "{v} vs {cap}");
        }
        // Row 1 (θ 5°–10°, w = 5° / (sin 7.5° · 10°) ≈ 3.8): 3 columns pooled.
        let want = (0..3).map(|d| inc.brdf(36 + 17 + d, 0)).sum::<f64>() / 3.0;
        let v = f.eval(wi, direction(7.5, 185.0));
        assert!((v - want).abs() < 1e-9 * want, "{v} vs {want}");
    }

    #[test]
    fn anisotropic_tables_fold_and_interpolate_in_azimuth() {
        let table = synthetic_anisotropic(
            0.1,
            0.4,
            &[(45.0, 0.0), (45.0, 45.0), (45.0, 90.0)],
            (18, 36),
        );
        let f = TableBrdf::new(&table, 0).unwrap();
        let b = table.binning;
        // At a simulated direction and a bin centre (off row 0): that bin.
        let wi = direction(45.0, 90.0);
        let wo = direction(47.5, 265.0);
        let want = table.incidents[2].brdf(9 * b.phi_bins + 26, 0);
        assert!((f.eval(wi, wo) - want).abs() < 1e-9 * want);
        // The mirrors x → −x and y → −y leave the value unchanged.
        let (wi, wo) = (direction(45.0, 30.0), direction(30.0, 200.0));
        let m = |v: DVec3| DVec3::new(-v.x, v.y, v.z);
        assert!((f.eval(wi, wo) - f.eval(m(wi), m(wo))).abs() < 1e-9 * f.eval(wi, wo));
        // Continuous in φi: no jump between groups or quadrants along the mirror direction.
        let at = |phi: f64| f.eval(direction(45.0, phi), direction(45.0, phi + 180.0));
        let mut prev = at(0.0);
        for k in 1..=360 {
            let v = at(k as f64);
            assert!((v / prev - 1.0).abs() < 0.1, "φi {k}°: {prev} -> {v}");
            prev = v;
        }
    }

    #[test]
    fn a_missing_channel_is_an_error() {
        let table = synthetic_table(0.2, &[(0.0, 0.0)], (4, 8));
        assert!(TableBrdf::new(&table, 3).is_err());
    }
}
