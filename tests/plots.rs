//! The pictures mean something: sizes follow the layout, a mirror's lobe peaks at the mirror
//! angle, a rough lobe is wider than a glossy one, a sphere lit from the viewer is brightest in
//! the middle, the hemisphere map is brightest at the mirror direction, and a run directory
//! read back from disk draws the same pictures (or fails naming what is wrong).

mod common;
use common::microsurf;

use glam::DVec3;
use microsurf::io::read::read_run_dir;
use microsurf::plot::hemisphere::{disk_geometry, hemisphere_size};
use microsurf::plot::lobes::lobes_size;
use microsurf::plot::spheres::spheres_size;
use microsurf::plot::{self, Light, NamedBrdf, PlotOptions, SphereLights, TableBrdf};
use microsurf::report::RunReport;
use microsurf::report::RunTable;
use microsurf::run::pipeline::{RunOptions, run};
use std::path::Path;

/// A small run: `points` jittered points at α = `alpha`, up to 8 bounces, θi in `thetas`.
fn small_run(alpha: f64, thetas: &[f64], rays: u64, bins: (usize, usize)) -> RunReport {
    let scene = common::scene(
        common::spec(alpha, 4096),
        common::effects(true, true, 8),
        thetas,
        rays,
        bins,
    );
    let opts = RunOptions { threads: None };
    run(&scene, &opts).unwrap().report
}

fn png(path: &Path) -> image::RgbImage {
    image::open(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .to_rgb8()
}

#[test]
fn pictures_have_their_layout_sizes_and_read_back_identically() {
    let report = small_run(0.3, &[0.0, 45.0], 20_000, (18, 36));
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    microsurf::io::write_run_dir(&report, None, &out).unwrap();
    let lambert = NamedBrdf::new("Lambert", |_: DVec3, _: DVec3| 1.0 / std::f64::consts::PI);
    let opts = PlotOptions {
        models: vec![lambert],
        ..PlotOptions::default()
    };
    let written = plot::plot_run(&report, &out, &opts).unwrap();
    let names: Vec<String> = written
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names, plot::PICTURES);
    assert_eq!(png(&written[0]).dimensions(), lobes_size(2));
    assert_eq!(png(&written[2]).dimensions(), hemisphere_size(2));
    assert_eq!(
        png(&written[4]).dimensions(),
        spheres_size(2, &SphereLights::default())
    );
    // No temporary files are left beside the pictures.
    let mut files: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    files.sort();
    assert_eq!(
        files,
        [
            ".microsurf",
            "hemisphere.png",
            "hemisphere.svg",
            "lobes.png",
            "lobes.svg",
            "run.json",
            "spheres.png",
            "spheres.svg",
            "table.csv",
            "table.exr"
        ]
    );

    // From disk: the same table, so byte-identical pictures.
    let table = read_run_dir(&out).unwrap();
    assert_eq!(table, RunTable::from_report(&report));
    let before: Vec<Vec<u8>> = written.iter().map(|p| std::fs::read(p).unwrap()).collect();
    let again = plot::plot_table(&table, &out, &opts).unwrap();
    for (p, b) in again.iter().zip(&before) {
        assert!(std::fs::read(p).unwrap() == *b, "{} differs", p.display());
    }
}

#[test]
fn a_mirror_lobe_peaks_at_the_mirror_angle_and_the_map_is_brightest_there() {
    // 5° bins: the mirror direction θo = 32° lies inside the row [30°, 35°).
    let report = small_run(1e-4, &[32.0], 20_000, (18, 36));
    let table = RunTable::from_report(&report);
    let rows = plot::lobe_rows(&table, 0, &[]);
    let peak = rows[0].in_plane.slice.peak().unwrap();
    assert_eq!(peak.theta_deg, 32.5, "{peak:?}");
    assert!(peak.rays > 19_000, "{peak:?}");

    let tmp = tempfile::tempdir().unwrap();
    let paths = plot::plot_table(&table, tmp.path(), &PlotOptions::default()).unwrap();
    let img = png(&paths[2]);
    let ((cx, cy), r) = disk_geometry(0);
    let (x, y) = most_yellow(&img, (cx, cy), r);
    let s = 32f64.to_radians().sin();
    // The mirror direction is at φ = 180°: left of the centre by sin θ.
    let (mx, my) = (cx as f64 - s * r as f64, cy as f64);
    assert!(
        (x as f64 - mx).abs() < 0.1 * r as f64 && (y as f64 - my).abs() < 0.1 * r as f64,
        "brightest at ({x}, {y}), mirror at ({mx}, {my})"
    );
}

/// The pixel of the disk at `centre` (radius `r`) nearest the top of the viridis map (grey
/// pixels, the empty bins, left out).
fn most_yellow(img: &image::RgbImage, (cx, cy): (i32, i32), r: i32) -> (i32, i32) {
    let mut best = (i32::MIN, 0, 0);
    for y in cy - r..cy + r {
        for x in cx - r..cx + r {
            if (x - cx).pow(2) + (y - cy).pow(2) >= (r - 2).pow(2) {
                continue;
            }
            let p = img.get_pixel(x as u32, y as u32).0.map(i32::from);
            // Bins no path left through are painted grey, apart from the colour map (which
            // has no grey), and so are the rings drawn over them.
            if p.iter().max().unwrap() - p.iter().min().unwrap() <= 2 {
                continue;
            }
            // Yellowness r + g - 2b rises monotonically over viridis' upper half and is 0 for
            // the white marks.
            let score = p[0] + p[1] - 2 * p[2];
            if score > best.0 {
                best = (score, x, y);
            }
        }
    }
    (best.1, best.2)
}

