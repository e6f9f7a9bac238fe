//! spheres.png: spheres shaded with BRDFs under three lights, as in the lecture.
//!
//! The world has +y up, +x right and +z toward the default viewer; the unit sphere sits at the
//! origin. A pinhole camera at `viewer` looks at the centre (up +y) with a field of view just
//! wider than the sphere. For each pixel the ray hits the sphere at p with normal n = p, and the
//! shading frame is n with tangent t = the world +x projected onto the tangent plane (+y where
//! that vanishes) and bitangent n × t, so the BRDF's φ = 0 runs "to the right" across the
//! sphere. With wi toward the light and wo toward the viewer, both in that frame,
//!
//!   radiance = ambient + f(wi, wo) · max(0, cos θi) · E,
//!
//! where E is the light's irradiance at normal incidence: `irradiance` for a directional light,
//! I/d² for a point light at distance d, and I·s/d² for a spotlight, s falling smoothly
//! (smoothstep in the cosine) from 1 inside `inner_deg` to 0 outside `outer_deg` from its axis.
//! There are no cast shadows (a lone sphere casts none on itself beyond cos θi ≤ 0).
//!
//! Tone map: x = exposure · radiance, v = x / (1 + x) (Reinhard), displayed as v^(1/2.2); each
//! pixel averages `samples`² radiance samples and blends with the black background by coverage.
//! The BRDF is one channel, so the spheres are grey.

use super::Brdf;
use super::canvas::{self, Area, DrawResult, font, text, text_centred};
use crate::Result;
use glam::DVec3;
use plotters::prelude::*;
use std::path::Path;

/// A light of spheres.png.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Light {
    /// Parallel light arriving from direction `to_light` (need not be normalised).
    Directional {
        /// World direction from the scene toward the light (+y up, +z toward the default
        /// viewer); normalised when used.
        to_light: DVec3,
        /// Irradiance E on a surface facing the light, in the picture's relative radiometric
        /// units (the same for every point of the sphere).
        irradiance: f64,
    },
    /// An isotropic point light of intensity I: irradiance I/d² at distance d.
    Point {
        /// World position of the light, in sphere radii (the unit sphere is at the origin).
        position: DVec3,
        /// Radiant intensity I in relative units: irradiance I/d² at distance d (in radii).
        intensity: f64,
    },
    /// A spotlight at `position` aimed at `target`, full intensity within `inner_deg` of its
    /// axis, falling smoothly to 0 at `outer_deg`.
    Spot {
        /// World position of the light, in sphere radii.
        position: DVec3,
        /// The point the spotlight's axis passes through (world, sphere radii).
        target: DVec3,
        /// Radiant intensity I on the axis, relative units: irradiance I·s/d².
        intensity: f64,
        /// Half-angle of the full-intensity cone, degrees from the axis.
        inner_deg: f64,
        /// Half-angle beyond which the light is 0, degrees from the axis (≥ `inner_deg`; the
        /// falloff between them is a smoothstep in the cosine).
        outer_deg: f64,
    },
}

impl Light {
    /// The column heading of this light.
    pub fn name(&self) -> &'static str {
        match self {
            Light::Directional { .. } => "directional light",
            Light::Point { .. } => "point light",
            Light::Spot { .. } => "spotlight",
        }
    }

    /// Direction toward the light from `p` and the irradiance it gives at normal incidence.
    pub fn at(&self, p: DVec3) -> (DVec3, f64) {
        match *self {
            Light::Directional {
                to_light,
                irradiance,
            } => (to_light.normalize(), irradiance),
            Light::Point {
                position,
                intensity,
            } => {
                let d = position - p;
                (d.normalize(), intensity / d.length_squared())
            }
            Light::Spot {
                position,
                target,
                intensity,
                inner_deg,
                outer_deg,
            } => {
                let d = position - p;
                let wi = d.normalize();
                let axis = (target - position).normalize();
                let c = (-wi).dot(axis);
                let (c_out, c_in) = (outer_deg.to_radians().cos(), inner_deg.to_radians().cos());
                let t = ((c - c_out) / (c_in - c_out).max(1e-12)).clamp(0.0, 1.0);
                (wi, intensity * t * t * (3.0 - 2.0 * t) / d.length_squared())
            }
        }
    }
}

