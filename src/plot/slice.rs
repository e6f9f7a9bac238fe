//! Slices of a table through the macro normal, and analytic curves sampled on the same slices.
//!
//! A slice is a vertical plane through +z, described by the azimuth of its positive half
//! (`phi_pos_deg`) and of its negative half (`phi_neg_deg`, normally opposite). A point at signed
//! angle θ > 0 is the direction (θ, phi_pos); at θ < 0 it is (|θ|, phi_neg). The plane of
//! incidence has its positive (mirror) half at φi + 180° and its negative (incident) half at φi;
//! the cross plane has φi + 90° and φi − 90°.
//!
//! Table values are taken from the φ column containing the azimuth, one point per θ row at the
//! row's centre. An azimuth that falls on a column edge (within 1e-9 of a column), as φi = 0°
//! does with any column count, takes the mean of the two columns beside it, so the slice stays
//! symmetric; its standard error is then √(s₁² + s₂²)/2 and its ray count the sum.

use super::Brdf;
use crate::geometry::Incident;
use crate::report::IncidentTable;
use crate::table::Binning;

/// One table bin on a slice.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlicePoint {
    /// Signed θo of the row centre, degrees (> 0 on the positive half).
    pub theta_deg: f64,
    /// BRDF, 1/sr.
    pub brdf: f64,
    /// Its standard error, 1/sr.
    pub stderr: f64,
    /// Paths that left through the bin(s).
    pub rays: u64,
}

/// The table along one vertical plane, points ordered by signed θo from −90° to 90°.
#[derive(Debug, Clone, PartialEq)]
pub struct Slice {
    /// Azimuth of the positive half, degrees in [0, 360).
    pub phi_pos_deg: f64,
    /// Azimuth of the negative half, degrees in [0, 360).
    pub phi_neg_deg: f64,
    /// One point per θo row of the table on each half, ordered by signed θo.
    pub points: Vec<SlicePoint>,
}

/// A named curve over signed θo (degrees) with BRDF values (1/sr), e.g. a fitted model.
#[derive(Debug, Clone, PartialEq)]
pub struct Curve {
    /// The legend label (the model's name).
    pub name: String,
    /// Why the model is degenerate, if it is ([`super::NamedBrdf::flag`]): drawn dashed, with
    /// the reason in the legend.
    pub flag: Option<String>,
    /// (signed θo in degrees, BRDF in 1/sr), ordered by angle.
    pub values: Vec<(f64, f64)>,
}

impl Slice {
    /// The point of largest BRDF (the first of equal ones), if any.
    pub fn peak(&self) -> Option<SlicePoint> {
        self.points
            .iter()
            .copied()
            .reduce(|a, b| if b.brdf > a.brdf { b } else { a })
    }

    /// Full width at half maximum of the peak, degrees: the distance between the two places,
    /// linearly interpolated between points, where the slice first falls below half the peak
    /// value on either side of it (a side that never falls counts to its last point).
    pub fn width_at_half_max(&self) -> Option<f64> {
        let p = &self.points;
        let (k, peak) = p
            .iter()
            .enumerate()
            .reduce(|a, b| if b.1.brdf > a.1.brdf { b } else { a })?;
        let half = peak.brdf / 2.0;
        if half <= 0.0 {
            return None;
        }
        let cross = |i: usize, j: usize| {
            let (a, b) = (p[i], p[j]);
            let t = (a.brdf - half) / (a.brdf - b.brdf);
            a.theta_deg + t * (b.theta_deg - a.theta_deg)
        };
        let right = (k + 1..p.len())
            .find(|&j| p[j].brdf < half)
            .map_or(p[p.len() - 1].theta_deg, |j| cross(j - 1, j));
        let left = (0..k)
            .rev()
            .find(|&j| p[j].brdf < half)
            .map_or(p[0].theta_deg, |j| cross(j + 1, j));
        Some(right - left)
    }
}