#[test]
fn the_glossy_hemisphere_map_is_brightest_at_the_mirror_direction() {
    let report = small_run(0.15, &[30.0], 40_000, (18, 36));
    let tmp = tempfile::tempdir().unwrap();
    let opts = PlotOptions {
        log_hemisphere: false,
        ..PlotOptions::default()
    };
    let paths = plot::plot_run(&report, tmp.path(), &opts).unwrap();
    let img = png(&paths[2]);
    let ((cx, cy), r) = disk_geometry(0);
    let (x, y) = most_yellow(&img, (cx, cy), r);
    let s = 30f64.to_radians().sin();
    let (mx, my) = (cx as f64 - s * r as f64, cy as f64);
    assert!(
        (x as f64 - mx).hypot(y as f64 - my) < 0.2 * r as f64,
        "brightest at ({x}, {y}), mirror at ({mx}, {my})"
    );
}

#[test]
fn a_rough_lobe_is_wider_than_a_glossy_one() {
    let width = |alpha: f64| {
        // Wide φ columns, so the bins near the normal hold enough paths for a stable peak.
        let report = small_run(alpha, &[0.0], 100_000, (18, 12));
        let rows = plot::lobe_rows(&RunTable::from_report(&report), 0, &[]);
        rows[0].in_plane.slice.width_at_half_max().unwrap()
    };
    // At normal incidence the Beckmann lobe's full width at half maximum is about
    // 4·atan(α·√ln 2): 28° for α = 0.15 and 74° for α = 0.4 (rougher still, the peak moves to
    // grazing angles and the lobe is no longer one hump about the normal).
    let (glossy, rough) = (width(0.15), width(0.4));
    assert!(glossy > 15.0 && glossy < 45.0, "glossy {glossy}°");
    assert!(rough > 1.6 * glossy, "rough {rough}° vs glossy {glossy}°");
}

#[test]
fn a_sphere_lit_from_the_viewer_is_brightest_at_the_centre() {
    let report = small_run(0.3, &[0.0, 30.0, 60.0], 20_000, (18, 36));
    let table = RunTable::from_report(&report);
    let simulated = TableBrdf::new(&table, 0).unwrap();
    let lambert = |_: DVec3, _: DVec3| 1.0 / std::f64::consts::PI;
    let mut setup = SphereLights {
        size: 81,
        ..SphereLights::default()
    };
    setup.lights = vec![Light::Directional {
        to_light: setup.viewer,
        irradiance: 1.0,
    }];
    let brdfs: Vec<(&str, &dyn plot::Brdf)> =
        vec![("simulated", &simulated), ("Lambert", &lambert)];
    let tmp = tempfile::tempdir().unwrap();
    let path = tmp.path().join("spheres.png");
    plot::render_spheres("test", &brdfs, &setup, &path).unwrap();
    let img = png(&path);
    assert_eq!(img.dimensions(), spheres_size(2, &setup));
    for row in 0..2u32 {
        // The cell of row `row` (the layout of spheres.rs: 150 px of labels, 88 px of headings,
        // cells of size + 16 px).
        let (x0, y0) = (150u32, 88 + row * (81 + 16));
        let v = |x: u32, y: u32| img.get_pixel(x0 + x, y0 + y).0[0];
        let max = (0..81 * 81).map(|k| v(k % 81, k / 81)).max().unwrap();
        // The centroid of the brightest pixels (a Lambert sphere has a plateau of equal
        // values after 8-bit quantisation).
        let (mut sx, mut sy, mut n) = (0.0, 0.0, 0.0);
        for y in 0..81 {
            for x in 0..81 {
                if v(x, y) + 2 >= max {
                    sx += x as f64;
                    sy += y as f64;
                    n += 1.0;
                }
            }
        }
        let (bx, by) = (sx / n, sy / n);
        assert!(
            (bx - 40.0).hypot(by - 40.0) <= 3.0,
            "row {row}: brightest around ({bx}, {by})"
        );
        assert!(
            max > 100 && v(40, 40) + 2 >= max,
            "row {row}: centre {} of {max}",
            v(40, 40)
        );
        // And it darkens toward the rim.
        assert!(
            v(40, 8) + 10 < max,
            "row {row}: near the rim {} of {max}",
            v(40, 8)
        );
    }
}

