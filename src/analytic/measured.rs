//! A "measured-NDF" microfacet model: D is a histogram of a facet list, Λ is Smith's integral
//! over the same facets, and the BRDF is the microfacet formula of [`super::microfacet`].
//!
//! Input: facets (unit normal nᵢ with nᵢ·z > 0, true area Aᵢ ≥ 0), e.g. the triangles of a
//! heightfield mesh; A_macro = Σ Aᵢ nᵢ,z (1 for a mesh of the unit torus). With wᵢ = Aᵢ/A_macro:
//!
//! - D, per (θm, φm) bin b: D_b = Σ_{i ∈ b} wᵢ nᵢ,z / Ω⊥_b, with Ω⊥_b = ∫_b cos θ dω =
//!   (φ1 − φ0)(sin²θ1 − sin²θ0)/2 the bin's projected solid angle. So ∫_b D cos θ dω is exactly
//!   the projected-area fraction of the facets in b, and ∫ D(m) (m·n) dm = Σ wᵢ nᵢ,z = 1
//!   exactly (up to rounding). (The other common choice, Σ wᵢ / Ω_b with Ω_b the bin's solid
//!   angle, is the same to first order in the bin size but normalises ∫ D dm instead, making
//!   ∫ D cos dm = 1 only approximately; we keep the projected normalisation exact because the
//!   BRDF's energy and Λ(n) = 0 depend on it.)
//! - Λ, exactly over the facets (Smith's integral for their distribution, a sum of deltas):
//!   1 + Λ(ω) = Σᵢ wᵢ max(0, ω·nᵢ) / cos θω = P(ω)/cos θω, evaluated by [`FacetSums`] (exact,
//!   through a cone tree), or from a cached [`LambdaTable`] of P over (θ, φ), interpolated
//!   ([`MeasuredNdf::with_lambda_table`]; accuracy documented in [`super::lambda_table`]).
//!   Λ(n) = 0 (P(n) = 1), and Λ = +∞ for a horizontal ω (G1 = 0).
//! - The BRDF ([`MeasuredBrdf`]): F(wi·h) D(h) G2(wi, wo, h)/(4 cos θi cos θo) with this D,
//!   this Λ and either G2 form.
//!
//! Note that D is the histogram (piecewise constant) while Λ is exact over the facets, so
//! Smith's integral of the histogram D differs from the exact Λ by the in-bin smoothing.
//!
//! Histogram bins ([`HistogramSpec`]): `phi_bins` uniform in φm over [0, 2π), and `theta_bins`
//! over θm ∈ [0, π/2] spaced by [`ThetaSpacing`]:
//! - [`ThetaSpacing::Uniform`] (default, 90 bins of 1°): uniform in θm. It covers the whole
//!   hemisphere with the same angular resolution everywhere, independent of α, so the tail
//!   (where rough surfaces send grazing light) is resolved as well as the peak; 1° in θm is 2°
//!   in θo at normal incidence, the width of the default table's θo bins, so the histogram blurs
//!   no more than the table it is compared with. Uniform in tan²θm (in which ln(D cos⁴θm) is
//!   linear for Beckmann) cannot reach 90° with finitely many bins and, cut off, lumps the
//!   whole tail into its last bin. The cost of uniform θm: at α ≲ 0.1 the peak spans only a few
//!   bins, and the bins at the pole hold few facets (their solid angle ∝ sin θ); raise
//!   `theta_bins` or use `EqualArea` for very smooth surfaces.
//! - [`ThetaSpacing::EqualArea`]: edges uniform in u = 1 − exp(−tan²θm/α²) with α the facets'
//!   measured α, i.e. every ring holds the same projected-area fraction for a Beckmann surface
//!   (equal facet counts, so equal relative noise). Near the peak u ≈ tan²θm/α²: this is
//!   "uniform in tan²θm", made finite. It resolves the peak of any α but its last ring spans
//!   tan θm > α√(ln N) to 90°.
//!
//! The default `phi_bins` is 1 (an isotropic histogram); anisotropic surfaces need more.
//!
//! The BRDF is piecewise constant in h, so bin averages of it need a fine rule
//! (see [`super::BinRule`]). Cost, measured on 2¹⁹ Beckmann facets on one core: building the
//! histogram and the tree 0.15 s; one exact Λ 3 µs (α = 0.05) to 40 µs (α = 1), against ~0.9 ms
//! for the plain loop; the default 1024 × 64 Λ table 0.5 s to 2 s to build, then a lookup.

