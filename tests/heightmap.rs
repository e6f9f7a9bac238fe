//! Measured heightmaps (`surface.heightmap`): microsurf's own field written as .npy and .gsf
//! and read back is the same surface; a non-periodic map has its tilt removed and reported,
//! runs in both periodisation modes with no leaked ray, and its spectrum mode has its α; and
//! bad files are refused with exit 2 and a message that names the file and the problem.

mod common;

use microsurf::io::heightmap::{gsf_bytes, npy_bytes, write_field, write_heightmap};
use microsurf::report::{IncidentResult, RunReport};
use microsurf::run::pipeline::{no_progress, simulate};
use microsurf::scene::Scene;
use microsurf::stats::{Estimates, WeightedOptions, chi2_difference};
use std::path::Path;

/// Significance of the χ² tests.
const SIGNIFICANCE: f64 = 0.01;

const TAIL: &str = "[effects]\nmax_bounces = 8\n[material]\nchannels = [\"y\"]\n[beam]\nrays = \
                    300000\ntheta_i_deg = [0, 50]\n[table]\ntheta_bins = 9\nphi_bins = 12\n";

fn run(text: &str, dir: &Path) -> RunReport {
    let path = dir.join(format!(
        "scene-{:x}.toml",
        text.len() ^ text.as_ptr() as usize
    ));
    std::fs::write(&path, text).unwrap();
    let scene = Scene::load(&path).unwrap();
    simulate(&scene, &no_progress).unwrap().report
}

/// χ² p-value of two tables (one direction) through their standard errors.
fn p_value(a: &IncidentResult, b: &IncidentResult) -> f64 {
    let n = a.tally.rays.len();
    let pick = |t: &IncidentResult| {
        (
            (0..n).map(|k| t.brdf(k, 0)).collect::<Vec<_>>(),
            (0..n).map(|k| t.stderr(k, 0)).collect::<Vec<_>>(),
            t.tally.rays.clone(),
        )
    };
    let ((va, sa, ra), (vb, sb, rb)) = (pick(a), pick(b));
    chi2_difference(
        Estimates {
            values: &va,
            stderrs: &sa,
            rays: &ra,
        },
        Estimates {
            values: &vb,
            stderrs: &sb,
            rays: &rb,
        },
        &WeightedOptions::default(),
    )
    .unwrap()
    .p_value
}

#[test]
fn the_synthesised_field_read_back_from_npy_and_gsf_is_the_same_surface() {
    let dir = tempfile::tempdir().unwrap();
    let synth = format!("seed = 5\n[surface]\nalpha = 0.4\npoints = 65536\n{TAIL}");
    let scene = Scene::from_toml_str(&synth, "<test>").unwrap();
    write_field(scene.surface(), 5, 0, 1024, &dir.path().join("f.npy")).unwrap();
    write_field(scene.surface(), 5, 0, 1024, &dir.path().join("f.gsf")).unwrap();
    let reference = run(&synth, dir.path());
    // A different surface of the same statistics: the control the test must reject.
    let other = run(&synth.replace("seed = 5", "seed = 6"), dir.path());
    for (file, scale) in [("f.npy", "pixel_size = 0.0009765625\n"), ("f.gsf", "")] {
        let text = format!(
            "seed = 5\n[surface]\nheightmap = \"{file}\"\n{scale}periodize = \"periodic\"\n\
             detrend = \"none\"\npoints = 65536\n{TAIL}"
        );
        let map = run(&text, dir.path());
        let m = map.ensemble.surface();
        let r = reference.ensemble.surface();
        let report = m.heightmap.as_ref().unwrap();
        // The map's α (central differences on 1024² pixels) and the mesh's, against the field.
        assert!(
            (report.alpha / 0.4 - 1.0).abs() < 0.005,
            "{file}: map α {}",
            report.alpha
        );
        assert!(
            (m.alpha_measured / r.alpha_measured - 1.0).abs() < 0.005,
            "{file}: mesh α {} against {}",
            m.alpha_measured,
            r.alpha_measured
        );
        // Its edges meet like neighbouring pixels: it is periodic.
        assert!(report.seam_step_ratio < 1.3, "{}", report.seam_step_ratio);
        for k in 0..2 {
            // The same seed traces the same rays on nearly the same mesh, so the tables agree
            // far better than two independent runs would; the test is of the upper tail.
            let p = p_value(&reference.incidents[k], &map.incidents[k]);
            assert!(p >= SIGNIFICANCE, "{file}, direction {k}: p = {p}");
            let q = p_value(&other.incidents[k], &map.incidents[k]);
            assert!(
                q < SIGNIFICANCE,
                "{file}, direction {k}: another tile passes, p = {q}"
            );
        }
    }
}