#[test]
fn the_cli_draws_by_default_and_plot_fails_clearly_on_a_broken_run() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = tmp.path().join("s.toml");
    std::fs::write(
        &scene,
        "[surface]\nalpha = 0.3\npoints = 2048\ncorrelation_length = 0.1\n\
         [beam]\nrays = 5000\ntheta_i_deg = [0, 40]\n[table]\ntheta_bins = 9\nphi_bins = 18\n",
    )
    .unwrap();
    let s = scene.to_str().unwrap();
    let (code, _, err) = microsurf(&["run", s, "--out", "a"], tmp.path());
    assert_eq!(code, 0, "{err}");
    for f in plot::PICTURES {
        assert!(tmp.path().join("a").join(f).is_file(), "{f} missing");
    }
    let (code, _, err) = microsurf(&["run", s, "--out", "b", "--no-plots"], tmp.path());
    assert_eq!(code, 0, "{err}");
    assert!(!tmp.path().join("b").join("lobes.png").exists());
    let (code, out, err) = microsurf(&["plot", "b", "--log"], tmp.path());
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("lobes.png"), "{out}");
    assert!(tmp.path().join("b").join("spheres.png").is_file());

    // A truncated table.
    let csv = tmp.path().join("b").join("table.csv");
    let text = std::fs::read_to_string(&csv).unwrap();
    std::fs::write(&csv, &text[..text.len() / 2]).unwrap();
    let (code, _, err) = microsurf(&["plot", "b"], tmp.path());
    assert_eq!(code, 2);
    assert!(err.contains("table.csv") && err.contains("line"), "{err}");
    // No run.json.
    std::fs::remove_file(tmp.path().join("b").join("run.json")).unwrap();
    let (code, _, err) = microsurf(&["plot", "b"], tmp.path());
    assert_eq!(code, 2);
    assert!(err.contains("run.json") && err.contains("missing"), "{err}");
    // No directory at all.
    let (code, _, err) = microsurf(&["plot", "nowhere"], tmp.path());
    assert_eq!(code, 2);
    assert!(
        err.contains("nowhere") && err.contains("no such run directory"),
        "{err}"
    );
}

/// A sweep's figure data: five lobes of one small run, four exponents (the lowest at a bound)
/// and one model's fit errors over a noise floor.
fn sweep_data() -> plot::SweepData {
    let table = RunTable::from_report(&small_run(0.3, &[30.0], 5_000, (18, 36)));
    let rows = plot::lobe_rows(&table, 0, &[]);
    let lobe = |alpha: f64| plot::SweepLobe {
        alpha,
        theta_i_deg: 30.0,
        panel: rows[0].in_plane.clone(),
    };
    plot::SweepData {
        lobes: vec![lobe(0.1), lobe(0.2), lobe(0.3), lobe(0.5), lobe(0.8)],
        blinn_phong: [(0.1, 190.0), (0.2, 45.0), (0.3, 19.0), (0.5, 5.5)]
            .map(|(alpha, n)| plot::ExponentPoint {
                alpha,
                n,
                stderr: Some(0.05 * n),
                at_bound: n < 6.0,
            })
            .to_vec(),
        phong: [(0.1, 48.0), (0.2, 11.0), (0.3, 4.9)]
            .map(|(alpha, n)| plot::ExponentPoint {
                alpha,
                n,
                stderr: Some(0.05 * n),
                at_bound: false,
            })
            .to_vec(),
        fit_errors: vec![plot::FitErrors {
            name: "Phong".into(),
            points: vec![(0.1, 0.05), (0.3, 0.1), (0.8, 0.3)],
        }],
        error_label: "RMS relative error".into(),
        noise_floor: vec![(0.1, 0.02), (0.3, 0.03), (0.8, 0.04)],
    }
}

#[test]
fn a_sweep_picture_has_its_layout_size() {
    let data = sweep_data();
    let tmp = tempfile::tempdir().unwrap();
    let path = tmp.path().join("sweep.png");
    let (done, log) = plot::record_text(|| {
        plot::render_sweep("test", &data, &plot::LobeOptions::default(), &path)
    });
    done.unwrap();
    assert_eq!(png(&path).dimensions(), plot::sweep::sweep_size(5));
    assert_inside("sweep.png", &log, plot::sweep::sweep_size(5));
    let (size, texts) = svg_texts(&path.with_extension("svg"));
    assert_eq!(size, plot::sweep::sweep_size(5));
    assert_eq!(texts.len(), log.len());
    assert!(
        texts
            .iter()
            .any(|t| t == "noise floor: a true model's error, from the standard errors"),
        "{texts:?}"
    );
}

#[test]
fn a_gold_run_draws_a_gold_sphere() {
    // Gold reflects red most and blue least: the simulated sphere of an r, g, b run is drawn
    // in those channels, so the mean colour of its lit quarter has r > g > b (each by more
    // than 5 of 255); a one-channel run's sphere is grey.
    let scene = microsurf::scene::Scene::from_toml_str(
        "seed = 2\n[surface]\nalpha = 0.3\npoints = 4096\n[material]\nchannels = [\"r\", \"g\", \
         \"b\"]\nfresnel = \"conductor\"\npreset = \"gold\"\n[beam]\nrays = 20000\n\
         theta_i_deg = [0, 30, 60]\n[table]\ntheta_bins = 18\nphi_bins = 36\n",
        "<test>",
    )
    .unwrap();
    let report = run(&scene, &RunOptions { threads: None }).unwrap().report;
    let tmp = tempfile::tempdir().unwrap();
    let setup = SphereLights::default();
    let mean = |report: &RunReport| {
        let written = plot::plot_run(report, tmp.path(), &PlotOptions::default()).unwrap();
        let img = png(&written[4]);
        // Row 0's first cell (spheres.rs' layout: 150 px of labels, 88 px of headings).
        let (x0, y0, n) = (150u32, 88u32, setup.size);
        // The lit quarter of the sphere's pixels (the rest shows mostly the grey ambient).
        let mut px: Vec<[u8; 3]> = (y0..y0 + n)
            .flat_map(|y| (x0..x0 + n).map(move |x| (x, y)))
            .map(|(x, y)| img.get_pixel(x, y).0)
            .filter(|p| p.iter().any(|&v| v > 20))
            .collect();
        assert!(px.len() > 1000, "the sphere is drawn");
        px.sort_by_key(|p| std::cmp::Reverse(p.iter().map(|&v| v as u32).sum::<u32>()));
        let lit = &px[..px.len() / 4];
        let mut sum = [0.0f64; 3];
        for p in lit {
            for c in 0..3 {
                sum[c] += p[c] as f64;
            }
        }
        sum.map(|s| s / lit.len() as f64)
    };
    let [r, g, b] = mean(&report);
    assert!(
        r > g + 5.0 && g > b + 5.0,
        "gold sphere mean colour {r} {g} {b}"
    );
    let grey = small_run(0.3, &[0.0, 30.0, 60.0], 20_000, (18, 36));
    let [r, g, b] = mean(&grey);
    assert!((r - g).abs() < 0.5 && (g - b).abs() < 0.5, "{r} {g} {b}");
}