use super::facet_sums::FacetSums;
use super::lambda_table::{LambdaTable, LambdaTableSpec};
use super::microfacet::{Distribution, MicrofacetBrdf};
use crate::{Error, Result};
use glam::DVec3;
use std::f64::consts::{FRAC_PI_2, TAU};

/// The microfacet BRDF with a measured NDF.
pub type MeasuredBrdf = MicrofacetBrdf<MeasuredNdf>;

/// How the θm bins of the histogram are spaced (see the module notes).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ThetaSpacing {
    /// Uniform in θm over [0, π/2].
    Uniform,
    /// Equal projected-area fraction per ring for a Beckmann surface of the facets' measured α.
    EqualArea,
}

/// Histogram resolution.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct HistogramSpec {
    /// Rings in θm over [0, π/2] (≥ 1; [`MeasuredNdf::new`] rejects 0).
    pub theta_bins: usize,
    /// Sectors uniform in φm over [0, 2π) (≥ 1; 1 is an isotropic histogram).
    pub phi_bins: usize,
    /// How the θm ring edges are placed.
    pub spacing: ThetaSpacing,
}

impl Default for HistogramSpec {
    /// 90 uniform θm bins (1°), 1 φm bin.
    fn default() -> Self {
        Self::isotropic(90)
    }
}

impl HistogramSpec {
    /// `theta_bins` uniform θm bins, one φm bin.
    pub fn isotropic(theta_bins: usize) -> Self {
        Self::anisotropic(theta_bins, 1)
    }

    /// `theta_bins` uniform θm bins × `phi_bins` φm bins.
    pub fn anisotropic(theta_bins: usize, phi_bins: usize) -> Self {
        Self {
            theta_bins,
            phi_bins,
            spacing: ThetaSpacing::Uniform,
        }
    }

    /// The same resolution with another θm spacing.
    pub fn with_spacing(self, spacing: ThetaSpacing) -> Self {
        Self { spacing, ..self }
    }
}

/// A histogram NDF with the facets' exact Smith Λ.
#[derive(Debug, Clone)]
pub struct MeasuredNdf {
    spec: HistogramSpec,
    /// θm edges, theta_bins + 1 of them, from 0 to π/2.
    theta_edges: Vec<f64>,
    /// D per bin, index θ row × phi_bins + φ column.
    density: Vec<f64>,
    sums: FacetSums,
    table: Option<LambdaTable>,
    alpha_x: f64,
    alpha_y: f64,
    zero_area: usize,
}

fn invalid(field: String, value: String, expected: &str) -> Error {
    Error::InvalidField {
        field,
        value,
        expected: expected.to_string(),
    }
}