/// Viewer, lights and tone mapping of spheres.png.
#[derive(Debug, Clone, PartialEq)]
pub struct SphereLights {
    /// Camera position (it looks at the sphere's centre, the origin).
    pub viewer: DVec3,
    /// Radiance added to every point of the sphere.
    pub ambient: f64,
    /// One column per light.
    pub lights: Vec<Light>,
    /// Radiance scale before the tone map.
    pub exposure: f64,
    /// Pixels across each sphere's square.
    pub size: u32,
    /// Samples per pixel along each axis.
    pub samples: u32,
}

impl Default for SphereLights {
    fn default() -> Self {
        Self {
            viewer: DVec3::new(0.0, 0.0, 6.0),
            ambient: 0.02,
            lights: vec![
                Light::Directional {
                    to_light: DVec3::new(-1.0, 1.0, 1.2),
                    irradiance: 2.0,
                },
                Light::Point {
                    position: DVec3::new(1.6, 1.6, 2.2),
                    intensity: 10.0,
                },
                Light::Spot {
                    position: DVec3::new(-1.5, 2.5, 3.5),
                    target: DVec3::ZERO,
                    intensity: 28.0,
                    inner_deg: 7.0,
                    outer_deg: 12.0,
                },
            ],
            exposure: 1.0,
            size: 240,
            samples: 2,
        }
    }
}

/// A shaded sphere: mean radiance over the sphere part of each pixel and the fraction of the
/// pixel the sphere covers, row-major from the top-left.
#[derive(Debug, Clone, PartialEq)]
pub struct SphereImage {
    /// Width and height in pixels (the image is square).
    pub size: u32,
    /// Mean radiance over the part of each pixel the sphere covers (ambient included, before
    /// exposure and tone map), `size`² values.
    pub radiance: Vec<f64>,
    /// Fraction in [0, 1] of each pixel's samples that hit the sphere, `size`² values.
    pub coverage: Vec<f64>,
}

impl SphereImage {
    /// Display value in [0, 1] of pixel `i` (background black), after the tone map.
    pub fn display(&self, i: usize, exposure: f64) -> f64 {
        let x = (exposure * self.radiance[i]).max(0.0);
        self.coverage[i] * (x / (1.0 + x)).powf(1.0 / 2.2)
    }
}

/// Shades the unit sphere with `brdf` under `light` as seen from `setup.viewer` (ambient,
/// size and samples from `setup`; its `lights` are not used).
pub fn shade_sphere(brdf: &dyn Brdf, light: &Light, setup: &SphereLights) -> SphereImage {
    let size = setup.size.max(1) as usize;
    let ns = setup.samples.max(1) as usize;
    let eye = setup.viewer;
    let forward = (-eye).normalize();
    let up0 = if forward.cross(DVec3::Y).length() > 1e-6 {
        DVec3::Y
    } else {
        DVec3::Z
    };
    let right = forward.cross(up0).normalize();
    let up = right.cross(forward);
    let dist = eye.length();
    let half = (1.0 / dist).clamp(-1.0, 1.0).asin() * 1.06;
    let tan = half.tan();
    let mut radiance = vec![0.0; size * size];
    let mut coverage = vec![0.0; size * size];
    for j in 0..size {
        for i in 0..size {
            let (mut sum, mut hits) = (0.0, 0usize);
            for sj in 0..ns {
                for si in 0..ns {
                    let u = ((i as f64 + (si as f64 + 0.5) / ns as f64) / size as f64 * 2.0 - 1.0)
                        * tan;
                    let v = (1.0 - (j as f64 + (sj as f64 + 0.5) / ns as f64) / size as f64 * 2.0)
                        * tan;
                    let d = (forward + u * right + v * up).normalize();
                    if let Some(p) = hit_unit_sphere(eye, d) {
                        sum += shade(brdf, light, setup.ambient, eye, p);
                        hits += 1;
                    }
                }
            }
            let k = j * size + i;
            if hits > 0 {
                radiance[k] = sum / hits as f64;
                coverage[k] = hits as f64 / (ns * ns) as f64;
            }
        }
    }
    SphereImage {
        size: size as u32,
        radiance,
        coverage,
    }
}