/// The size of an SVG document and its text elements' contents, in document order; panics
/// unless the file parses as XML with an `svg` root.
fn svg_texts(path: &Path) -> ((u32, u32), Vec<String>) {
    let src = std::fs::read_to_string(path).unwrap();
    let doc = roxmltree::Document::parse(&src)
        .unwrap_or_else(|e| panic!("{} is not XML: {e}", path.display()));
    let root = doc.root_element();
    assert_eq!(root.tag_name().name(), "svg", "{}", path.display());
    let dim = |a: &str| -> u32 { root.attribute(a).unwrap().parse().unwrap() };
    let texts = root
        .descendants()
        .filter(|n| n.has_tag_name("text"))
        .map(|n| n.text().unwrap_or("").trim().to_string())
        .collect();
    ((dim("width"), dim("height")), texts)
}

/// Every text box lies inside a `w` × `h` canvas.
fn assert_inside(what: &str, boxes: &[plot::TextBox], (w, h): (u32, u32)) {
    for b in boxes {
        let (l, t, r, btm) = b.rect;
        assert!(
            l >= 0 && t >= 0 && r <= w as i32 && btm <= h as i32,
            "{what}: {:?} at {:?} leaves the {w} × {h} canvas",
            b.text,
            b.rect
        );
    }
}

#[test]
fn every_picture_has_an_svg_twin_with_the_same_panels_and_no_text_leaves_the_canvas() {
    // The SVG of each picture is drawn by the same code as its PNG: it parses as XML, has the
    // PNG's size, and holds the same lines of text (panel headings, labels, legends) in the same
    // order; every line of the PNG lies inside its canvas.
    let report = small_run(0.3, &[0.0, 60.0], 20_000, (18, 36));
    let lambert = NamedBrdf::new("Lambert", |_: DVec3, _: DVec3| 1.0 / std::f64::consts::PI);
    let opts = PlotOptions {
        models: vec![lambert],
        ..PlotOptions::default()
    };
    let tmp = tempfile::tempdir().unwrap();
    let (written, log) = plot::record_text(|| plot::plot_run(&report, tmp.path(), &opts).unwrap());
    let mut rest = &log[..];
    for pair in written.chunks(2) {
        let (png_path, svg_path) = (&pair[0], &pair[1]);
        assert_eq!(svg_path.extension().unwrap(), "svg");
        assert_eq!(png_path.with_extension("svg"), *svg_path);
        let (size, texts) = svg_texts(svg_path);
        assert_eq!(size, png(png_path).dimensions(), "{}", svg_path.display());
        assert!(texts.len() <= rest.len(), "{}", svg_path.display());
        let (mine, later) = rest.split_at(texts.len());
        let drawn: Vec<&str> = mine.iter().map(|b| b.text.as_str()).collect();
        assert_eq!(drawn, texts, "{}", svg_path.display());
        assert_inside(&png_path.display().to_string(), mine, size);
        rest = later;
    }
    assert!(rest.is_empty(), "text drawn outside the pictures: {rest:?}");

    // The same panels: two directions, each a plane-of-incidence polar and Cartesian panel and
    // a cross-plane panel in lobes; one disk per direction in hemisphere, as an embedded image.
    let (_, lobes) = svg_texts(&written[1]);
    let count = |texts: &[String], end: &str| texts.iter().filter(|t| t.ends_with(end)).count();
    assert_eq!(count(&lobes, ": plane of incidence"), 4);
    assert_eq!(count(&lobes, ": cross plane"), 2);
    let hemi = std::fs::read_to_string(&written[3]).unwrap();
    let doc = roxmltree::Document::parse(&hemi).unwrap();
    let images = doc
        .descendants()
        .filter(|n| n.has_tag_name("image"))
        .count();
    assert!(images >= 2, "{images} embedded images for two disks");
    let (_, hemi_texts) = svg_texts(&written[3]);
    assert_eq!(
        hemi_texts.iter().filter(|t| t.starts_with("θi = ")).count(),
        2
    );
}