impl MeasuredNdf {
    /// Builds the histogram and the exact Λ from `(unit normal, true area)` pairs. Facets of
    /// zero area are skipped (and counted, [`Self::zero_area_facets`]). Errors name the facet:
    /// a non-finite or negative area, a normal that is not unit (|‖n‖ − 1| > 1e-6) or does not
    /// point up (n_z ≤ 0), no facet of positive area, or an empty histogram axis.
    pub fn new(facets: &[(DVec3, f64)], spec: HistogramSpec) -> Result<Self> {
        if spec.theta_bins == 0 || spec.phi_bins == 0 {
            return Err(invalid(
                "histogram".into(),
                format!("{} × {} bins", spec.theta_bins, spec.phi_bins),
                "at least one θm bin and one φm bin",
            ));
        }
        let mut kept = Vec::with_capacity(facets.len());
        let mut zero_area = 0;
        let mut a_macro = 0.0;
        for (i, &(n, a)) in facets.iter().enumerate() {
            if !a.is_finite() || a < 0.0 {
                return Err(invalid(
                    format!("facets[{i}].area"),
                    format!("{a}"),
                    "a finite area ≥ 0",
                ));
            }
            if a == 0.0 {
                zero_area += 1;
                continue;
            }
            if !n.is_finite() || (n.length() - 1.0).abs() > 1e-6 {
                return Err(invalid(
                    format!("facets[{i}].normal"),
                    format!("{n}"),
                    "a finite unit vector",
                ));
            }
            if n.z <= 0.0 {
                return Err(invalid(
                    format!("facets[{i}].normal"),
                    format!("{n}"),
                    "a normal pointing up (n_z > 0), as every facet of a heightfield has",
                ));
            }
            a_macro += a * n.z;
            kept.push((n, a));
        }
        if kept.is_empty() {
            return Err(invalid(
                "facets".into(),
                format!("{} facets, {zero_area} of zero area", facets.len()),
                "at least one facet of positive area",
            ));
        }
        for f in &mut kept {
            f.1 /= a_macro;
        }
        // Measured α: αx² = 2⟨p²⟩, αy² = 2⟨q²⟩ over projected area, slopes p = −nx/nz, q = −ny/nz.
        let (mut sx, mut sy) = (0.0, 0.0);
        for &(n, w) in &kept {
            let pa = w * n.z;
            sx += pa * (n.x / n.z).powi(2);
            sy += pa * (n.y / n.z).powi(2);
        }
        let (alpha_x, alpha_y) = ((2.0 * sx).sqrt(), (2.0 * sy).sqrt());
        let alpha = (sx + sy).sqrt();
        let theta_edges = theta_edges(spec, alpha);
        let mut ndf = Self {
            spec,
            theta_edges,
            density: vec![0.0; spec.theta_bins * spec.phi_bins],
            sums: FacetSums::new(Vec::new()),
            table: None,
            alpha_x,
            alpha_y,
            zero_area,
        };
        for &(n, w) in &kept {
            let b = ndf.bin_of(n);
            ndf.density[b] += w * n.z;
        }
        for b in 0..ndf.density.len() {
            ndf.density[b] /= ndf.bin_projected_solid_angle(b);
        }
        ndf.sums = FacetSums::new(kept);
        Ok(ndf)
    }

    /// The same model with Λ read from a table of P = cos θ (1 + Λ) built from the exact sums
    /// (see [`LambdaTable`] for its accuracy). Costs `theta_samples × phi_samples` exact sums.
    pub fn with_lambda_table(self, spec: LambdaTableSpec) -> Self {
        let table = LambdaTable::build(|w| self.sums.projected_area(w), spec);
        Self {
            table: Some(table),
            ..self
        }
    }

    /// The same model with Λ from the exact sums (no table).
    pub fn without_lambda_table(self) -> Self {
        Self {
            table: None,
            ..self
        }
    }

    /// The cached Λ table, or `None` when Λ is evaluated by the exact facet sums.
    pub fn lambda_table(&self) -> Option<&LambdaTable> {
        self.table.as_ref()
    }

    /// The histogram resolution the model was built with.
    pub fn spec(&self) -> HistogramSpec {
        self.spec
    }

    /// θm bin edges (theta_bins + 1, from 0 to π/2).
    pub fn theta_edges(&self) -> &[f64] {
        &self.theta_edges
    }

    /// The histogram bin of an upward unit normal: θ row × phi_bins + φ column.
    pub fn bin_of(&self, m: DVec3) -> usize {
        let theta = (m.x * m.x + m.y * m.y).sqrt().atan2(m.z);
        let ti = self.theta_edges[1..self.spec.theta_bins].partition_point(|&e| e <= theta);
        let pb = self.spec.phi_bins;
        let pi = if pb == 1 {
            0
        } else {
            let mut phi = m.y.atan2(m.x);
            if phi < 0.0 {
                phi += TAU;
            }
            ((phi / TAU * pb as f64) as usize).min(pb - 1)
        };
        ti * pb + pi
    }

    /// Ω⊥ of histogram bin `bin`: (φ1 − φ0)(sin²θ1 − sin²θ0)/2.
    pub fn bin_projected_solid_angle(&self, bin: usize) -> f64 {
        let ti = bin / self.spec.phi_bins;
        let (t0, t1) = (self.theta_edges[ti], self.theta_edges[ti + 1]);
        TAU / self.spec.phi_bins as f64 * (t1.sin().powi(2) - t0.sin().powi(2)) / 2.0
    }

    /// D of histogram bin `bin` (1/sr).
    pub fn bin_density(&self, bin: usize) -> f64 {
        self.density[bin]
    }