/// A 600 × 600 window (0.6 of the period) of a synthesised field with pixel 0.001, plus
/// `tilt`·(x, y) and an offset: a map that is not periodic.
fn cropped_map(tilt: (f64, f64)) -> Vec<f64> {
    let scene = Scene::from_toml_str("[surface]\nalpha = 0.3\npoints = 16\n", "<test>").unwrap();
    let field = microsurf::engine::surface::Heightfield::gaussian(scene.surface(), 9).unwrap();
    let pts: Vec<[f64; 2]> = (0..600 * 600)
        .map(|k| [(k % 600) as f64 * 0.001, (k / 600) as f64 * 0.001])
        .collect();
    field
        .heights(&pts)
        .iter()
        .zip(&pts)
        .map(|(h, p)| h + 0.7 + tilt.0 * p[0] + tilt.1 * p[1])
        .collect()
}

#[test]
fn a_tilted_non_periodic_map_is_levelled_and_runs_in_every_mode() {
    let dir = tempfile::tempdir().unwrap();
    write_heightmap(
        &dir.path().join("level.npy"),
        600,
        600,
        &cropped_map((0.0, 0.0)),
        0.001,
    )
    .unwrap();
    write_heightmap(
        &dir.path().join("tilted.npy"),
        600,
        600,
        &cropped_map((0.05, 0.02)),
        0.001,
    )
    .unwrap();
    let scene = |file: &str, mode: &str| {
        format!(
            "seed = 3\n[surface]\nheightmap = \"{file}\"\npixel_size = 0.001\nperiodize = \
             \"{mode}\"\npoints = 65536\n{TAIL}"
        )
    };
    let level = run(&scene("level.npy", "mirror"), dir.path());
    let level = level.ensemble.surface().heightmap.unwrap();
    for mode in ["spectrum", "mirror", "periodic"] {
        let out = run(&scene("tilted.npy", mode), dir.path());
        let s = out.ensemble.surface();
        let m = s.heightmap.as_ref().unwrap();
        // The plane removed is the window's own best-fit plane plus the added tilt, exactly.
        assert!(
            (m.tilt[0] - level.tilt[0] - 0.05).abs() < 1e-9,
            "{mode}: {:?}",
            m.tilt
        );
        assert!(
            (m.tilt[1] - level.tilt[1] - 0.02).abs() < 1e-9,
            "{mode}: {:?}",
            m.tilt
        );
        assert!((m.tilt_deg - m.tilt[0].hypot(m.tilt[1]).atan().to_degrees()).abs() < 1e-9);
        // After levelling, the statistics are those of the level map.
        assert!((m.alpha / level.alpha - 1.0).abs() < 1e-6, "{mode}");
        for inc in &out.incidents {
            assert_eq!(inc.tally.counters.leaked, 0, "{mode}: leaked rays");
            assert_eq!(inc.tally.counters.invalid, 0, "{mode}: invalid rays");
        }
        match mode {
            // Exactly periodic fields with the map's spectrum, scaled to its α: the mesh's α
            // within 2 % of the map's.
            "spectrum" => {
                assert!(
                    (s.alpha_field / m.alpha - 1.0).abs() < 1e-9,
                    "{}",
                    s.alpha_field
                );
                assert!(
                    (s.alpha_measured / m.alpha - 1.0).abs() < 0.02,
                    "spectrum mode: mesh α {} against the map's {}",
                    s.alpha_measured,
                    m.alpha
                );
                assert!(s.modes > 100, "{} modes", s.modes);
                // The tile is the map's side.
                assert!((m.tile - 0.6).abs() < 1e-12, "{}", m.tile);
            }
            // The map and its mirror images: a period of 2 × 599 pixels.
            "mirror" => assert!((m.tile - 1.198).abs() < 1e-12, "{}", m.tile),
            // A measured window's edges meet with a step far above a pixel's.
            _ => assert!(m.seam_step_ratio > 3.0, "seam {}", m.seam_step_ratio),
        }
    }
}