#[test]
fn every_lobe_panel_has_its_legend_and_a_model_never_rescales_it_away_from_the_data() {
    // A near-mirror surface with a model a thousand times above the data, flagged as a
    // degenerate fit: each panel's legend lies in the panel (below its heading, within its
    // row and column), names the flag, and each polar panel's radial range, which its label
    // states, holds the data's maximum and is set by the data, not by the model.
    let report = small_run(0.05, &[0.0, 30.0, 75.0], 20_000, (18, 36));
    let table = RunTable::from_report(&report);
    let peak = plot::lobe_rows(&table, 0, &[])
        .iter()
        .flat_map(|r| [&r.in_plane, &r.cross_plane])
        .flat_map(|p| p.slice.points.iter().map(|q| q.brdf))
        .fold(0.0, f64::max);
    let huge = 1000.0 * peak;
    let models = vec![
        NamedBrdf::new("Lambert", |_: DVec3, _: DVec3| 1.0 / std::f64::consts::PI),
        NamedBrdf::new("Phong", move |_: DVec3, _: DVec3| huge).flagged("at a search bound"),
    ];
    let rows = plot::lobe_rows(&table, 0, &models);
    let tmp = tempfile::tempdir().unwrap();
    let path = tmp.path().join("lobes.png");
    let (done, log) = plot::record_text(|| {
        plot::render_lobes("test", &rows, &plot::LobeOptions::default(), &path)
    });
    done.unwrap();
    let size = png(&path).dimensions();
    assert_inside("lobes.png", &log, size);
    let row_h = (lobes_size(2).1 - lobes_size(1).1) as i32;

    let headings: Vec<&plot::TextBox> = log
        .iter()
        .filter(|b| b.text.ends_with(": plane of incidence") || b.text.ends_with(": cross plane"))
        .collect();
    let legends: Vec<&plot::TextBox> = log
        .iter()
        .filter(|b| b.text == "simulated, ±1 standard error")
        .collect();
    assert_eq!(headings.len(), 9);
    assert_eq!(legends.len(), headings.len(), "one legend per panel");
    let centre = |b: &plot::TextBox| (b.rect.0 + b.rect.2) / 2;
    // Panel columns are at least 400 px wide: a legend in the heading's column starts within
    // 250 px of its centre.
    for h in &headings {
        let mine = legends.iter().filter(|l| {
            (l.rect.0 - centre(h)).abs() < 250 && l.rect.1 > h.rect.3 && l.rect.3 < h.rect.1 + row_h
        });
        assert_eq!(mine.count(), 1, "legend of the panel {:?}", h.text);
    }
    let flagged = log
        .iter()
        .filter(|b| b.text == "Phong (dashed: at a search bound)")
        .count();
    assert_eq!(
        flagged, 9,
        "the flagged fit is named in every panel's legend"
    );

    let ranges: Vec<f64> = log
        .iter()
        .filter_map(|b| {
            b.text
                .strip_prefix("radius: BRDF (1/sr), 0 to ")?
                .strip_suffix(" in this panel")?
                .parse()
                .ok()
        })
        .collect();
    let panels: Vec<&plot::LobePanel> = rows
        .iter()
        .flat_map(|r| [&r.in_plane, &r.cross_plane])
        .collect();
    assert_eq!(
        ranges.len(),
        panels.len(),
        "each polar panel states its range"
    );
    for (hi, p) in ranges.iter().zip(&panels) {
        let max = p.slice.points.iter().map(|q| q.brdf).fold(0.0, f64::max);
        assert!(
            max <= *hi && *hi <= 10.0 * max.max(0.1),
            "range {hi} for data up to {max}"
        );
    }
}

/// Seven runs of a ray-count study, 7 812 to 500 000 rays, 1 µs per ray, against `reference`
/// (every run but the largest has a measured error unless the reference is exact).
fn accuracy_rows(reference: &'static str) -> Vec<plot::accuracy::AccuracyPoint> {
    (0..7)
        .map(|k| {
            let rays = 7812u64 << k;
            plot::accuracy::AccuracyPoint {
                rays,
                trace_s: 1e-6 * rays as f64,
                rel_stderr: 30.0 / (rays as f64).sqrt(),
                ref_error: (k < 6 || reference == "exact").then(|| 35.0 / (rays as f64).sqrt()),
                reference,
                sampling: "independent",
                effects: "scene",
            }
        })
        .collect()
}

#[test]
fn the_accuracy_picture_ticks_in_one_notation_and_says_when_its_reference_is_correlated() {
    // Ray counts tick as 20k / 1M and errors as percentages; each run's tracing time stands in
    // one strip at the top; against the largest run the figure says that the curve is
    // correlated with its reference, and against the exact table it does not.
    let rows = accuracy_rows;
    let tmp = tempfile::tempdir().unwrap();
    for reference in ["largest", "exact"] {
        let path = tmp.path().join(format!("{reference}.png"));
        let (done, log) =
            plot::record_text(|| plot::accuracy::render_accuracy("test", &rows(reference), &path));
        done.unwrap();
        assert_inside(reference, &log, png(&path).dimensions());
        let texts: Vec<&str> = log.iter().map(|b| b.text.as_str()).collect();
        // The SVG twin parses, has the PNG's size and holds the same text.
        let (size, svg) = svg_texts(&path.with_extension("svg"));
        assert_eq!(size, png(&path).dimensions());
        assert_eq!(svg, texts);
        let percent = texts.iter().filter(|t| t.ends_with(" %")).count();
        let counts = texts
            .iter()
            .filter(|t| {
                let n = t.trim_end_matches(['k', 'M']);
                !n.is_empty() && n.parse::<f64>().is_ok()
            })
            .count();
        assert!(percent >= 3 && counts >= 3, "{texts:?}");
        assert!(
            !texts.iter().any(|t| t.contains("e-") || t.contains("1e")),
            "{texts:?}"
        );
        let times: Vec<&plot::TextBox> = log
            .iter()
            .filter(|b| b.text.ends_with(" s") || b.text.ends_with(" ms"))
            .collect();
        assert_eq!(times.len(), 7, "{texts:?}");
        assert!(times.iter().all(|b| b.rect.1 == times[0].rect.1));
        for w in times.windows(2) {
            assert!(w[0].rect.2 < w[1].rect.0, "{:?} overlaps {:?}", w[0], w[1]);
        }
        let note = texts.iter().any(|t| t.contains("correlated"));
        assert_eq!(note, reference == "largest", "{texts:?}");
    }
}