/// The slice of `table` (binned by `binning`) with halves at azimuths `phi_pos_deg` and
/// `phi_neg_deg`, channel `channel`.
pub fn slice(
    table: &IncidentTable,
    binning: Binning,
    channel: usize,
    phi_pos_deg: f64,
    phi_neg_deg: f64,
) -> Slice {
    let dtheta = 90.0 / binning.theta_bins as f64;
    let pos = columns(binning, phi_pos_deg);
    let neg = columns(binning, phi_neg_deg);
    let point = |ti: usize, cols: &[usize], sign: f64| {
        let mut p = SlicePoint {
            theta_deg: sign * (ti as f64 + 0.5) * dtheta,
            brdf: 0.0,
            stderr: 0.0,
            rays: 0,
        };
        let n = cols.len() as f64;
        let mut var = 0.0;
        for &c in cols {
            let bin = ti * binning.phi_bins + c;
            p.brdf += table.brdf(bin, channel) / n;
            var += table.stderr(bin, channel).powi(2);
            p.rays += table.rays[bin];
        }
        p.stderr = var.sqrt() / n;
        p
    };
    let mut points: Vec<SlicePoint> = (0..binning.theta_bins)
        .rev()
        .map(|ti| point(ti, &neg, -1.0))
        .collect();
    points.extend((0..binning.theta_bins).map(|ti| point(ti, &pos, 1.0)));
    Slice {
        phi_pos_deg: wrap_deg(phi_pos_deg),
        phi_neg_deg: wrap_deg(phi_neg_deg),
        points,
    }
}

/// The plane of incidence: mirror half at φi + 180°, incident half at φi.
pub fn in_plane(table: &IncidentTable, binning: Binning, channel: usize) -> Slice {
    let phi = table.incident.phi_i_deg;
    slice(table, binning, channel, phi + 180.0, phi)
}

/// The cross plane: positive half at φi + 90°, negative half at φi − 90°.
pub fn cross_plane(table: &IncidentTable, binning: Binning, channel: usize) -> Slice {
    let phi = table.incident.phi_i_deg;
    slice(table, binning, channel, phi + 90.0, phi - 90.0)
}

/// `brdf` sampled along the slice with halves at `phi_pos_deg` / `phi_neg_deg`, for light from
/// `incident`, every `step_deg` degrees of signed θo strictly inside (−90°, 90°).
pub fn model_curve(
    name: &str,
    brdf: &dyn Brdf,
    incident: Incident,
    phi_pos_deg: f64,
    phi_neg_deg: f64,
    step_deg: f64,
) -> Curve {
    let wi = direction(incident.theta_i_deg, incident.phi_i_deg);
    let n = (90.0 / step_deg).ceil() as i64 - 1;
    let values = (-n..=n)
        .map(|k| {
            let t = k as f64 * step_deg;
            let phi = if t >= 0.0 { phi_pos_deg } else { phi_neg_deg };
            (t, brdf.eval(wi, direction(t.abs(), phi)))
        })
        .collect();
    Curve {
        name: name.to_string(),
        flag: None,
        values,
    }
}

pub use crate::geometry::direction_deg as direction;

/// `deg` wrapped into [0, 360).
pub(crate) fn wrap_deg(deg: f64) -> f64 {
    let w = deg.rem_euclid(360.0);
    if w >= 360.0 { 0.0 } else { w }
}