    /// The facets' measured (αx, αy): √2 × RMS slope along x and y, over projected area.
    pub fn alpha_measured(&self) -> (f64, f64) {
        (self.alpha_x, self.alpha_y)
    }

    /// Facets used (positive area).
    pub fn facet_count(&self) -> usize {
        self.sums.len()
    }

    /// Facets skipped for zero area.
    pub fn zero_area_facets(&self) -> usize {
        self.zero_area
    }

    /// P(ω) = Σ wᵢ max(0, ω·nᵢ), exact (|cos θ| is used for ω below the horizon).
    pub fn projected_area(&self, w: DVec3) -> f64 {
        self.sums.projected_area(DVec3::new(w.x, w.y, w.z.abs()))
    }

    /// Λ(ω) = P(ω)/|cos θω| − 1 from the exact sums, clamped at 0 (a facet set that is not a
    /// closed heightfield can have Σ wᵢ nᵢ tilted, giving slightly negative values); +∞ for a
    /// horizontal ω.
    pub fn lambda_exact(&self, w: DVec3) -> f64 {
        let z = w.z.abs();
        if z == 0.0 {
            return f64::INFINITY;
        }
        (self.projected_area(w) / z - 1.0).max(0.0)
    }

    /// D(m) of the histogram bin holding m; 0 for m·n ≤ 0.
    pub fn d(&self, m: DVec3) -> f64 {
        if m.z <= 0.0 {
            return 0.0;
        }
        self.density[self.bin_of(m)]
    }

    /// Λ(ω): from the table when one was built, else exact.
    pub fn lambda(&self, w: DVec3) -> f64 {
        match &self.table {
            Some(t) => t.lambda(w),
            None => self.lambda_exact(w),
        }
    }
}

impl Distribution for MeasuredNdf {
    fn d(&self, m: DVec3) -> f64 {
        MeasuredNdf::d(self, m)
    }
    fn lambda(&self, w: DVec3) -> f64 {
        MeasuredNdf::lambda(self, w)
    }
}