#[test]
fn panel_figures_are_a_column_wide_with_text_of_at_least_8_pt() {
    // plot --panels: every lobe panel as its own figure, PANEL_W pixels wide. Set a column
    // wide (3.33 in = 240 pt, the narrowest common column), its smallest text must be ≥ 8 pt:
    // a text box's height is DejaVu Sans's ascent + descent, 2384/2048 em.
    let report = small_run(0.3, &[0.0, 45.0], 20_000, (18, 36));
    let flagged = NamedBrdf::new("Phong, whole-table fit", |_: DVec3, _: DVec3| 0.2)
        .flagged("kd-plus-ks-above-1");
    let opts = PlotOptions {
        models: vec![flagged],
        panels: true,
        ..PlotOptions::default()
    };
    let tmp = tempfile::tempdir().unwrap();
    let (written, log) = plot::record_text(|| {
        plot::plot_table(&RunTable::from_report(&report), tmp.path(), &opts).unwrap()
    });
    let panels: Vec<&std::path::PathBuf> = written[plot::PICTURES.len()..].iter().collect();
    let mut expected: Vec<String> = report
        .incidents
        .iter()
        .flat_map(|i| plot::lobes::lobe_panel_names(i.incident))
        .chain(
            report
                .incidents
                .iter()
                .map(|i| plot::hemisphere::hemisphere_panel_name(i.incident)),
        )
        .flat_map(|n| plot::figure_files(&n))
        .collect();
    let mut names: Vec<String> = panels
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names.len(), 16);
    names.sort();
    expected.sort();
    assert_eq!(names, expected);
    // The panels' text is the log's tail, after the three full figures'. Lobe panels come
    // first, then hemisphere panels, as written.
    let full: usize = written[..plot::PICTURES.len()]
        .iter()
        .filter(|p| p.extension().unwrap() == "svg")
        .map(|p| svg_texts(p).1.len())
        .sum();
    let mut rest = &log[full..];
    for pair in panels.chunks(2) {
        let (size, texts) = svg_texts(pair[1]);
        assert_eq!(size, png(pair[0]).dimensions());
        assert_eq!(size.0, plot::lobes::PANEL_W);
        assert_eq!(size.0, plot::hemisphere::HEMI_PANEL_W);
        let (mine, later) = rest.split_at(texts.len());
        assert_inside(&pair[0].display().to_string(), mine, size);
        for b in mine {
            let em_px = (b.rect.3 - b.rect.1) as f64 * 2048.0 / 2384.0;
            let pt = em_px * 240.0 / size.0 as f64;
            assert!(
                pt >= 8.0,
                "{}: {:?} is {pt:.2} pt",
                pair[0].display(),
                b.text
            );
        }
        // A lobe panel's flagged fit has its legend entry, wrapped onto lines of its own where
        // it is too wide; a hemisphere panel has its colour bar's unit.
        let all: Vec<&str> = mine.iter().map(|b| b.text.as_str()).collect();
        let name = pair[0].file_name().unwrap().to_string_lossy();
        if name.starts_with("panel-lobes-") {
            assert!(
                all.join(" ")
                    .contains("Phong, whole-table fit (dashed: kd-plus-ks-above-1)"),
                "{all:?}"
            );
        } else {
            assert!(all.contains(&"1/sr (log)"), "{all:?}");
        }
        rest = later;
    }
    assert!(rest.is_empty());
    // They belong to the run directory: a later run into it replaces them.
    let out = tmp.path().join("run");
    microsurf::io::write_run_dir(&report, None, &out).unwrap();
    plot::plot_table(&RunTable::from_report(&report), &out, &opts).unwrap();
    microsurf::io::write_run_dir(&report, None, &out).unwrap();
}

/// One α's albedo gaps at θi = 0°, 30°, 60° and 80°, growing with `scale`.
fn gap_series(alpha: f64, scale: f64) -> plot::smith::GapSeries {
    plot::smith::GapSeries {
        label: format!("α = {alpha}"),
        theta: vec![0.0, 30.0, 60.0, 80.0],
        gap: vec![0.0, 0.001 * scale, 0.004 * scale, 0.02 * scale],
        stderr: vec![0.0005; 4],
    }
}

