//! The `microsurf` command line.

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use microsurf::pipeline::{self, RunOptions};
use microsurf::plot;
use microsurf::report::RunReport;
use microsurf::scene::Scene;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// microsurf: a virtual gonioreflectometer for rough mirror surfaces.
///
/// With no arguments it runs the embedded default scene into ./microsurf-out.
#[derive(Parser)]
#[command(version, about)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Simulate a scene and write a run directory (run.json, table.csv, table.exr).
    Run {
        /// The scene file (TOML); see the README for every field.
        scene: PathBuf,
        /// Output run directory (replaced if it holds a previous run).
        #[arg(long, default_value = "microsurf-out")]
        out: PathBuf,
        /// Also write the surface mesh as surface.ply.
        #[arg(long)]
        ply: bool,
        /// Worker threads (default: all cores). The result does not depend on it.
        #[arg(long, value_parser = clap::value_parser!(u16).range(1..=1024))]
        threads: Option<u16>,
        /// Do not write the pictures (lobes.png, hemisphere.png, spheres.png).
        #[arg(long)]
        no_plots: bool,
    },
    /// Redraw the pictures of a run directory from its run.json and table.csv.
    Plot {
        /// The run directory.
        run_dir: PathBuf,
        /// Logarithmic lobes (hemisphere maps are logarithmic either way).
        #[arg(long)]
        log: bool,
    },
    /// What accuracy costs in time: run the scene at increasing ray counts (rays/64 … rays)
    /// and write accuracy.csv (wall time, lobe error, albedo error, error against a reference).
    Accuracy {
        /// The scene file (TOML).
        scene: PathBuf,
        /// Output directory for accuracy.csv.
        #[arg(long, default_value = "microsurf-accuracy")]
        out: PathBuf,
        /// Also vary the point count (points/256 … points, at the scene's ray count).
        #[arg(long)]
        points: bool,
        /// Worker threads (default: all cores).
        #[arg(long, value_parser = clap::value_parser!(u16).range(1..=1024))]
        threads: Option<u16>,
    },
    /// Check the scene's surface against theory: NDF, NDF-only oracle, masking, single
    /// scattering, furnace, reciprocity, isotropy. Prints one line per check (name, statistic,
    /// threshold, PASS/FAIL/INFO); exits 0 if every asserted check passes, 1 if one fails.
    /// Only the scene's seed and surface are used: the checks use their own effects, tables
    /// and fixed ray counts (100 000 to 300 000 rays per direction, independent of beam.rays),
    /// so the default scene checks in well under a minute on 2 cores.
    Check {
        /// The scene file (TOML).
        scene: PathBuf,
    },
}

fn main() -> ExitCode {
    match real_main() {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::from(1),
        Err(e) => {
            eprintln!("error: {e}");
            for cause in e.chain().skip(1) {
                eprintln!("  caused by: {cause}");
            }
            ExitCode::from(2)
        }
    }
}

/// Ok(false): a check failed (exit 1).
fn real_main() -> Result<bool> {
    let cli = Cli::parse();
    if let Some(Command::Check { scene }) = &cli.command {
        let s = Scene::load(scene).with_context(|| format!("loading scene {}", scene.display()))?;
        let lines = microsurf::check::run_battery(&s, microsurf::check::Sizes::default())?;
        print!("{}", microsurf::check::format_lines(&lines));
        return Ok(microsurf::check::all_pass(&lines));
    }
    real_main_run(cli).map(|()| true)
}

fn real_main_run(cli: Cli) -> Result<()> {
    match cli.command {
        None => {
            let scene = Scene::default_scene();
            eprintln!(
                "microsurf: no arguments, running the embedded default scene into ./microsurf-out"
            );
            run(&scene, Path::new("microsurf-out"), false, None, true)
        }
        Some(Command::Run {
            scene,
            out,
            ply,
            threads,
            no_plots,
        }) => {
            let s = Scene::load(&scene)
                .with_context(|| format!("loading scene {}", scene.display()))?;
            run(&s, &out, ply, threads.map(usize::from), !no_plots)
        }
        Some(Command::Plot { run_dir, log }) => {
            let table = microsurf::io::read::read_run_dir(&run_dir)?;
            let opts = plot::PlotOptions {
                log_lobes: log,
                ..Default::default()
            };
            for p in plot::plot_table(&table, &run_dir, &opts)? {
                println!("wrote {}", p.display());
            }
            Ok(())
        }
        Some(Command::Accuracy {
            scene,
            out,
            points,
            threads,
        }) => {
            let s = Scene::load(&scene)
                .with_context(|| format!("loading scene {}", scene.display()))?;
            accuracy(&s, &out, points, threads.map(usize::from))
        }
        Some(Command::Check { .. }) => unreachable!("handled in real_main"),
    }
}