#[test]
fn the_spectrum_mode_draws_an_ensemble_of_the_material() {
    let dir = tempfile::tempdir().unwrap();
    write_heightmap(
        &dir.path().join("m.npy"),
        600,
        600,
        &cropped_map((0.0, 0.0)),
        0.001,
    )
    .unwrap();
    let text = format!(
        "seed = 3\n[surface]\nheightmap = \"m.npy\"\npixel_size = 0.001\nrealizations = 4\n\
         points = 16384\n{TAIL}"
    );
    let out = run(&text, dir.path());
    let alphas: Vec<f64> = out
        .ensemble
        .members
        .iter()
        .map(|m| m.surface.alpha_field)
        .collect();
    let map_alpha = out.ensemble.surface().heightmap.unwrap().alpha;
    for a in &alphas {
        assert!(
            (a / map_alpha - 1.0).abs() < 1e-9,
            "{a} against {map_alpha}"
        );
    }
    // Different tiles: their heights differ.
    let h: Vec<f64> = out
        .ensemble
        .members
        .iter()
        .map(|m| m.surface.height_max)
        .collect();
    assert!(h.windows(2).all(|w| w[0] != w[1]), "{h:?}");
    // A traced map is one surface.
    let e = Scene::load(&{
        let p = dir.path().join("traced.toml");
        std::fs::write(
            &p,
            text.replace(
                "realizations = 4",
                "realizations = 4\nperiodize = \"mirror\"",
            ),
        )
        .unwrap();
        p
    })
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("surface.realizations") && e.contains("one surface"),
        "{e}"
    );
}

/// Runs `microsurf run` on a scene naming `file` (written with `bytes`) and `extra` keys;
/// returns (exit code, stderr).
fn run_cli(dir: &Path, file: &str, bytes: &[u8], extra: &str) -> (i32, String) {
    std::fs::write(dir.join(file), bytes).unwrap();
    let scene = format!(
        "[surface]\nheightmap = \"{file}\"\n{extra}points = 1024\n[beam]\nrays = 2000\n\
         theta_i_deg = [30]\n"
    );
    std::fs::write(dir.join("s.toml"), scene).unwrap();
    let _ = std::fs::remove_dir_all(dir.join("out"));
    let (code, _, err) = common::microsurf(&["run", "s.toml", "--out", "out", "--no-plots"], dir);
    assert!(
        code == 0 || !dir.join("out").exists(),
        "{file}: a failed run left an output directory"
    );
    (code, err)
}

/// A small smooth map as float values (a few waves; α well inside (0, 5] at pixel 0.01).
fn small(n: usize) -> Vec<f64> {
    (0..n * n)
        .map(|k| {
            let (x, y) = ((k % n) as f64 / n as f64, (k / n) as f64 / n as f64);
            0.01 * ((6.3 * x).sin() + (12.6 * y).cos() + (6.3 * (x + y)).sin())
        })
        .collect()
}

