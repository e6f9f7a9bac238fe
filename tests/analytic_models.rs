//! Properties every reference model must have, across the whole analytic module: reciprocity,
//! nothing below the horizon, bin averages that add up to the albedo, a measured-NDF model that
//! reproduces the closed form it was sampled from, and independence from the simulator.

// Wrapped in a module so that `cargo test analytic` selects these tests by name.
mod analytic {
    use glam::DVec3;

    /// Seed of the random (wi, wo) pairs of the reciprocity test.
    const RECIPROCITY_SEED: u64 = 20_250_601;
    use microsurf::analytic::quadrature::integrate;
    use microsurf::analytic::{
        BinRule, BlinnPhong, Brdf, G2Form, HistogramSpec, LambdaTableSpec, Lambert, MeasuredNdf,
        MicrofacetBrdf, Ndf, Phong, bin_averages, bin_averages_with, direction,
    };
    use microsurf::scene::Fresnel;
    use microsurf::table::Binning;
    use rand::{RngExt, SeedableRng};
    use rand_pcg::Pcg64Mcg;
    use std::f64::consts::{FRAC_PI_2, PI, TAU};

    /// Facets whose projected-area-weighted normals follow Beckmann (αx, αy), from a
    /// low-discrepancy sequence, in ± pairs so that Σ A n_xy = 0; A_macro = 1.
    fn beckmann_facets(n: usize, ax: f64, ay: f64) -> Vec<(DVec3, f64)> {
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

    /// Every model under test, with the half-vector spread at which its lobe has weight.
    fn models() -> Vec<(String, Box<dyn Brdf>, f64)> {
        let mut v: Vec<(String, Box<dyn Brdf>, f64)> = vec![
            ("lambert".into(), Box::new(Lambert::new(0.7)), 1.0),
            (
                "phong raw".into(),
                Box::new(Phong::raw(0.1, 0.8, 30.0)),
                0.3,
            ),
            (
                "phong normalized".into(),
                Box::new(Phong::normalized(0.2, 0.8, 200.0)),
                0.1,
            ),
            (
                "blinn exact".into(),
                Box::new(BlinnPhong::exact(0.1, 0.9, 50.0)),
                0.2,
            ),
            (
                "blinn approximate".into(),
                Box::new(BlinnPhong::approximate(0.0, 1.0, 500.0)),
                0.06,
            ),
        ];
        let schlick = Fresnel::Schlick {
            f0: vec![0.04, 0.9],
        };
        let gold = Fresnel::Conductor {
            preset: Some("gold".into()),
            eta: vec![0.143119, 0.374957, 1.44248],
            k: vec![3.98316, 2.38572, 1.60322],
        };
        let ndfs = [
            Ndf::beckmann(0.05),
            Ndf::beckmann(0.5),
            Ndf::ggx(0.2),
            Ndf::ggx(1.5),
            Ndf::beckmann_aniso(0.1, 0.5),
            Ndf::ggx_aniso(0.4, 0.1),
        ];
        for d in ndfs {
            let spread = d.alpha_x.max(d.alpha_y).min(1.0);
            for g2 in [G2Form::Separable, G2Form::HeightCorrelated] {
                let m = MicrofacetBrdf::new(d, g2);
                v.push((format!("{d:?} {g2:?}"), Box::new(m.clone()), spread));
                v.push((
                    format!("{d:?} {g2:?} schlick"),
                    Box::new(m.clone().with_fresnel(&schlick, 0)),
                    spread,
                ));
                v.push((
                    format!("{d:?} {g2:?} gold b"),
                    Box::new(m.with_fresnel(&gold, 2)),
                    spread,
                ));
            }
        }
        for (ax, ay) in [(0.3, 0.3), (0.1, 0.5)] {
            let spec = HistogramSpec::anisotropic(90, if ax == ay { 1 } else { 36 });
            let nd = MeasuredNdf::new(&beckmann_facets(1 << 14, ax, ay), spec).unwrap();
            let tab = nd.clone().with_lambda_table(LambdaTableSpec::default());
            for g2 in [G2Form::Separable, G2Form::HeightCorrelated] {
                v.push((
                    format!("measured ({ax},{ay}) {g2:?} exact Λ"),
                    Box::new(MicrofacetBrdf::new(nd.clone(), g2).with_fresnel(&gold, 0)),
                    ay,
                ));
                v.push((
                    format!("measured ({ax},{ay}) {g2:?} tabulated Λ"),
                    Box::new(MicrofacetBrdf::new(tab.clone(), g2)),
                    ay,
                ));
            }
        }
        v
    }

    #[test]
    fn every_model_is_reciprocal_and_zero_below_the_horizon() {
        // Pairs (wi, wo) built around the lobe: wi uniform on the hemisphere, h tilted from n by up
        // to 2 × spread, wo the mirror of wi about h. f(wi, wo) and f(wo, wi) differ only by the
        // rounding of a few sums: tolerance 1e-12 relative.
        let mut rng = Pcg64Mcg::seed_from_u64(RECIPROCITY_SEED);
        for (name, m, spread) in models() {
            let mut nonzero = 0;
            for _ in 0..4000 {
                let wi = direction((rng.random::<f64>()).acos(), TAU * rng.random::<f64>());
                let h = direction(
                    2.0 * spread * rng.random::<f64>(),
                    TAU * rng.random::<f64>(),
                );
                let wo = 2.0 * wi.dot(h) * h - wi;
                if wo.z <= 0.0 {
                    continue;
                }
                let (a, b) = (m.eval(wi, wo), m.eval(wo, wi));
                assert!(a.is_finite() && a >= 0.0, "{name}: f = {a}");
                assert!(
                    (a - b).abs() <= 1e-12 * a.abs().max(b.abs()),
                    "{name}: f(wi, wo) = {a} but f(wo, wi) = {b} for wi = {wi}, wo = {wo}"
                );
                if a > 0.0 {
                    nonzero += 1;
                }
                let below = DVec3::new(wo.x, wo.y, -wo.z);
                assert_eq!(
                    m.eval(wi, below),
                    0.0,
                    "{name}: light leaves below the horizon"
                );
                assert_eq!(m.eval(below, wo), 0.0, "{name}: light arrives from below");
            }
            // The test must not pass vacuously on zeros.
            assert!(nonzero > 1000, "{name}: only {nonzero} non-zero values");
        }
    }

    /// ∫ f cos θo dωo by nested adaptive Gauss-Kronrod, with graded breakpoints at the mirror
    /// direction.
    fn albedo(m: &dyn Brdf, wi: DVec3) -> f64 {
        let ti = wi.z.acos();
        let phi_r = wi.y.atan2(wi.x) + PI;
        let graded = |c: f64, lo: f64, hi: f64| {
            let mut v = vec![lo, c, hi];
            for k in 0..8 {
                let d = 10f64.powf(-3.5 + 0.5 * k as f64);
                v.extend([c - d, c + d]);
            }
            v.retain(|x| (lo..=hi).contains(x));
            v.sort_by(f64::total_cmp);
            v
        };
        let psi = graded(0.0, -PI, PI);
        integrate(
            |t| {
                integrate(|p| m.eval(wi, direction(t, phi_r + p)), &psi, 1e-12).value
                    * t.cos()
                    * t.sin()
            },
            &graded(ti, 0.0, FRAC_PI_2),
            1e-10,
        )
        .value
    }

    #[test]
    fn bin_averages_over_a_full_table_add_up_to_the_albedo() {
        // Σ_bins avg Ω⊥ = ∫ f cos θo dωo. The midpoint rule in (sin²θ, φ) with 6 × 6 points per bin
        // of the default 45 × 90 table integrates these lobes (α ≥ 0.2, exponent ≤ 50) to < 1e-4;
        // Gauss-Legendre with 4 × 4 points to < 1e-5.
        let b = Binning::new(45, 90);
        let cases: Vec<(Box<dyn Brdf>, DVec3)> = vec![
            (
                Box::new(MicrofacetBrdf::new(Ndf::ggx(0.3), G2Form::HeightCorrelated)),
                direction(30f64.to_radians(), 0.0),
            ),
            (
                Box::new(MicrofacetBrdf::new(
                    Ndf::beckmann_aniso(0.2, 0.4),
                    G2Form::Separable,
                )),
                direction(60f64.to_radians(), 1.0),
            ),
            (
                Box::new(BlinnPhong::exact(0.2, 0.8, 50.0)),
                direction(0.5, 2.0),
            ),
        ];
        for (m, wi) in cases {
            let want = albedo(m.as_ref(), wi);
            let sum = |avg: Vec<f64>| -> f64 {
                avg.iter()
                    .enumerate()
                    .map(|(i, v)| v * b.projected_solid_angle(i / b.phi_bins))
                    .sum()
            };
            let mid = sum(bin_averages(m.as_ref(), wi, &b, 6));
            let gl = sum(bin_averages_with(
                m.as_ref(),
                wi,
                &b,
                BinRule::GaussLegendre(4),
            ));
            assert!((mid - want).abs() < 1e-4 * want, "midpoint {mid} vs {want}");
            assert!(
                (gl - want).abs() < 1e-5 * want,
                "Gauss-Legendre {gl} vs {want}"
            );
        }
    }

    #[test]
    fn measured_model_of_beckmann_facets_reproduces_the_beckmann_model() {
        // 2^18 low-discrepancy facets sampled from Beckmann α = 0.3, a 1° histogram, exact Λ.
        // Over the bins of a coarse 9 × 24 table (10° × 15°) the bin averages agree with the
        // closed-form Beckmann model to 1.5 % wherever the BRDF is above 1 % of its peak (measured:
        // at most 0.9 %, in tail bins whose histogram rings hold only ~500 facets each; the 1° blur
        // of the histogram is far smaller). The measured BRDF is piecewise constant in h, so its
        // bin average needs many more points than there are histogram rings per bin (here ~5 rings
        // per bin: 6 × 6 points are 1.4 % off, 24 × 24 still 1.1 %, 40 × 40 are within 0.9 %).
        let facets = beckmann_facets(1 << 18, 0.3, 0.3);
        let nd = MeasuredNdf::new(&facets, HistogramSpec::default()).unwrap();
        let b = Binning::new(9, 24);
        let g2 = G2Form::HeightCorrelated;
        let measured = MicrofacetBrdf::new(nd, g2);
        let closed = MicrofacetBrdf::new(Ndf::beckmann(0.3), g2);
        for ti in [0.0f64, 40.0, 70.0] {
            let wi = direction(ti.to_radians(), 0.0);
            let a = bin_averages(&measured, wi, &b, 40);
            let c = bin_averages(&closed, wi, &b, 40);
            let peak = c.iter().cloned().fold(0.0, f64::max);
            let mut compared = 0;
            for (i, (&x, &y)) in a.iter().zip(&c).enumerate() {
                if y > 0.01 * peak {
                    compared += 1;
                    assert!(
                        (x / y - 1.0).abs() < 0.015,
                        "θi={ti} bin {i}: measured {x} vs Beckmann {y}"
                    );
                }
            }
            assert!(compared >= 40, "θi={ti}: only {compared} bins compared");
        }
    }

    #[test]
    fn the_analytic_module_does_not_import_the_simulator() {
        // House rule: the reference models stay independent of what they judge.
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("src/analytic");
        let mut files = 0;
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().is_some_and(|e| e == "rs") {
                files += 1;
                let text = std::fs::read_to_string(&path).unwrap();
                for module in ["trace", "gonio", "mesh", "pipeline"] {
                    for pat in [format!("crate::{module}"), format!("microsurf::{module}")] {
                        assert!(!text.contains(&pat), "{} uses {pat}", path.display());
                    }
                    assert!(
                        !text.contains(&format!("{module}::")),
                        "{} names the {module} module",
                        path.display()
                    );
                }
            }
        }
        assert!(files >= 10, "found only {files} files in {}", dir.display());
    }
}