fn run(scene: &Scene, out: &Path, ply: bool, threads: Option<usize>, plots: bool) -> Result<()> {
    let opts = RunOptions {
        threads,
        progress: std::io::stderr().is_terminal(),
    };
    let (report, mesh) = pipeline::run(scene, &opts)?;
    microsurf::io::write_run_dir(&report, ply.then_some(&mesh), out)?;
    print_summary(&report, out);
    if plots {
        plot::plot_run(&report, out, &plot::PlotOptions::default())
            .with_context(|| format!("drawing the pictures of {}", out.display()))?;
        println!("wrote {}", plot::PICTURES.join(", "));
    }
    Ok(())
}

fn accuracy(scene: &Scene, out: &Path, points: bool, threads: Option<usize>) -> Result<()> {
    pipeline::check_memory(scene)?;
    let mut b = rayon::ThreadPoolBuilder::new();
    if let Some(n) = threads {
        b = b.num_threads(n);
    }
    let pool = b.build()?;
    let rows = pool.install(|| microsurf::accuracy::study(scene, 7, if points { 5 } else { 0 }))?;
    microsurf::accuracy::write_csv_file(&rows, out)?;
    println!(
        "{:>7} {:>9} {:>11} {:>10} {:>12} {:>14} {:>12}",
        "study", "points", "rays", "trace s", "lobe error", "albedo stderr", "vs reference"
    );
    for r in &rows {
        let e = r
            .ref_error
            .map(|e| format!("{:.3} % ({})", 100.0 * e, r.reference))
            .unwrap_or_else(|| "reference".into());
        println!(
            "{:>7} {:>9} {:>11} {:>10.3} {:>11.3} % {:>14.2e} {:>12}",
            r.study,
            r.points,
            r.rays,
            r.trace_s,
            100.0 * r.rel_stderr,
            r.albedo_stderr,
            e
        );
    }
    println!("wrote {}", out.join("accuracy.csv").display());
    Ok(())
}

fn print_summary(r: &RunReport, out: &Path) {
    let s = &r.surface;
    println!(
        "surface: {} points, {} triangles, alpha requested {:.4}, measured {:.4} (x {:.4}, y {:.4}), {:.1} points per correlation length",
        s.points,
        s.triangles,
        s.alpha_requested,
        s.alpha_measured,
        s.alpha_x_measured,
        s.alpha_y_measured,
        s.points_per_correlation_length
    );
    println!(
        "{:>8} {:>8} {:>24} {:>9} {:>9} {:>9} {:>9}  leaked/invalid",
        "theta_i", "phi_i", "albedo (per channel)", "1 bounce", "2", "3", ">3"
    );
    for inc in &r.incidents {
        let t = &inc.tally;
        let albedo: Vec<String> = t.albedo().iter().map(|a| format!("{a:.4}")).collect();
        let b = t.albedo_by_bounce();
        let get = |i: usize| b.get(i).copied().unwrap_or(0.0);
        let rest: f64 = b.iter().skip(3).sum();
        println!(
            "{:>8} {:>8} {:>24} {:>9.4} {:>9.4} {:>9.4} {:>9.4}  {}/{}",
            inc.incident.theta_i_deg,
            inc.incident.phi_i_deg,
            albedo.join(" "),
            get(0),
            get(1),
            get(2),
            rest,
            t.counters.leaked,
            t.counters.invalid
        );
    }
    let tm = &r.timing;
    println!(
        "timing: surface {:.2} s, mesh {:.2} s, grid {:.2} s, tracing {:.2} s on {} threads: {:.3} M rays/s, {:.3} M segments/s",
        tm.surface_s,
        tm.mesh_s,
        tm.accel_s,
        tm.trace_s,
        tm.threads,
        tm.rays_per_s / 1e6,
        tm.segments_per_s / 1e6
    );
    let err = microsurf::accuracy::lobe_rel_stderr(&r.incidents);
    let t = |target: f64| microsurf::accuracy::time_for_error(err, tm.trace_s, target);
    println!(
        "accuracy: lobe standard error {:.3} % (energy-weighted); 1 % would take {:.1} s and 0.1 % {:.0} s of tracing",
        100.0 * err,
        t(0.01),
        t(0.001)
    );
    println!("wrote {}", out.display());
}