/// The nearer intersection of the ray `o + t d` (t > 0, |d| = 1) with the unit sphere.
fn hit_unit_sphere(o: DVec3, d: DVec3) -> Option<DVec3> {
    let b = o.dot(d);
    let c = o.length_squared() - 1.0;
    let disc = b * b - c;
    if disc < 0.0 {
        return None;
    }
    let t = -b - disc.sqrt();
    (t > 0.0).then(|| o + t * d)
}

/// Radiance toward `eye` from the sphere point `p`.
fn shade(brdf: &dyn Brdf, light: &Light, ambient: f64, eye: DVec3, p: DVec3) -> f64 {
    let n = p.normalize();
    let mut t = DVec3::X - n * n.x;
    if t.length_squared() < 1e-12 {
        t = DVec3::Y - n * n.y;
    }
    let t = t.normalize();
    let b = n.cross(t);
    let local = |w: DVec3| DVec3::new(w.dot(t), w.dot(b), w.dot(n));
    let (wi, e) = light.at(p);
    let wo = (eye - p).normalize();
    let (wi, wo) = (local(wi), local(wo));
    let direct = if wi.z > 0.0 && wo.z > 0.0 && e > 0.0 {
        let f = brdf.eval(wi, wo);
        if f.is_finite() {
            f.max(0.0) * wi.z * e
        } else {
            0.0
        }
    } else {
        0.0
    };
    ambient + direct
}

const LABEL_W: i32 = 150;
const HEAD_H: i32 = 44 + 44;
const FOOT_H: i32 = 30;
const GAP: i32 = 16;

/// Pixel size of spheres.png for `rows` BRDFs and `setup`.
pub fn spheres_size(rows: usize, setup: &SphereLights) -> (u32, u32) {
    let cell = setup.size as i32 + GAP;
    let cols = setup.lights.len().max(1) as i32;
    (
        (LABEL_W + cols * cell + GAP).max(600) as u32,
        (HEAD_H + rows.max(1) as i32 * cell + FOOT_H) as u32,
    )
}

/// Renders spheres.png to `path`: one row per named BRDF, one column per light of `setup`,
/// in grey.
pub fn render_spheres(
    title: &str,
    brdfs: &[(&str, &dyn Brdf)],
    setup: &SphereLights,
    path: &Path,
) -> Result<()> {
    let rows: Vec<(&str, Vec<&dyn Brdf>)> = brdfs.iter().map(|(n, b)| (*n, vec![*b])).collect();
    render_sphere_rows(title, &rows, setup, path)
}

