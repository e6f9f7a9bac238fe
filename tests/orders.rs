//! `table.orders`: the tables of the paths that left after exactly 1, 2 and ≥ 3 bounces add up
//! to the total table (to rounding: each is its own f64 sum of the same paths' weights), the
//! total table is the same bytes with or without them, merged shards give the same files, and
//! orders.csv reads back and writes again byte for byte.

mod common;

use microsurf::io::{csv, read::read_run_dir};
use microsurf::report::RunReport;
use microsurf::run::pipeline::{no_progress, simulate};
use microsurf::scene::Scene;
use microsurf::table::ORDERS;

fn scene(facet: &str, orders: bool, realizations: usize) -> Scene {
    Scene::from_toml_str(
        &format!(
            "seed = 5\n[surface]\nalpha = 0.9\npoints = 16384\nrealizations = \
             {realizations}\n[material]\nfacet = \"{facet}\"\nchannels = [\"r\", \"g\"]\n\
             reflectance = [1.0, 0.6]\n[effects]\nmax_bounces = 16\n[beam]\nrays = 150000\n\
             theta_i_deg = [0, 60]\n[table]\ntheta_bins = 9\nphi_bins = 12\norders = {orders}\n"
        ),
        "<test>",
    )
    .unwrap()
}

fn run(s: &Scene) -> RunReport {
    simulate(s, &no_progress).unwrap().report
}

/// |a − b| within the rounding of a batch's f64 sums: at most 524 288 terms each, so a relative
/// error below 4 · 524 288 · 2⁻⁵² ≈ 4.7e-10 (the bound orders.csv's reader allows).
fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 4.7e-10 * a.abs().max(b.abs())
}

#[test]
fn orders_add_up_to_the_total_and_leave_it_unchanged() {
    for facet in ["mirror", "lambertian"] {
        for realizations in [1, 3] {
            let plain = run(&scene(facet, false, realizations));
            let split = run(&scene(facet, true, realizations));
            assert!(plain.orders.is_empty());
            // The total is the run without orders, bit for bit.
            assert_eq!(
                plain.incidents, split.incidents,
                "{facet}, R = {realizations}"
            );
            assert_eq!(split.orders.len(), split.incidents.len());
            for (total, by) in split.incidents.iter().zip(&split.orders) {
                assert_eq!(by.len(), ORDERS);
                let bins = total.tally.rays.len();
                let mut seen = [0.0f64; ORDERS];
                for bin in 0..bins {
                    for c in 0..2 {
                        let parts: f64 = by.iter().map(|o| o.brdf(bin, c)).sum();
                        assert!(
                            close(parts, total.brdf(bin, c)),
                            "{facet}: bin {bin} ch {c}: {parts} vs {}",
                            total.brdf(bin, c)
                        );
                        for (k, o) in by.iter().enumerate() {
                            assert!(o.brdf(bin, c) >= 0.0 && o.stderr(bin, c) >= 0.0);
                            seen[k] += o.brdf(bin, c);
                        }
                    }
                }
                // Rough surfaces scatter in every order, so each table has energy.
                assert!(seen.iter().all(|&e| e > 0.0), "{facet}: {seen:?}");
                let albedo = total.albedo();
                for c in 0..2 {
                    let parts: f64 = by.iter().map(|o| o.albedo()[c]).sum();
                    assert!(
                        close(parts, albedo[c]),
                        "{facet}: albedo {parts} vs {albedo:?}"
                    );
                }
                // Order 1's energy in the first channel is albedo_by_bounce's first entry.
                assert!(close(by[0].albedo()[0], total.albedo_by_bounce()[0]));
                let beyond: f64 = total.albedo_by_bounce()[2..].iter().sum();
                assert!(close(by[2].albedo()[0], beyond), "{beyond}");
                // Channel g is channel r scaled by 0.6 per bounce: order k by 0.6^k exactly for
                // orders 1 and 2 (to rounding).
                for (k, o) in by.iter().take(2).enumerate() {
                    let (r, g) = (o.albedo()[0], o.albedo()[1]);
                    if realizations == 1 {
                        assert!(close(g, r * 0.6f64.powi(k as i32 + 1)), "{k}");
                    }
                }
            }
        }
    }
}

