//! The retro-reflection ratio: the BRDF toward the light against the BRDF in the forward
//! direction at the same elevation, the signature of rough diffuse surfaces that Oren and Nayar
//! (1994) explained (a rough Lambertian surface is brighter looking back along the light).
//!
//! For an incident direction (θi, φi) with θi > 0, the backscatter value is the table's bin
//! containing (θo = θi, φo = φi) and the forward value the bin containing
//! (θo = θi, φo = φi + 180°). A direction on a bin edge takes the mean of the bins beside it
//! (two rows when θi is a row edge, two columns when the azimuth is a column edge, as the
//! plots' slices do). The ratio's standard error is the first-order one,
//! r √((σ_b/b)² + (σ_f/f)²), the bins being separate estimates.

use crate::report::IncidentTable;
use crate::scene::Incident;
use crate::table::Binning;
use serde::Serialize;

/// One incident direction's retro-reflection.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Retroreflection {
    /// The incident direction.
    pub incident: Incident,
    /// BRDF (1/sr) toward the light: θo = θi, φo = φi.
    pub backscatter: f64,
    /// Its standard error.
    pub backscatter_stderr: f64,
    /// BRDF (1/sr) forward: θo = θi, φo = φi + 180°.
    pub forward: f64,
    /// Its standard error.
    pub forward_stderr: f64,
    /// backscatter / forward (NaN when the forward value is 0).
    pub ratio: f64,
    /// Its standard error.
    pub ratio_stderr: f64,
}

/// The bins whose mean is the table's value in the direction (θ, φ) degrees: the bin containing
/// it, or the two (or four) beside it when it lies on an edge.
pub fn bins_at(b: &Binning, theta_deg: f64, phi_deg: f64) -> Vec<usize> {
    let beside = |x: f64, n: usize, wrap: bool| -> Vec<usize> {
        let k = x.floor();
        let on_edge = (x - x.round()).abs() < 1e-9;
        let r = x.round() as i64;
        let n_i = n as i64;
        if on_edge && (wrap || (r > 0 && r < n_i)) {
            let fix = |i: i64| {
                if wrap {
                    i.rem_euclid(n_i)
                } else {
                    i.clamp(0, n_i - 1)
                }
            };
            vec![fix(r - 1) as usize, fix(r) as usize]
        } else {
            let i = k as i64;
            vec![if wrap {
                i.rem_euclid(n_i)
            } else {
                i.clamp(0, n_i - 1)
            } as usize]
        }
    };
    let rows = beside(
        theta_deg / (90.0 / b.theta_bins as f64),
        b.theta_bins,
        false,
    );
    let phi = phi_deg.rem_euclid(360.0);
    let cols = beside(phi / (360.0 / b.phi_bins as f64), b.phi_bins, true);
    let mut v = Vec::new();
    for &r in &rows {
        for &c in &cols {
            let bin = r * b.phi_bins + c;
            if !v.contains(&bin) {
                v.push(bin);
            }
        }
    }
    v
}

/// The retro-reflection of `inc` (channel `c`), or None at normal incidence (where backscatter
/// and forward are one direction).
pub fn retroreflection(inc: &IncidentTable, b: &Binning, c: usize) -> Option<Retroreflection> {
    let (t, p) = (inc.incident.theta_i_deg, inc.incident.phi_i_deg);
    if t <= 0.0 {
        return None;
    }
    let mean = |bins: Vec<usize>| {
        let n = bins.len() as f64;
        let v = bins.iter().map(|&k| inc.brdf(k, c)).sum::<f64>() / n;
        let e = bins
            .iter()
            .map(|&k| inc.stderr(k, c).powi(2))
            .sum::<f64>()
            .sqrt()
            / n;
        (v, e)
    };
    let (back, back_se) = mean(bins_at(b, t, p));
    let (fwd, fwd_se) = mean(bins_at(b, t, p + 180.0));
    let ratio = if fwd > 0.0 { back / fwd } else { f64::NAN };
    let rel = |v: f64, e: f64| if v > 0.0 { e / v } else { 0.0 };
    Some(Retroreflection {
        incident: inc.incident,
        backscatter: back,
        backscatter_stderr: back_se,
        forward: fwd,
        forward_stderr: fwd_se,
        ratio,
        ratio_stderr: ratio * rel(back, back_se).hypot(rel(fwd, fwd_se)),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn directions_on_edges_take_the_bins_beside_them() {
        let b = Binning::new(45, 90);
        // θ 44° is the edge of rows 21 and 22 (2° each); φ 0° of columns 89 and 0.
        let mut got = bins_at(&b, 44.0, 0.0);
        got.sort();
        assert_eq!(got, vec![21 * 90, 21 * 90 + 89, 22 * 90, 22 * 90 + 89]);
        // θ 45° is inside row 22.
        assert_eq!(bins_at(&b, 45.0, 0.0), vec![22 * 90 + 89, 22 * 90]);
        // Inside a bin: that bin alone.
        assert_eq!(bins_at(&b, 41.0, 181.0), vec![20 * 90 + 45]);
        // 180° is the edge of columns 44 and 45.
        assert_eq!(bins_at(&b, 41.0, 180.0), vec![20 * 90 + 44, 20 * 90 + 45]);
        // The horizon and the pole are inside the outer rows.
        assert_eq!(bins_at(&b, 90.0, 1.0), vec![44 * 90]);
        assert_eq!(bins_at(&Binning::new(9, 12), 0.0, 1.0), vec![0]);
    }

    #[test]
    fn the_ratio_and_its_error_come_from_the_two_bins() {
        let mut t = crate::fixtures::tables::synthetic_table(0.3, &[(55.0, 0.0)], (9, 12));
        let inc = &mut t.incidents[0];
        let b = t.binning;
        // θ 55° lies inside row 5 (50–60°); φ 0° and 180° are column edges.
        for k in 0..b.len() {
            inc.brdf[k] = 1.0;
            inc.stderr[k] = 0.1;
        }
        for &k in &bins_at(&b, 55.0, 0.0) {
            inc.brdf[k] = 3.0;
            inc.stderr[k] = 0.3;
        }
        let r = retroreflection(inc, &b, 0).unwrap();
        assert_eq!(r.backscatter, 3.0);
        assert!((r.backscatter_stderr - 0.3 / 2f64.sqrt()).abs() < 1e-15);
        assert_eq!(r.forward, 1.0);
        assert!((r.ratio - 3.0).abs() < 1e-15);
        // Both relative errors are 0.1/√2.
        assert!(
            (r.ratio_stderr - 3.0 * 0.1).abs() < 1e-12,
            "{}",
            r.ratio_stderr
        );
        t.incidents[0].incident.theta_i_deg = 0.0;
        assert!(retroreflection(&t.incidents[0], &b, 0).is_none());
    }
}
