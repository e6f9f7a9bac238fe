//! The whole-table microfacet fits in the forms renderers take (compare.json's `renderers`,
//! and the last lines of the printed comparison).
//!
//! Each renderer's model is matched to the fit with the same distribution *and* the same
//! masking-shadowing form, so its parameter reproduces the fitted BRDF exactly (single
//! scattering, the material's own Fresnel), except where noted:
//!
//! | renderer | material | parameters | from the fit | its G2 |
//! |---|---|---|---|---|
//! | Mitsuba 3 | `roughconductor` | `distribution = "beckmann"`, `alpha` | `beckmann-separable` | G1(wi) G1(wo) |
//! | Mitsuba 3 | `roughconductor` | `distribution = "ggx"`, `alpha` | `ggx-separable` | G1(wi) G1(wo) |
//! | Mitsuba 3 | `roughconductor` | `distribution = "beckmann"`, `alpha_u`, `alpha_v` | `beckmann-measured` (surfaces requested anisotropic only: αx, αy measured, not fitted; the prediction's G2 is height-correlated, Mitsuba's separable, the one exception) | G1(wi) G1(wo) |
//! | pbrt-v4 | `conductor` | `roughness` (or `uroughness`, `vroughness`), `remaproughness false` | `ggx-correlated` | 1/(1 + Λ(wi) + Λ(wo)) |
//! | Blender (Cycles) | Principled BSDF | `Roughness` = √α | `ggx-correlated` | 1/(1 + Λ(wi) + Λ(wo)) |
//!
//! Sources: Mitsuba 3's plugin reference for `roughconductor` (`distribution`, `alpha`,
//! `alpha_u`, `alpha_v`; its microfacet distribution uses the separable Smith G); pbrt-v4's
//! scene-file format for `conductor` (`roughness`, `uroughness`, `vroughness`,
//! `remaproughness`, default true, which maps a perceptual roughness to α; false passes α
//! unchanged; only Trowbridge-Reitz, i.e. GGX, with the height-correlated G of
//! `TrowbridgeReitzDistribution::G`); Blender's Principled BSDF, whose Roughness r gives the GGX
//! α = r² in Cycles (its multiple-scattering GGX option adds energy the single-scattering fit
//! does not have). α here is microsurf's: the Beckmann α = √2 × RMS slope, and GGX's own α
//! parameter, never remapped. The Fresnel term is the scene's (a conductor's n and k per
//! channel); each renderer takes it as its own parameters (Mitsuba `eta`/`k` or `material`,
//! pbrt-v4 `eta`/`k` spectra, Blender's base colour).

use super::{Comparison, ModelFit, ModelKind};
use serde::Serialize;
use std::fmt::Write;

/// One material a renderer takes, from one whole-table fit.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RendererMaterial {
    /// The renderer: `mitsuba3`, `pbrt-v4` or `blender`.
    pub renderer: &'static str,
    /// Its material or plugin: `roughconductor`, `conductor`, `principled`.
    pub material: &'static str,
    /// The parameters as the renderer names them, in its order: (name, value), values as JSON
    /// (a string, a number or a boolean); a JSON object in compare.json.
    #[serde(serialize_with = "as_map")]
    pub parameters: Vec<(&'static str, serde_json::Value)>,
    /// The fit the parameters come from.
    pub from_fit: ModelKind,
    /// Its relative RMS error over the judged bins (see [`ModelFit::rel_rms`]).
    pub rel_rms: f64,
    /// The standard error of the fit's α (`None` where [`ModelFit::alpha_stderr`] is); for
    /// Blender's √α, propagated (σ/(2√α)).
    pub stderr: Option<f64>,
    /// True when the fit is flagged (α at an end of its search range): the parameter is then
    /// not a measurement.
    pub flagged: bool,
    /// The text to paste into the renderer's scene description.
    pub snippet: String,
}