#[test]
fn the_smith_and_overlay_pictures_name_every_series_and_keep_their_text_on_the_canvas() {
    // smith.png: two panels, each with a legend naming every α and the zero line; the overlay
    // figure: a legend naming every run. Every text inside the canvas, the SVG's the same.
    let series = gap_series;
    let tmp = tempfile::tempdir().unwrap();
    let path = tmp.path().join("smith.png");
    let (done, log) = plot::record_text(|| {
        plot::smith::render_smith(
            "test",
            &[series(0.1, 1.0), series(0.3, 2.0)],
            &[series(0.1, -1.0), series(0.3, -2.0)],
            &path,
        )
    });
    done.unwrap();
    assert_inside("smith.png", &log, plot::smith::SIZE);
    let count = |t: &str| log.iter().filter(|b| b.text == t).count();
    assert_eq!(
        (count("α = 0.1"), count("α = 0.3"), count("no gap")),
        (2, 2, 2)
    );
    let (size, texts) = svg_texts(&path.with_extension("svg"));
    assert_eq!(size, plot::smith::SIZE);
    assert_eq!(
        texts,
        log.iter().map(|b| b.text.clone()).collect::<Vec<_>>()
    );

    let a = RunTable::from_report(&small_run(0.2, &[0.0, 45.0], 5_000, (18, 36)));
    let b = RunTable::from_report(&small_run(0.5, &[45.0], 5_000, (18, 36)));
    let panels = plot::overlay::overlay_panels(&[("glossy".into(), &a), ("rough".into(), &b)]);
    let path = tmp.path().join("overlay.png");
    let (done, log) = plot::record_text(|| plot::overlay::render_overlay("test", &panels, &path));
    done.unwrap();
    let (size, texts) = svg_texts(&path.with_extension("svg"));
    assert_eq!(size, png(&path).dimensions());
    assert_inside("overlay.png", &log, size);
    assert_eq!(texts.len(), log.len());
    assert!(texts.iter().any(|t| t == "glossy") && texts.iter().any(|t| t == "rough"));
}

#[test]
fn a_shared_lobe_scale_is_one_per_column_and_holds_every_row() {
    // With `shared`, every plane-of-incidence panel states one range and every cross-plane
    // panel another; each holds the largest value of its column, so no row's data is cut, and
    // the cross planes' range is below the planes of incidence (θi = 0°, 30°, 75°, seed 7).
    let report = small_run(0.2, &[0.0, 30.0, 75.0], 20_000, (18, 36));
    let table = RunTable::from_report(&report);
    let rows = plot::lobe_rows(&table, 0, &[]);
    let tmp = tempfile::tempdir().unwrap();
    let path = tmp.path().join("lobes.png");
    let opts = plot::LobeOptions {
        shared: true,
        ..plot::LobeOptions::default()
    };
    let (done, log) = plot::record_text(|| plot::render_lobes("test", &rows, &opts, &path));
    done.unwrap();
    assert_inside("lobes.png", &log, png(&path).dimensions());
    let ranges: Vec<f64> = log
        .iter()
        .filter_map(|b| {
            b.text
                .strip_prefix("radius: BRDF (1/sr), 0 to ")?
                .strip_suffix(" in every panel of this column")?
                .parse()
                .ok()
        })
        .collect();
    assert_eq!(
        ranges.len(),
        6,
        "each polar panel states the column's range"
    );
    let max = |pick: fn(&plot::LobeRow) -> &plot::LobePanel| {
        rows.iter()
            .flat_map(|r| pick(r).slice.points.iter().map(|q| q.brdf))
            .fold(0.0, f64::max)
    };
    let (plane, cross) = (max(|r| &r.in_plane), max(|r| &r.cross_plane));
    // Panels are drawn row by row: plane, cross, plane, cross, …
    for (k, hi) in ranges.iter().enumerate() {
        let (first, m) = if k % 2 == 0 {
            (ranges[0], plane)
        } else {
            (ranges[1], cross)
        };
        assert_eq!(*hi, first, "one range per column: {ranges:?}");
        assert!(
            m <= *hi && *hi <= 10.0 * m,
            "range {hi} for a column up to {m}"
        );
    }
    assert!(ranges[1] < ranges[0], "cross planes {ranges:?}");
    // Without `shared` the rows' ranges differ (the grazing row's peak is far above).
    let (done, log) = plot::record_text(|| {
        plot::render_lobes("test", &rows, &plot::LobeOptions::default(), &path)
    });
    done.unwrap();
    let own: Vec<&str> = log
        .iter()
        .filter(|b| b.text.ends_with(" in this panel"))
        .map(|b| b.text.as_str())
        .collect();
    assert_eq!(own.len(), 6);
    assert!(own.iter().any(|t| *t != own[0]), "{own:?}");
}

/// Two text boxes share pixels.
fn overlap(a: &plot::TextBox, b: &plot::TextBox) -> bool {
    a.rect.0 < b.rect.2 && b.rect.0 < a.rect.2 && a.rect.1 < b.rect.3 && b.rect.1 < a.rect.3
}