/// [`render_spheres`] with rows of one BRDF (drawn grey) or three (the red, green and blue
/// of the picture, each shaded and tone-mapped on its own).
pub fn render_sphere_rows(
    title: &str,
    brdfs: &[(&str, Vec<&dyn Brdf>)],
    setup: &SphereLights,
    path: &Path,
) -> Result<()> {
    // Shaded once, before drawing: the PNG and the SVG pass draw the same images.
    let shaded: Vec<Vec<Vec<SphereImage>>> = brdfs
        .iter()
        .map(|(_, brdf)| {
            setup
                .lights
                .iter()
                .map(|light| {
                    brdf.iter()
                        .map(|b| shade_sphere(*b, light, setup))
                        .collect()
                })
                .collect()
        })
        .collect();
    canvas::render_png(path, spheres_size(brdfs.len(), setup), |root| {
        let (w, h) = root.dim_in_pixel();
        text_centred(
            root,
            "Spheres shaded with the BRDF",
            (w as i32 / 2, 4),
            &font(18.0),
        )?;
        text_centred(root, title, (w as i32 / 2, 24), &font(14.0))?;
        let cell = setup.size as i32 + GAP;
        for (c, light) in setup.lights.iter().enumerate() {
            let x = LABEL_W + c as i32 * cell + setup.size as i32 / 2;
            text_centred(root, light.name(), (x, 52), &font(16.0))?;
            text_centred(root, &describe(light), (x, 70), &font(12.0))?;
        }
        for (r, ((name, _), row)) in brdfs.iter().zip(&shaded).enumerate() {
            let y = HEAD_H + r as i32 * cell;
            let lines = canvas::wrap(name, LABEL_W - 2 * LABEL_PAD, &font(16.0));
            let top = y + setup.size as i32 / 2 - 10 * lines.len() as i32;
            for (k, line) in lines.iter().enumerate() {
                text(root, line, (LABEL_PAD, top + 20 * k as i32), &font(16.0))?;
            }
            for (c, imgs) in row.iter().enumerate() {
                draw_sphere(root, imgs, setup.exposure, (LABEL_W + c as i32 * cell, y))?;
            }
        }
        let foot = format!(
            "viewer at ({}); radiance = ambient {} + f·cos θi·E; shown as x/(1+x), x = {} × radiance, gamma 1/2.2",
            fmt_vec(setup.viewer),
            canvas::short(setup.ambient),
            canvas::short(setup.exposure)
        );
        text(root, &foot, (12, h as i32 - FOOT_H + 6), &font(12.0))?;
        Ok(())
    })
}

/// Space left and right of a row label.
const LABEL_PAD: i32 = 12;

/// Draws one sphere: `imgs` is one image (grey) or three (red, green, blue).
fn draw_sphere(
    root: &Area,
    imgs: &[SphereImage],
    exposure: f64,
    (x0, y0): (i32, i32),
) -> DrawResult {
    let n = imgs[0].size as i32;
    let byte = |img: &SphereImage, i: usize| {
        (img.display(i, exposure) * 255.0).round().clamp(0.0, 255.0) as u8
    };
    // One image (embedded as such in the SVG).
    let mut pixels = Vec::with_capacity(3 * (n * n) as usize);
    for k in 0..(n * n) as usize {
        pixels.extend_from_slice(&match imgs {
            [r, g, b] => [byte(r, k), byte(g, k), byte(b, k)],
            [grey, ..] => [byte(grey, k); 3],
            [] => [0; 3],
        });
    }
    let image = BitMapElement::with_owned_buffer((x0, y0), (n as u32, n as u32), pixels)
        .expect("the buffer holds n × n RGB pixels");
    root.draw(&image)?;
    Ok(())
}

/// The channels that make a colour picture: the indices of channels named `r`, `g` and `b`
/// (either case), in that order, when the material has all three; None otherwise (the
/// pictures then show the plotted channel in grey).
pub fn rgb_channels(names: &[String]) -> Option<[usize; 3]> {
    let find = |c: &str| names.iter().position(|n| n.eq_ignore_ascii_case(c));
    Some([find("r")?, find("g")?, find("b")?])
}

fn fmt_vec(v: DVec3) -> String {
    format!(
        "{}, {}, {}",
        canvas::short(v.x),
        canvas::short(v.y),
        canvas::short(v.z)
    )
}

