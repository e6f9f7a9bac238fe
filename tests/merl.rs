//! The MERL .binary export read back by an independent reader that follows the MERL reference
//! code (BRDFRead.cpp: `read_brdf`, `std_coords_to_half_diff_coords`, `lookup_brdf_val`),
//! written here and sharing nothing with the writer, and compared with the table it came from.

use microsurf::report::RunTable;
use microsurf::run::export::{Format, export};
use microsurf::run::pipeline::{self, RunOptions};
use microsurf::scene::Scene;
use std::f64::consts::PI;

const RES_THETA_H: usize = 90;
const RES_THETA_D: usize = 90;
const RES_PHI_D: usize = 360;
const RED_SCALE: f64 = 1.0 / 1500.0;
const GREEN_SCALE: f64 = 1.15 / 1500.0;
const BLUE_SCALE: f64 = 1.66 / 1500.0;

/// The reference reader's `read_brdf`: three int32 dimensions, then 3 n float64.
fn read_brdf(bytes: &[u8]) -> Vec<f64> {
    let dims: Vec<i32> = (0..3)
        .map(|k| i32::from_le_bytes(bytes[4 * k..4 * k + 4].try_into().unwrap()))
        .collect();
    let n = (dims[0] * dims[1] * dims[2]) as usize;
    assert_eq!(
        n,
        RES_THETA_H * RES_THETA_D * RES_PHI_D / 2,
        "dimensions {dims:?}"
    );
    assert_eq!(bytes.len(), 12 + 3 * n * 8, "file size");
    bytes[12..]
        .chunks_exact(8)
        .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
        .collect()
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn normalize(v: [f64; 3]) -> [f64; 3] {
    let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    [v[0] / l, v[1] / l, v[2] / l]
}

/// The reference `rotate_vector` (Rodrigues' formula).
fn rotate_vector(v: [f64; 3], axis: [f64; 3], angle: f64) -> [f64; 3] {
    let (s, c) = angle.sin_cos();
    let d = (axis[0] * v[0] + axis[1] * v[1] + axis[2] * v[2]) * (1.0 - c);
    let x = cross(axis, v);
    [0, 1, 2].map(|k| v[k] * c + axis[k] * d + x[k] * s)
}

/// The reference `std_coords_to_half_diff_coords`: (θh, φh, θd, φd).
fn half_diff(theta_in: f64, fi_in: f64, theta_out: f64, fi_out: f64) -> (f64, f64, f64, f64) {
    let vec = |t: f64, f: f64| normalize([t.sin() * f.cos(), t.sin() * f.sin(), t.cos()]);
    let (i, o) = (vec(theta_in, fi_in), vec(theta_out, fi_out));
    let half = normalize([
        (i[0] + o[0]) / 2.0,
        (i[1] + o[1]) / 2.0,
        (i[2] + o[2]) / 2.0,
    ]);
    let (theta_half, fi_half) = (half[2].acos(), half[1].atan2(half[0]));
    let temp = rotate_vector(i, [0.0, 0.0, 1.0], -fi_half);
    let diff = rotate_vector(temp, [0.0, 1.0, 0.0], -theta_half);
    (theta_half, fi_half, diff[2].acos(), diff[1].atan2(diff[0]))
}

fn theta_half_index(theta_half: f64) -> usize {
    if theta_half <= 0.0 {
        return 0;
    }
    let deg = theta_half / (PI / 2.0) * RES_THETA_H as f64;
    ((deg * RES_THETA_H as f64).sqrt() as i64).clamp(0, RES_THETA_H as i64 - 1) as usize
}

fn theta_diff_index(theta_diff: f64) -> usize {
    ((theta_diff / (PI * 0.5) * RES_THETA_D as f64) as i64).clamp(0, RES_THETA_D as i64 - 1)
        as usize
}

fn phi_diff_index(mut phi_diff: f64) -> usize {
    if phi_diff < 0.0 {
        phi_diff += PI;
    }
    ((phi_diff / PI * (RES_PHI_D / 2) as f64) as i64).clamp(0, RES_PHI_D as i64 / 2 - 1) as usize
}

/// The reference `lookup_brdf_val`: (R, G, B) in 1/sr.
fn lookup_brdf_val(brdf: &[f64], ti: f64, fi: f64, to: f64, fo: f64) -> [f64; 3] {
    let (th, _, td, pd) = half_diff(ti, fi, to, fo);
    let ind = phi_diff_index(pd)
        + theta_diff_index(td) * RES_PHI_D / 2
        + theta_half_index(th) * RES_PHI_D / 2 * RES_THETA_D;
    let n = RES_THETA_H * RES_THETA_D * RES_PHI_D / 2;
    [
        brdf[ind] * RED_SCALE,
        brdf[ind + n] * GREEN_SCALE,
        brdf[ind + 2 * n] * BLUE_SCALE,
    ]
}

const SCENE: &str = r#"
seed = 11
[surface]
alpha = 0.3
points = 16384
correlation_length = 0.1
[material]
channels = ["r", "g", "b"]
fresnel = "conductor"
preset = "copper"
[beam]
rays = 150000
theta_i_deg = [0, 30, 45, 60]
phi_i_deg = 20
[table]
theta_bins = 18
phi_bins = 36
"#;

fn run_table() -> RunTable {
    let scene = Scene::from_toml_str(SCENE, "<test>").unwrap();
    let out = pipeline::run(&scene, &RunOptions::default()).unwrap();
    RunTable::from_report(&out.report)
}

/// Unit vector of polar angle `t` and azimuth `p` (radians).
fn dir(t: f64, p: f64) -> [f64; 3] {
    [t.sin() * p.cos(), t.sin() * p.sin(), t.cos()]
}

#[test]
fn the_reference_reader_returns_the_table_within_the_cells_reach() {
    let table = run_table();
    let bytes = export(&table, Format::Merl).unwrap();
    let brdf = read_brdf(&bytes);
    assert!(
        brdf.iter().all(|v| v.is_finite() && *v >= 0.0),
        "every cell is filled (no negative 'missing' marker)"
    );
    let (nt, np) = (table.binning.theta_bins, table.binning.phi_bins);
    let (dt, dp) = (PI / 2.0 / nt as f64, 2.0 * PI / np as f64);
    let channels = table.channels();
    let rgb: Vec<usize> = ["r", "g", "b"]
        .iter()
        .map(|c| channels.iter().position(|n| n == c).unwrap())
        .collect();
    // Where both are defined: the interior incident directions (θi = 30°, 45°), whose cells'
    // centres (within a cell of the query: ≤ 2° in θh, 1° in θd and φd) stay inside the
    // simulated θi range, so the writer interpolates between the simulated tables there. The
    // cell's value is then the table interpolated at a point within REACH of the query, taken
    // from the bracketing incident tables, made even in φo - φi (at θi = 0 the mean over φo):
    // it lies between the smallest and largest value of the bins of those tables whose centres
    // are within REACH plus a bin's diagonal of wo or of its mirror image about the plane of
    // incidence (for the θi = 0 table, of whole rows within that reach in θo). A cell whose
    // φd was folded by π holds (wo, wi) for (wi, wo), which the writer's reciprocity maps back.
    const REACH_DEG: f64 = 4.0;
    let mut checked = 0;
    let mut ratios: [Vec<f64>; 3] = Default::default();
    for (k, inc) in table.incidents.iter().enumerate() {
        if !(inc.incident.theta_i_deg == 30.0 || inc.incident.theta_i_deg == 45.0) {
            continue;
        }
        let (ti, fi) = (
            inc.incident.theta_i_deg.to_radians(),
            inc.incident.phi_i_deg.to_radians(),
        );
        // The bracketing tables: this one and its neighbours in θi.
        let near_tables = [k - 1, k, k + 1];
        for row in 0..nt {
            for col in 0..np {
                let (to, fo) = ((row as f64 + 0.5) * dt, (col as f64 + 0.5) * dp);
                let got = lookup_brdf_val(&brdf, ti, fi, to, fo);
                let wo = dir(to, fo);
                let mirror = dir(to, 2.0 * fi - fo);
                let radius = (REACH_DEG.to_radians()
                    + (dt * dt + (dp * (to + dt).min(PI / 2.0).sin()).powi(2)).sqrt())
                .cos();
                for (c, &ch) in rgb.iter().enumerate() {
                    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
                    for &t in &near_tables {
                        let r = &table.incidents[t];
                        for rr in 0..nt {
                            for cc in 0..np {
                                let w = dir((rr as f64 + 0.5) * dt, (cc as f64 + 0.5) * dp);
                                let dot = |a: [f64; 3]| a[0] * w[0] + a[1] * w[1] + a[2] * w[2];
                                // At θi = 0 the writer takes the mean over φo: whole rows.
                                let row_in_reach = r.incident.theta_i_deg == 0.0
                                    && ((rr as f64 + 0.5) * dt - to).abs() <= radius.acos();
                                if dot(wo) >= radius || dot(mirror) >= radius || row_in_reach {
                                    let v = r.brdf[(rr * np + cc) * channels.len() + ch];
                                    lo = lo.min(v);
                                    hi = hi.max(v);
                                }
                            }
                        }
                    }
                    let slack = 1e-9 * hi.abs();
                    assert!(
                        got[c] >= lo - slack && got[c] <= hi + slack,
                        "theta_i {}° bin ({row}, {col}) channel {ch}: the reader gives {}, \
                         the table {} (nearby {lo} .. {hi})",
                        inc.incident.theta_i_deg,
                        got[c],
                        r_value(&table, k, row, col, ch)
                    );
                    checked += 1;
                    let want = r_value(&table, k, row, col, ch);
                    if inc.rays[row * np + col] >= 200 {
                        ratios[c].push(got[c] / want);
                    }
                }
            }
        }
    }
    assert_eq!(checked, 2 * nt * np * 3);
    // And the scales: where the table is well measured (bins with at least 200 rays), the
    // median ratio reader/table is within 10 % of 1 in each channel (the interpolation in θi
    // between simulated directions lowers a lobe's peak by a few per cent), and the channels'
    // medians agree within 2 % (their interpolation is the same; a wrong scale factor is off by
    // 15 % or 66 %).
    let medians: Vec<f64> = ratios
        .into_iter()
        .map(|mut r| {
            assert!(r.len() >= 50, "{} well-measured bins", r.len());
            r.sort_by(f64::total_cmp);
            r[r.len() / 2]
        })
        .collect();
    for (c, m) in medians.iter().enumerate() {
        assert!(
            (m - 1.0).abs() < 0.1,
            "channel {c}: median reader/table {m}"
        );
        assert!(
            (m / medians[0] - 1.0).abs() < 0.02,
            "channel {c}'s median ratio {m} against channel 0's {}",
            medians[0]
        );
    }
}

fn r_value(table: &RunTable, k: usize, row: usize, col: usize, ch: usize) -> f64 {
    let np = table.binning.phi_bins;
    table.incidents[k].brdf[(row * np + col) * table.channels().len() + ch]
}

#[test]
fn the_reader_sees_the_channels_scales_and_a_grey_single_channel() {
    let grey = SCENE
        .replace(r#"channels = ["r", "g", "b"]"#, r#"channels = ["grey"]"#)
        .replace(r#"preset = "copper""#, "eta = [0.27]\nk = [2.78]");
    let scene = Scene::from_toml_str(&grey, "<test>").unwrap();
    let out = pipeline::run(&scene.with_rays(20_000).unwrap(), &RunOptions::default()).unwrap();
    let bytes = export(&RunTable::from_report(&out.report), Format::Merl).unwrap();
    let brdf = read_brdf(&bytes);
    let v = lookup_brdf_val(&brdf, 0.5, 0.0, 0.5, PI);
    assert!(v[0] > 0.0, "the specular direction is lit");
    assert!(
        (v[0] - v[1]).abs() <= 1e-12 * v[0] && (v[0] - v[2]).abs() <= 1e-12 * v[0],
        "one channel is grey after the reader's scales: {v:?}"
    );
}

#[test]
fn an_anisotropic_run_is_refused_with_the_field() {
    let aniso = SCENE.replace("alpha = 0.3", "alpha_x = 0.2\nalpha_y = 0.4");
    let scene = Scene::from_toml_str(&aniso, "<test>").unwrap();
    let out = pipeline::run(&scene.with_rays(2_000).unwrap(), &RunOptions::default()).unwrap();
    let e = export(&RunTable::from_report(&out.report), Format::Merl)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("surface.alpha_x") && e.contains("isotropic"),
        "{e}"
    );
}