#[test]
fn every_study_figure_has_column_panels_with_their_legends_and_text_of_at_least_8_pt() {
    // --panels of sweep, accuracy, smith and overlay: each panel of sweep.png, orders.png,
    // retro.png, accuracy.png, smith.png and the overlay figure as a figure of its own,
    // COLUMN_W pixels wide. Set a column wide (240 pt) its smallest text is ≥ 8 pt (a box's
    // height is DejaVu Sans's ascent + descent, 2384/2048 em); no text leaves the canvas or
    // covers another; the SVG twin has the PNG's size and the same text; and the legend the
    // full figure draws in a corner (or, for orders, above the panels) is there in full,
    // under the frame.
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let sweep = sweep_data();
    let point = |alpha: f64, value: f64| plot::orders::Point {
        alpha,
        value,
        stderr: 0.01,
    };
    let order_series = |name: &str, scale: f64| plot::OrderSeries {
        name: name.into(),
        simulated: vec![point(0.1, 0.9 * scale), point(0.5, 0.7 * scale)],
        walk: vec![point(0.1, 0.88 * scale), point(0.5, 0.72 * scale)],
    };
    let orders = ["θi = 0°", "θi = 70°"].map(|h| plot::OrderPanel {
        heading: h.into(),
        series: vec![order_series("order 1", 1.0), order_series("order 2", 0.2)],
    });
    let text = plot::FigureText {
        title: "test",
        ylabel: "albedo of the order",
        reference: "Smith microsurface walk",
    };
    let accuracy: Vec<_> = ["full", "ndf-only"]
        .iter()
        .flat_map(|set| {
            accuracy_rows("largest").into_iter().map(|mut r| {
                r.effects = set;
                r
            })
        })
        .collect();
    let (correlated, separable) = (
        [gap_series(0.1, 1.0), gap_series(0.3, 2.0)],
        [gap_series(0.1, -1.0), gap_series(0.3, -2.0)],
    );
    let a = RunTable::from_report(&small_run(0.2, &[0.0, 45.0], 5_000, (18, 36)));
    let b = RunTable::from_report(&small_run(0.5, &[45.0], 5_000, (18, 36)));
    let overlay = plot::overlay::overlay_panels(&[("glossy".into(), &a), ("rough".into(), &b)]);
    let spectra = dir.join("spectra.png");
    let (written, log) = plot::record_text(|| -> microsurf::Result<Vec<std::path::PathBuf>> {
        let mut w = plot::sweep::render_sweep_panels(&sweep, &plot::LobeOptions::default(), dir)?;
        w.extend(plot::orders::render_order_panels(
            text, &orders, "orders", dir,
        )?);
        w.extend(plot::accuracy::render_accuracy_panels(&accuracy, dir)?);
        w.extend(plot::smith::render_smith_panels(
            &correlated,
            &separable,
            dir,
        )?);
        w.extend(plot::overlay::render_overlay_panels(&spectra, &overlay)?);
        Ok(w)
    });
    let written = written.unwrap();
    let mut names: Vec<String> = written
        .iter()
        .step_by(2)
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    let mut expected: Vec<String> = plot::sweep::sweep_panel_names(&sweep);
    expected.extend(plot::orders::order_panel_names("orders", 2));
    expected.extend(plot::accuracy::accuracy_panel_names(&accuracy));
    expected.extend(plot::smith::smith_panel_names());
    expected.extend(["panel-spectra-ti45.png".to_string()]);
    assert_eq!(names.len(), 5 + 2 + 2 + 2 + 2 + 1);
    assert_eq!(names[5..], expected[5..]);
    names.sort();
    names.dedup();
    assert_eq!(names.len(), 14, "every panel has a file of its own");

    // What each figure's legend must hold, by the start of its file name.
    let legends: [(&str, Vec<&str>); 7] = [
        ("panel-sweep-a", vec!["simulated, ±1 standard error"]),
        (
            "panel-sweep-exponents",
            vec![
                "Blinn-Phong fit, ±1 s.e.",
                "n = 2/α² − 2 (Walter et al.)",
                "Phong fit, ±1 s.e.",
                "n = (2/α² − 2)/4 (Phong's, same peak curvature at θi = 0)",
                "hollow: at a search bound",
            ],
        ),
        (
            "panel-sweep-errors",
            vec![
                "Phong",
                "noise floor: a true model's error, from the standard errors",
            ],
        ),
        (
            "panel-orders-",
            vec![
                "simulated (±1 s.e.)",
                "Smith microsurface walk",
                "order 1",
                "order 2",
            ],
        ),
        (
            "panel-accuracy-",
            vec![
                "standard error (energy-weighted)",
                "error against the largest run (correlated, see below)",
                "1/√N through the smallest run",
                "in expectation the true error times √(1 − N / N_ref).",
            ],
        ),
        ("panel-smith-", vec!["α = 0.1", "α = 0.3", "no gap"]),
        (
            "panel-spectra-",
            vec!["glossy", "rough", "light (−θi) and mirror (+θi) dashed"],
        ),
    ];
    let mut rest = &log[..];
    for pair in written.chunks(2) {
        let name = pair[0].file_name().unwrap().to_string_lossy().into_owned();
        let (size, texts) = svg_texts(&pair[1]);
        assert_eq!(size, png(&pair[0]).dimensions(), "{name}");
        assert_eq!(size.0, plot::COLUMN_W, "{name}");
        let (mine, later) = rest.split_at(texts.len());
        let drawn: Vec<&str> = mine.iter().map(|b| b.text.as_str()).collect();
        assert_eq!(drawn, texts, "{name}");
        assert_inside(&name, mine, size);
        for b in mine {
            let em_px = (b.rect.3 - b.rect.1) as f64 * 2048.0 / 2384.0;
            let pt = em_px * 240.0 / size.0 as f64;
            assert!(pt >= 8.0, "{name}: {:?} is {pt:.2} pt", b.text);
        }
        for (k, a) in mine.iter().enumerate() {
            for b in &mine[k + 1..] {
                assert!(!overlap(a, b), "{name}: {a:?} covers {b:?}");
            }
        }
        let all = drawn.join(" ");
        let (_, must) = legends
            .iter()
            .find(|(start, _)| name.starts_with(start))
            .unwrap_or_else(|| panic!("{name}"));
        for m in must {
            assert!(all.contains(m), "{name}: no {m:?} in {drawn:?}");
        }
        rest = later;
    }
    assert!(rest.is_empty(), "{rest:?}");
}