/// The φ column(s) holding azimuth `phi_deg`: one, or the two beside an edge.
fn columns(binning: Binning, phi_deg: f64) -> Vec<usize> {
    let n = binning.phi_bins;
    let x = wrap_deg(phi_deg) / 360.0 * n as f64;
    let r = x.round();
    if (x - r).abs() < 1e-9 && n > 1 {
        let hi = (r as usize) % n;
        vec![(hi + n - 1) % n, hi]
    } else {
        vec![(x.floor() as usize).min(n - 1)]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::table::Counters;

    /// A table whose BRDF in bin (ti, pi) is 1000·ti + pi, stderr 1, one ray per bin.
    fn numbered(b: Binning, phi_i: f64) -> IncidentTable {
        let n = b.len();
        IncidentTable {
            incident: Incident {
                theta_i_deg: 30.0,
                phi_i_deg: phi_i,
            },
            counters: Counters::default(),
            albedo: vec![0.0],
            albedo_stderr: vec![0.0],
            albedo_stderr_ray: vec![0.0],
            albedo_by_bounce: vec![0.0],
            brdf: (0..n)
                .map(|i| (1000 * (i / b.phi_bins) + i % b.phi_bins) as f64)
                .collect(),
            stderr_ray: vec![1.0; n],
            stderr: vec![1.0; n],
            rays: vec![1; n],
            segments: 0,
            edge_skips: 0,
        }
    }

    #[test]
    fn an_azimuth_inside_a_column_takes_that_column() {
        let b = Binning::new(3, 8);
        let s = in_plane(&numbered(b, 10.0), b, 0);
        let thetas: Vec<f64> = s.points.iter().map(|p| p.theta_deg).collect();
        assert_eq!(thetas, [-75.0, -45.0, -15.0, 15.0, 45.0, 75.0]);
        // φ = 10° is column 0; 190° is column 4.
        let v: Vec<f64> = s.points.iter().map(|p| p.brdf).collect();
        assert_eq!(v, [2000.0, 1000.0, 0.0, 4.0, 1004.0, 2004.0]);
        assert_eq!(s.points[0].stderr, 1.0);
        assert_eq!((s.phi_pos_deg, s.phi_neg_deg), (190.0, 10.0));
    }

    #[test]
    fn an_azimuth_on_an_edge_averages_the_two_columns() {
        let b = Binning::new(2, 8);
        let s = in_plane(&numbered(b, 0.0), b, 0);
        // φ = 0° lies between columns 7 and 0; 180° between 3 and 4.
        assert_eq!(s.points[1].brdf, 3.5);
        assert_eq!(s.points[2].brdf, 3.5);
        assert_eq!(s.points[2].rays, 2);
        assert!((s.points[2].stderr - 2f64.sqrt() / 2.0).abs() < 1e-15);
        let c = cross_plane(&numbered(b, 0.0), b, 0);
        assert_eq!(c.phi_neg_deg, 270.0);
        assert_eq!(c.points[2].brdf, 1.5); // 90° between columns 1 and 2
    }

    #[test]
    fn peak_and_half_max_width() {
        let pts = [0.0, 1.0, 4.0, 10.0, 6.0, 2.0, 0.0];
        let s = Slice {
            phi_pos_deg: 180.0,
            phi_neg_deg: 0.0,
            points: pts
                .iter()
                .enumerate()
                .map(|(i, &v)| SlicePoint {
                    theta_deg: i as f64 * 10.0,
                    brdf: v,
                    stderr: 0.0,
                    rays: 0,
                })
                .collect(),
        };
        assert_eq!(s.peak().unwrap().theta_deg, 30.0);
        // Left crossing of 5 between 20° (4) and 30° (10): 21.67°; right between 40° (6) and
        // 50° (2): 42.5°.
        let w = s.width_at_half_max().unwrap();
        assert!((w - (42.5 - (20.0 + 10.0 / 6.0))).abs() < 1e-12, "{w}");
    }

    #[test]
    fn model_curves_sample_both_halves() {
        let inc = Incident {
            theta_i_deg: 30.0,
            phi_i_deg: 0.0,
        };
        // A "BRDF" that returns the outgoing direction's x component.
        let f = |_wi: glam::DVec3, wo: glam::DVec3| wo.x;
        let c = model_curve("x", &f, inc, 180.0, 0.0, 30.0);
        let t: Vec<f64> = c.values.iter().map(|v| v.0).collect();
        assert_eq!(t, [-60.0, -30.0, 0.0, 30.0, 60.0]);
        assert!((c.values[0].1 - 60f64.to_radians().sin()).abs() < 1e-12);
        assert!((c.values[4].1 + 60f64.to_radians().sin()).abs() < 1e-12);
    }
}