#[test]
fn bad_heightmaps_exit_2_naming_the_file_and_the_problem() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let px = "pixel_size = 0.01\n";
    let good_npy = npy_bytes(32, 32, &small(32));
    let good_gsf = gsf_bytes(32, 32, &small(32), 0.32, 0.32);
    let mut nan = small(32);
    nan[5 * 32 + 7] = f64::NAN;
    // 16-bit grey PNG and single-channel EXR, written with the image and exr crates.
    let png = {
        let img = image::ImageBuffer::<image::Luma<u16>, _>::from_fn(32, 32, |x, y| {
            let (x, y) = (x as f64 / 32.0, y as f64 / 32.0);
            image::Luma([(30000.0 + 8000.0 * ((6.3 * x).sin() + (12.6 * y).cos())) as u16])
        });
        let mut v = std::io::Cursor::new(Vec::new());
        img.write_to(&mut v, image::ImageFormat::Png).unwrap();
        v.into_inner()
    };
    let exr = |values: &[f64]| {
        use exr::prelude::*;
        let vals: Vec<f32> = values.iter().map(|&v| v as f32).collect();
        let ch = SpecificChannels::build()
            .with_channel("Z")
            .with_pixel_fn(|p: Vec2<usize>| (vals[p.1 * 32 + p.0],));
        let image = Image::from_channels((32, 32), ch);
        let mut v = std::io::Cursor::new(Vec::new());
        image.write().to_buffered(&mut v).unwrap();
        v.into_inner()
    };
    let good_exr = exr(&small(32));
    let cases: Vec<(&str, Vec<u8>, String, &str)> = vec![
        // (file, bytes, extra scene keys, what the message must say)
        (
            "a.gsf",
            good_gsf[..good_gsf.len() - 10].to_vec(),
            String::new(),
            "truncated",
        ),
        (
            "b.gsf",
            b"Gwyddion Field 2.0\nXRes = 2\n\0\0".to_vec(),
            String::new(),
            "Gwyddion Simple Field",
        ),
        (
            "c.gsf",
            gsf_bytes(32, 32, &nan, 0.32, 0.32),
            String::new(),
            "NaN",
        ),
        (
            "d.gsf",
            b"Gwyddion Simple Field 1.0\nXRes = 0\nYRes = 4\n\0\0\0".to_vec(),
            String::new(),
            "XRes",
        ),
        (
            "a.npy",
            good_npy[..good_npy.len() - 8].to_vec(),
            px.into(),
            "truncated",
        ),
        (
            "b.npy",
            b"\x92NUMPY not really".to_vec(),
            px.into(),
            "NUMPY",
        ),
        ("c.npy", npy_bytes(32, 32, &nan), px.into(), "NaN"),
        ("d.npy", npy_bytes(0, 5, &[]), px.into(), "0"),
        (
            "a.exr",
            good_exr[..good_exr.len() / 2].to_vec(),
            px.into(),
            "",
        ),
        ("b.exr", b"not an exr file at all".to_vec(), px.into(), ""),
        ("c.exr", exr(&nan), px.into(), "NaN"),
        (
            "a.png",
            png[..png.len() / 2].to_vec(),
            format!("{px}z_scale = 1e-6\n"),
            "",
        ),
        (
            "b.png",
            b"\x89PNX\r\n\x1a\nnope".to_vec(),
            format!("{px}z_scale = 1e-6\n"),
            "",
        ),
        (
            "a.txt",
            b"1 2 3\n4 5\n7 8 9\n".to_vec(),
            px.into(),
            "line 2",
        ),
        ("b.txt", b"# only a comment\n".to_vec(), px.into(), ""),
        (
            "c.txt",
            b"1 2 3\n4 nan 6\n7 8 9\n".to_vec(),
            px.into(),
            "NaN",
        ),
        // Scale problems: a pitch that makes the slopes absurd; a PNG without its height unit;
        // a pixel size beside a file that carries its own.
        (
            "e.npy",
            good_npy.clone(),
            "pixel_size = 1e-9\n".into(),
            "alpha_x",
        ),
        (
            "f.npy",
            good_npy.clone(),
            String::new(),
            "surface.pixel_size",
        ),
        ("c.png", png.clone(), px.into(), "surface.z_scale"),
        ("e.gsf", good_gsf.clone(), px.into(), "surface.pixel_size"),
    ];
    for (file, bytes, extra, says) in &cases {
        let (code, err) = run_cli(d, file, bytes, extra);
        assert_eq!(code, 2, "{file}: exit {code}, {err}");
        assert!(
            err.contains(file) && err.contains(says),
            "{file}: the message should name the file and say {says:?}: {err}"
        );
    }
    // fill_nan = true fills the missing pixel, and the run goes through.
    let (code, err) = run_cli(
        d,
        "c.npy",
        &npy_bytes(32, 32, &nan),
        "pixel_size = 0.01\nfill_nan = true\n",
    );
    assert_eq!(code, 0, "{err}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("out/run.json")).unwrap()).unwrap();
    assert_eq!(json["surface"]["heightmap"]["nan_filled"], 1);
    // And the valid files of every format run.
    for (file, bytes, extra) in [
        ("ok.gsf", good_gsf.clone(), String::new()),
        ("ok.exr", good_exr.clone(), px.to_owned()),
        ("ok.png", png.clone(), format!("{px}z_scale = 1e-5\n")),
        (
            "ok.txt",
            b"0 0.001 0.002 0.001\n0.001 0.003 0.001 0\n0 0.002 0.004 0.002\n0.002 0.001 0 0.001\n"
                .to_vec(),
            px.to_owned(),
        ),
    ] {
        let (code, err) = run_cli(d, file, &bytes, &extra);
        assert_eq!(code, 0, "{file}: {err}");
    }
}