/// θm edges for `spec` (measured α used by `EqualArea`; with α = 0 it falls back to uniform).
fn theta_edges(spec: HistogramSpec, alpha: f64) -> Vec<f64> {
    let n = spec.theta_bins;
    let mut e: Vec<f64> = (0..=n)
        .map(|k| match spec.spacing {
            ThetaSpacing::EqualArea if alpha > 0.0 => {
                let u = k as f64 / n as f64;
                (alpha * (-(-u).ln_1p()).sqrt()).atan()
            }
            _ => FRAC_PI_2 * k as f64 / n as f64,
        })
        .collect();
    e[0] = 0.0;
    e[n] = FRAC_PI_2;
    e
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analytic::direction;
    use crate::analytic::ndf::Ndf;
    use crate::analytic::test_support::integrate_sphere;
    use std::f64::consts::PI;

    /// 2⌊n/2⌋ facets whose projected-area-weighted normals follow Beckmann (αx, αy): slopes
    /// (p, q) = r (αx cos ψ, αy sin ψ), r = √(−ln(1 − u)), from the R2 low-discrepancy sequence,
    /// each facet of projected area 1/n (true area √(1 + p² + q²)/n), so A_macro = 1. Every slope
    /// comes with its opposite, so Σ A n_xy = 0 as for a closed periodic heightfield.
    pub(crate) fn beckmann_facets(n: usize, ax: f64, ay: f64) -> Vec<(DVec3, f64)> {
        let g = 1.324_717_957_244_746f64;
        let half = n / 2;
        (0..half)
            .flat_map(|i| {
                let u = (0.5 + i as f64 / g).fract();
                let v = (0.5 + i as f64 / (g * g)).fract();
                let r = (-(-u).ln_1p()).sqrt();
                let (p, q) = (ax * r * (TAU * v).cos(), ay * r * (TAU * v).sin());
                let s = (1.0 + p * p + q * q).sqrt();
                let a = s / (2 * half) as f64;
                [
                    (DVec3::new(-p, -q, 1.0) / s, a),
                    (DVec3::new(p, q, 1.0) / s, a),
                ]
            })
            .collect()
    }

    fn specs() -> Vec<HistogramSpec> {
        vec![
            HistogramSpec::default(),
            HistogramSpec::anisotropic(40, 16),
            HistogramSpec::isotropic(60).with_spacing(ThetaSpacing::EqualArea),
            HistogramSpec::anisotropic(30, 24).with_spacing(ThetaSpacing::EqualArea),
        ]
    }

    #[test]
    fn measured_ndf_integrates_to_one_over_projected_area() {
        // D is piecewise constant, so a quadrature with breakpoints at every bin edge is exact
        // up to rounding; tolerance 1e-11.
        for (ax, ay) in [(0.3, 0.3), (0.1, 0.5)] {
            let facets = beckmann_facets(20000, ax, ay);
            for spec in specs() {
                let d = MeasuredNdf::new(&facets, spec).unwrap();
                let sum: f64 = (0..spec.theta_bins * spec.phi_bins)
                    .map(|b| d.bin_density(b) * d.bin_projected_solid_angle(b))
                    .sum();
                assert!((sum - 1.0).abs() < 1e-12, "{spec:?}: Σ D Ω⊥ = {sum}");
                let dphi = TAU / spec.phi_bins as f64;
                let i = integrate_sphere(
                    |m| d.d(m) * m.z,
                    d.theta_edges(),
                    |_| (0..=spec.phi_bins).map(|k| k as f64 * dphi - PI).collect(),
                    PI,
                    1e-13,
                );
                assert!((i - 1.0).abs() < 1e-11, "{spec:?}: ∫ D cos = {i}");
            }
        }
    }

    #[test]
    fn measured_ndf_of_beckmann_facets_matches_beckmann_bin_by_bin() {
        // Isotropic Beckmann: the projected-area fraction with θm < θ is 1 − exp(−tan²θ/α²), so
        // the exact bin value is the difference over Ω⊥. Low-discrepancy facets are far less
        // noisy than random ones; we hold each bin holding ≥ 500 facets to 2/√count.
        let alpha = 0.3;
        let n = 1 << 17;
        let facets = beckmann_facets(n, alpha, alpha);
        for spec in [
            HistogramSpec::default(),
            HistogramSpec::isotropic(45).with_spacing(ThetaSpacing::EqualArea),
        ] {
            let d = MeasuredNdf::new(&facets, spec).unwrap();
            let cdf = |t: f64| -(-(t.tan().powi(2)) / (alpha * alpha)).exp_m1();
            for b in 0..spec.theta_bins {
                let (t0, t1) = (d.theta_edges()[b], d.theta_edges()[b + 1]);
                let frac = cdf(t1.min(FRAC_PI_2 - 1e-12)) - cdf(t0);
                let count = frac * n as f64;
                if count < 500.0 {
                    continue;
                }
                let want = frac / d.bin_projected_solid_angle(b);
                let got = d.bin_density(b);
                assert!(
                    (got / want - 1.0).abs() < 2.0 / count.sqrt(),
                    "{spec:?} bin {b}: {got} vs {want} ({count} facets)"
                );
            }
            let (mx, my) = d.alpha_measured();
            assert!((mx / alpha - 1.0).abs() < 1e-2 && (my / alpha - 1.0).abs() < 1e-2);
        }
        // EqualArea rings hold equal shares of the facets.
        let d = MeasuredNdf::new(
            &facets,
            HistogramSpec::isotropic(45).with_spacing(ThetaSpacing::EqualArea),
        )
        .unwrap();
        for b in 0..45 {
            let share = d.bin_density(b) * d.bin_projected_solid_angle(b);
            assert!((share * 45.0 - 1.0).abs() < 0.05, "ring {b}: {share}");
        }
    }

    #[test]
    fn measured_lambda_is_zero_at_normal_incidence_and_g1_vanishes_at_90_deg() {
        let facets = beckmann_facets(30000, 0.1, 0.5);
        let d = MeasuredNdf::new(&facets, HistogramSpec::anisotropic(30, 8)).unwrap();
        let t = d.clone().with_lambda_table(LambdaTableSpec::default());
        for m in [&d, &t] {
            assert!(m.lambda(DVec3::Z) < 1e-12, "{}", m.lambda(DVec3::Z));
            for phi in [0.0, 1.0, 2.0] {
                let w = DVec3::new(f64::cos(phi), f64::sin(phi), 0.0);
                assert_eq!(m.lambda(w), f64::INFINITY);
                assert_eq!(m.g1(w, (w + DVec3::Z).normalize()), 0.0);
                let mut last = 0.0;
                for i in 1..=8999 {
                    let l = m.lambda(direction((i as f64 * 0.01).to_radians(), phi));
                    // Monotone up to rounding (near θ = 0, Λ is 0 ± a few ulps, clamped).
                    assert!(
                        l.is_finite() && l >= last - 1e-12,
                        "θ={}: Λ={l}",
                        i as f64 * 0.01
                    );
                    last = l;
                }
            }
        }
    }

    #[test]
    fn exact_measured_lambda_of_beckmann_facets_matches_beckmann_lambda() {
        // 2^17 low-discrepancy facets: 1 + Λ agrees with the closed form to 2e-3 relative
        // everywhere up to 89°.
        for (ax, ay) in [(0.3, 0.3), (0.1, 0.5), (1.0, 1.0)] {
            let d = MeasuredNdf::new(&beckmann_facets(1 << 17, ax, ay), HistogramSpec::default())
                .unwrap();
            let b = Ndf::beckmann_aniso(ax, ay);
            for t in [10.0f64, 30.0, 60.0, 80.0, 89.0] {
                for phi in [0.0, 0.8, FRAC_PI_2] {
                    let w = direction(t.to_radians(), phi);
                    let (got, want) = (1.0 + d.lambda_exact(w), 1.0 + b.lambda(w));
                    assert!(
                        (got / want - 1.0).abs() < 2e-3,
                        "α=({ax},{ay}) θ={t} φ={phi}: {got} vs {want}"
                    );
                }
            }
        }
    }

    #[test]
    fn lambda_table_of_measured_facets_is_within_its_stated_accuracy() {
        // Measured: 9.6e-6 (isotropic), 2.4e-3 (anisotropic, φ-limited near the horizon).
        for ((ax, ay), tol) in [((0.3, 0.3), 2e-5), ((0.1, 0.5), 4e-3)] {
            let d = MeasuredNdf::new(&beckmann_facets(1 << 15, ax, ay), HistogramSpec::default())
                .unwrap()
                .with_lambda_table(LambdaTableSpec::default());
            let mut worst: f64 = 0.0;
            for i in 0..3000 {
                let th = (89.99f64).to_radians() * ((i as f64 * 0.618_033_988_749_895).fract());
                let w = direction(th, i as f64 * 2.399_963_229_728_653);
                let (a, b) = (1.0 + d.lambda(w), 1.0 + d.lambda_exact(w));
                worst = worst.max((a - b).abs() / b);
            }
            assert!(
                worst < tol,
                "α=({ax},{ay}): worst relative error of 1 + Λ = {worst:e}"
            );
        }
    }

    #[test]
    fn bad_facets_are_rejected_with_the_facet_named_and_zero_area_ones_counted() {
        let ok = (DVec3::Z, 1.0);
        let spec = HistogramSpec::default();
        let err = |f: &[(DVec3, f64)]| MeasuredNdf::new(f, spec).unwrap_err().to_string();
        assert!(err(&[]).contains("facets"));
        assert!(err(&[ok, (DVec3::Z, -1.0)]).contains("facets[1].area"));
        assert!(err(&[ok, (DVec3::Z, f64::NAN)]).contains("facets[1].area"));
        assert!(err(&[(DVec3::new(0.0, 0.0, 2.0), 1.0)]).contains("facets[0].normal"));
        assert!(err(&[ok, ok, (DVec3::new(0.6, 0.0, -0.8), 1.0)]).contains("facets[2].normal"));
        assert!(err(&[(DVec3::Z, 0.0)]).contains("zero area"));
        let bad_spec = HistogramSpec::anisotropic(0, 3);
        assert!(MeasuredNdf::new(&[ok], bad_spec).is_err());
        let d = MeasuredNdf::new(&[ok, (DVec3::splat(f64::NAN), 0.0), ok], spec).unwrap();
        assert_eq!((d.facet_count(), d.zero_area_facets()), (2, 1));
        // A flat facet set: all of D in the pole bin, Λ = 0 except at the horizon.
        assert!((d.d(DVec3::Z) - 1.0 / d.bin_projected_solid_angle(0)).abs() < 1e-9);
        assert!(d.lambda(direction(1.5, 0.0)) < 1e-12);
    }
}