fn as_map<S: serde::Serializer>(
    v: &[(&'static str, serde_json::Value)],
    s: S,
) -> std::result::Result<S::Ok, S::Error> {
    s.collect_map(v.iter().map(|(k, x)| (k, x)))
}

fn fit(c: &Comparison, kind: ModelKind) -> Option<&ModelFit> {
    c.overall_fit(kind).filter(|f| f.alpha_x.is_some())
}

/// The renderer materials of a comparison's whole-table fits (none when it could not compare);
/// `anisotropic`: the requested surface is (αx ≠ αy), which adds Mitsuba's `alpha_u`/`alpha_v`
/// form from the measured α.
pub fn renderer_materials(c: &Comparison, anisotropic: bool) -> Vec<RendererMaterial> {
    let mut out = Vec::new();
    let v = |x: f64| serde_json::json!(x);
    for (kind, dist) in [
        (ModelKind::BeckmannSeparable, "beckmann"),
        (ModelKind::GgxSeparable, "ggx"),
    ] {
        if let Some(f) = fit(c, kind) {
            let a = f.alpha_x.unwrap_or(0.0);
            out.push(RendererMaterial {
                renderer: "mitsuba3",
                material: "roughconductor",
                parameters: vec![("distribution", serde_json::json!(dist)), ("alpha", v(a))],
                from_fit: kind,
                rel_rms: f.rel_rms,
                stderr: f.alpha_stderr,
                flagged: !f.flags.is_empty(),
                snippet: format!(
                    "<bsdf type=\"roughconductor\"><string name=\"distribution\" value=\"{dist}\"/><float name=\"alpha\" value=\"{a:.6}\"/></bsdf>"
                ),
            });
        }
    }
    if let Some(f) = fit(c, ModelKind::BeckmannMeasured)
        && anisotropic
    {
        let (ax, ay) = (f.alpha_x.unwrap_or(0.0), f.alpha_y.unwrap_or(0.0));
        // alpha_u runs along the shading frame's tangent (∂p/∂u), which a rotated surface's
        // alpha_x axis is not: the snippet says how far to turn it.
        let turn = f.orientation_deg.map_or(String::new(), |t| {
            format!(
                "<!-- alpha_u is along the surface's x axis turned by {t} degrees toward y: \
                 rotate the tangent (or the texture's u direction) by as much -->"
            )
        });
        out.push(RendererMaterial {
            renderer: "mitsuba3",
            material: "roughconductor",
            parameters: vec![
                ("distribution", serde_json::json!("beckmann")),
                ("alpha_u", v(ax)),
                ("alpha_v", v(ay)),
            ],
            from_fit: ModelKind::BeckmannMeasured,
            rel_rms: f.rel_rms,
            stderr: None,
            flagged: !f.flags.is_empty(),
            snippet: format!(
                "<bsdf type=\"roughconductor\"><string name=\"distribution\" value=\"beckmann\"/><float name=\"alpha_u\" value=\"{ax:.6}\"/><float name=\"alpha_v\" value=\"{ay:.6}\"/></bsdf>{turn}"
            ),
        });
    }
    if let Some(f) = fit(c, ModelKind::GgxCorrelated) {
        let a = f.alpha_x.unwrap_or(0.0);
        out.push(RendererMaterial {
            renderer: "pbrt-v4",
            material: "conductor",
            parameters: vec![("roughness", v(a)), ("remaproughness", serde_json::json!(false))],
            from_fit: ModelKind::GgxCorrelated,
            rel_rms: f.rel_rms,
            stderr: f.alpha_stderr,
            flagged: !f.flags.is_empty(),
            snippet: format!(
                "Material \"conductor\" \"float roughness\" [ {a:.6} ] \"bool remaproughness\" false"
            ),
        });
        let r = a.max(0.0).sqrt();
        out.push(RendererMaterial {
            renderer: "blender",
            material: "principled",
            parameters: vec![("Roughness", v(r))],
            from_fit: ModelKind::GgxCorrelated,
            rel_rms: f.rel_rms,
            stderr: f.alpha_stderr.filter(|_| r > 0.0).map(|s| s / (2.0 * r)),
            flagged: !f.flags.is_empty(),
            snippet: format!("bsdf.inputs[\"Roughness\"].default_value = {r:.6}"),
        });
    }
    out
}

/// The lines the printed comparison ends with.
pub fn format_renderers(materials: &[RendererMaterial]) -> String {
    let mut out = String::new();
    if materials.is_empty() {
        return out;
    }
    let _ = writeln!(
        out,
        "\nrenderer parameters (the whole-table fits with the renderer's NDF and masking form; docs/run-directory.md#renderer-parameters):"
    );
    for m in materials {
        let name = match (m.renderer, m.material) {
            ("mitsuba3", _) => "Mitsuba 3 roughconductor",
            ("pbrt-v4", _) => "pbrt-v4 conductor",
            _ => "Blender Principled BSDF",
        };
        let flag = if m.flagged { " (flagged fit)" } else { "" };
        let _ = writeln!(
            out,
            "  {name:<25} {}   [{}{flag}]",
            m.snippet,
            m.from_fit.name()
        );
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::compare::{ModelFit, ScopeComparison};

    fn fit(model: ModelKind, ax: f64, ay: f64) -> ModelFit {
        ModelFit {
            model,
            kd: None,
            ks: None,
            exponent: None,
            alpha_x: Some(ax),
            alpha_y: Some(ay),
            orientation_deg: None,
            fitted_params: model.fitted_params(),
            bins: 10,
            rel_rms: 0.1,
            chi2: 1.0,
            dof: 9,
            chi2_per_dof: 0.1,
            kd_stderr: None,
            ks_stderr: None,
            exponent_stderr: None,
            alpha_stderr: Some(0.002),
            flags: vec![],
        }
    }

    fn comparison(fits: Vec<ModelFit>) -> Comparison {
        Comparison {
            channel: "r".into(),
            min_rays: 100,
            alpha_requested: 0.2,
            alpha_measured: 0.2,
            alpha_x_measured: 0.15,
            alpha_y_measured: 0.25,
            albedo: vec![],
            directions: vec![],
            overall: ScopeComparison {
                incident: None,
                bins: 10,
                fits,
                skipped: vec![],
            },
            cannot_compare: None,
            renderers: vec![],
            microsurface: None,
            retroreflection: vec![],
        }
    }

    #[test]
    fn each_renderer_takes_the_fit_with_its_own_masking_form() {
        let c = comparison(vec![
            fit(ModelKind::BeckmannSeparable, 0.21, 0.21),
            fit(ModelKind::GgxSeparable, 0.15, 0.15),
            fit(ModelKind::GgxCorrelated, 0.16, 0.16),
            fit(ModelKind::BeckmannMeasured, 0.15, 0.25),
        ]);
        let m = renderer_materials(&c, true);
        let find = |r: &str, k: ModelKind| m.iter().find(|x| x.renderer == r && x.from_fit == k);
        let mitsuba_ggx = find("mitsuba3", ModelKind::GgxSeparable).unwrap();
        assert_eq!(
            mitsuba_ggx.parameters[1],
            ("alpha", serde_json::json!(0.15))
        );
        let pbrt = find("pbrt-v4", ModelKind::GgxCorrelated).unwrap();
        assert_eq!(pbrt.parameters[0].1, serde_json::json!(0.16));
        assert_eq!(
            pbrt.parameters[1],
            ("remaproughness", serde_json::json!(false))
        );
        let blender = find("blender", ModelKind::GgxCorrelated).unwrap();
        assert!((blender.parameters[0].1.as_f64().unwrap() - 0.4).abs() < 1e-12);
        assert!((blender.stderr.unwrap() - 0.002 / 0.8).abs() < 1e-12);
        let aniso = find("mitsuba3", ModelKind::BeckmannMeasured).unwrap();
        assert_eq!(aniso.parameters[1].0, "alpha_u");
        assert!(aniso.snippet.contains("alpha_v\" value=\"0.250000"));
        assert!(format_renderers(&m).contains("pbrt-v4 conductor"));
        let json = serde_json::to_value(pbrt).unwrap();
        assert_eq!(
            json["parameters"]["remaproughness"],
            serde_json::json!(false)
        );
    }

    #[test]
    fn an_isotropic_surfaces_measured_fit_and_a_failed_comparison_add_nothing() {
        let c = comparison(vec![fit(ModelKind::BeckmannMeasured, 0.2, 0.2001)]);
        assert!(renderer_materials(&c, false).is_empty());
        assert_eq!(format_renderers(&[]), "");
    }
}