#[test]
fn heightmap_keys_are_checked_with_the_field_named() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("m.npy"), npy_bytes(32, 32, &small(32))).unwrap();
    for (extra, field, says) in [
        (
            "alpha = 0.3\n",
            "surface.alpha",
            "not with surface.heightmap",
        ),
        (
            "spectrum = \"exponential\"\n",
            "surface.spectrum",
            "not with",
        ),
        ("periodize = \"tile\"\n", "surface.periodize", "mirror"),
        ("detrend = \"cubic\"\n", "surface.detrend", "quadratic"),
        ("pixel_size = -1\n", "surface.pixel_size", "> 0"),
    ] {
        let p = dir.path().join("s.toml");
        std::fs::write(
            &p,
            format!("[surface]\nheightmap = \"m.npy\"\npixel_size = 0.01\n{extra}")
                .replace("pixel_size = 0.01\npixel_size = -1", "pixel_size = -1"),
        )
        .unwrap();
        let e = Scene::load(&p).unwrap_err().to_string();
        assert!(e.contains(field) && e.contains(says), "{extra}: {e}");
    }
    let e = Scene::from_toml_str("[surface]\nalpha = 0.3\nperiodize = \"mirror\"\n", "<t>")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("surface.periodize") && e.contains("only with surface.heightmap"),
        "{e}"
    );
}

#[test]
fn a_traced_map_has_its_own_alpha_and_sweep_says_so() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("m.npy"), npy_bytes(32, 32, &small(32))).unwrap();
    let scene = "[surface]\nheightmap = \"m.npy\"\npixel_size = 0.01\nperiodize = \"mirror\"\n\
                 points = 1024\n[beam]\nrays = 2000\ntheta_i_deg = [30]\n";
    std::fs::write(dir.path().join("s.toml"), scene).unwrap();
    let (code, _, err) = common::microsurf(
        &["sweep", "s.toml", "--alphas", "0.1,0.2", "--out", "sw"],
        dir.path(),
    );
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("--alphas") && err.contains("spectrum"),
        "{err}"
    );
    assert!(!dir.path().join("sw").exists());
}

#[test]
fn a_traced_maps_field_axis_is_its_slopes_axis() {
    // An anisotropic field turned by 25°, written as a map and traced: the map's principal
    // slope axis (central differences) and the mesh's agree, both near the turn.
    let dir = tempfile::tempdir().unwrap();
    let synth = "seed = 4\n[surface]\nalpha_x = 0.5\nalpha_y = 0.2\norientation_deg = 25\n\
                 points = 65536\n";
    let scene = Scene::from_toml_str(synth, "<test>").unwrap();
    write_field(scene.surface(), 4, 0, 1024, &dir.path().join("t.npy")).unwrap();
    let text = format!(
        "seed = 4\n[surface]\nheightmap = \"t.npy\"\npixel_size = 0.0009765625\nperiodize = \
         \"periodic\"\ndetrend = \"none\"\npoints = 65536\n{TAIL}"
    );
    let out = run(&text, dir.path());
    let s = out.ensemble.surface();
    let field = s.orientation_deg_field.unwrap();
    let mesh = s.orientation_deg_measured.unwrap();
    let map = s.heightmap.as_ref().unwrap().principal_axis_deg;
    // The same moments, but the map's axis averages over the pixels with both differences,
    // its α's over every row or column: they differ in the edge pixels only.
    assert!((field - map).abs() < 0.01, "field {field}, map {map}");
    assert!((field - mesh).abs() < 0.5, "field {field}, mesh {mesh}");
    assert!((field - 25.0).abs() < 5.0, "{field}");
}