#[test]
fn orders_csv_reads_back_and_writes_the_same_bytes() {
    let dir = tempfile::tempdir().unwrap();
    let toml = microsurf::scene::Scene::to_toml_string(&scene("mirror", true, 1));
    std::fs::write(dir.path().join("s.toml"), toml).unwrap();
    let (code, _, err) =
        common::microsurf(&["run", "s.toml", "--out", "r", "--no-plots"], dir.path());
    assert_eq!(code, 0, "{err}");
    let out = dir.path().join("r");
    let table = read_run_dir(&out).unwrap();
    assert_eq!(table.orders.len(), 2);
    let mut again = Vec::new();
    csv::write_orders(&table, &mut again).unwrap();
    assert_eq!(again, std::fs::read(out.join("orders.csv")).unwrap());
    // Two shards merged give the same files.
    for k in ["0/2", "1/2"] {
        let to = format!("sh{}", &k[..1]);
        let (code, _, err) = common::microsurf(
            &["run", "s.toml", "--shard", k, "--out", &to, "--quiet"],
            dir.path(),
        );
        assert_eq!(code, 0, "{err}");
    }
    let (code, _, err) = common::microsurf(
        &["merge", "sh0", "sh1", "--out", "m", "--no-plots"],
        dir.path(),
    );
    assert_eq!(code, 0, "{err}");
    for f in ["orders.csv", "table.csv"] {
        assert_eq!(
            std::fs::read(dir.path().join("m").join(f)).unwrap(),
            std::fs::read(out.join(f)).unwrap(),
            "{f}"
        );
    }
    let text = String::from_utf8(again).unwrap();
    assert_eq!(text.lines().next(), Some(csv::ORDERS_HEADER));
    // A table with orders is compared with the Smith microsurface walk, total and per order.
    let compare_csv = std::fs::read_to_string(out.join("compare.csv")).unwrap();
    for model in [
        "smith-walk",
        "smith-walk-order-1",
        "smith-walk-order-2",
        "smith-walk-order-3+",
    ] {
        assert_eq!(
            compare_csv.matches(&format!(",{model},")).count(),
            3,
            "{model}: {compare_csv}"
        );
    }
    assert_eq!(text.lines().count(), 1 + 2 * ORDERS * 9 * 12 * 2);

    // A changed value is caught by the sum against table.csv.
    let p = out.join("orders.csv");
    let lines: Vec<String> = text.lines().map(String::from).collect();
    let k = lines
        .iter()
        .position(|l| !l.ends_with(",0,0,0") && l.contains(",1,r,"))
        .unwrap();
    let mut f: Vec<String> = lines[k].split(',').map(String::from).collect();
    let v: f64 = f[8].parse().unwrap();
    f[8] = format!("{}", v * 1.5);
    let mut changed = lines.clone();
    changed[k] = f.join(",");
    std::fs::write(&p, changed.join("\n") + "\n").unwrap();
    let e = read_run_dir(&out).unwrap_err().to_string();
    assert!(e.contains("orders.csv") && e.contains("add up to"), "{e}");

    // A missing file is named.
    std::fs::remove_file(&p).unwrap();
    let e = read_run_dir(&out).unwrap_err().to_string();
    assert!(e.contains("orders.csv") && e.contains("missing"), "{e}");
}

#[test]
fn orders_do_not_depend_on_the_thread_count() {
    let s = scene("lambertian", true, 1);
    let with = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| run(&s))
    };
    let (a, b) = (with(1), with(2));
    assert_eq!(a.incidents, b.incidents);
    assert_eq!(a.orders, b.orders);
}