/// A one-line description of a light's parameters.
fn describe(l: &Light) -> String {
    match *l {
        Light::Directional {
            to_light,
            irradiance,
        } => {
            format!(
                "from ({}), E = {}",
                fmt_vec(to_light),
                canvas::short(irradiance)
            )
        }
        Light::Point {
            position,
            intensity,
        } => {
            format!(
                "at ({}), I = {}",
                fmt_vec(position),
                canvas::short(intensity)
            )
        }
        Light::Spot {
            position,
            intensity,
            inner_deg,
            outer_deg,
            ..
        } => format!(
            "at ({}), I = {}, cone {}°–{}°",
            fmt_vec(position),
            canvas::short(intensity),
            canvas::short(inner_deg),
            canvas::short(outer_deg)
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lambert(_: DVec3, _: DVec3) -> f64 {
        1.0 / std::f64::consts::PI
    }

    fn argmax(img: &SphereImage) -> (usize, usize) {
        let k = (0..img.radiance.len())
            .max_by(|&a, &b| {
                (img.radiance[a] * img.coverage[a]).total_cmp(&(img.radiance[b] * img.coverage[b]))
            })
            .unwrap();
        (k % img.size as usize, k / img.size as usize)
    }

    #[test]
    fn a_lambert_sphere_lit_from_the_viewer_is_brightest_at_the_centre() {
        let setup = SphereLights {
            size: 61,
            samples: 1,
            ..SphereLights::default()
        };
        let light = Light::Directional {
            to_light: setup.viewer,
            irradiance: 1.0,
        };
        let img = shade_sphere(&lambert, &light, &setup);
        let (x, y) = argmax(&img);
        assert!(x.abs_diff(30) <= 1 && y.abs_diff(30) <= 1, "({x}, {y})");
        // Corners miss the sphere; the centre has the full Lambert radiance.
        assert_eq!(img.coverage[0], 0.0);
        let c = img.radiance[30 * 61 + 30];
        assert!(
            (c - setup.ambient - 1.0 / std::f64::consts::PI).abs() < 1e-3,
            "{c}"
        );
    }

    #[test]
    fn row_labels_wrap_inside_the_label_column() {
        let st = font(16.0);
        let width = LABEL_W - 2 * LABEL_PAD;
        for label in [
            "simulated",
            "Beckmann/Smith, measured α",
            "Oren-Nayar qual.",
            "an extraordinarily-long-single-word-that-cannot-fit",
        ] {
            let lines = canvas::wrap(label, width, &st);
            assert!(!lines.is_empty(), "{label}");
            for l in &lines {
                assert!(canvas::measure(l, &st).0 <= width, "{label}: {l:?}");
            }
            // Nothing is lost: the lines hold the label's characters in order.
            let squeezed = |s: &str| s.split_whitespace().collect::<String>();
            assert_eq!(squeezed(&lines.concat()), squeezed(label), "{lines:?}");
            if label
                .split_whitespace()
                .all(|w| canvas::measure(w, &st).0 <= width)
            {
                assert_eq!(lines.join(" "), label);
            }
        }
        // A long hyphenated word breaks after a hyphen.
        let lines = canvas::wrap("Phong (flagged: kd-plus-ks-above-1)", width, &st);
        assert!(lines.iter().any(|l| l.ends_with('-')), "{lines:?}");
        assert_eq!(canvas::wrap("simulated", width, &st), ["simulated"]);
        assert!(canvas::wrap("Beckmann/Smith, measured α", width, &st).len() >= 2);
    }

    #[test]
    fn a_spotlight_lights_only_its_cone() {
        let setup = SphereLights {
            size: 41,
            samples: 1,
            ambient: 0.0,
            ..SphereLights::default()
        };
        let spot = Light::Spot {
            position: DVec3::new(0.0, 0.0, 5.0),
            target: DVec3::ZERO,
            intensity: 16.0,
            inner_deg: 3.0,
            outer_deg: 5.0,
        };
        let img = shade_sphere(&lambert, &spot, &setup);
        // The rim (near 90° from the axis) is outside the cone.
        let rim = 20 * 41 + 2;
        assert!(img.coverage[rim] > 0.0 && img.radiance[rim] == 0.0);
        assert!(img.radiance[20 * 41 + 20] > 0.1);
    }
}
