//! The `microsurf` command line.

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use glam::DVec3;
use microsurf::compare::{self, CompareOptions};
use microsurf::io::atomic::{DirKind, Staging};
use microsurf::plot;
use microsurf::report::RunReport;
use microsurf::report::RunTable;
use microsurf::run::pipeline;
use microsurf::run::sweep::checkpoint_dir;
use microsurf::scene::Scene;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, AtomicI32, Ordering};

/// `print!` and `println!` for the command line: when standard output is a pipe whose reader
/// has gone (`microsurf run … | head`), the process ends quietly with status 141, as a process
/// ended by SIGPIPE does, instead of panicking; by then every output directory is installed.
/// Any other write error ends it with a message and status 2.
macro_rules! print {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let r = write!(std::io::stdout(), $($t)*);
        stdout_result(r)
    }};
}

macro_rules! println {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let r = writeln!(std::io::stdout(), $($t)*);
        stdout_result(r)
    }};
}

fn stdout_result(r: std::io::Result<()>) {
    if let Err(e) = r {
        if e.kind() == std::io::ErrorKind::BrokenPipe {
            std::process::exit(141);
        }
        eprintln!("error: writing to standard output: {e}");
        std::process::exit(2);
    }
}

/// microsurf: a virtual gonioreflectometer for rough mirror surfaces.
///
/// With no arguments it runs the embedded default scene into ./microsurf-out.
#[derive(Parser)]
#[command(version, about)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

/// Where the spheres of spheres.png are seen and lit from (local frame of the sphere picture:
/// +z toward the default viewer). Each value is "x,y,z".
#[derive(clap::Args, Clone, Debug)]
struct SphereArgs {
    /// Viewer position (looks at the sphere's centre).
    #[arg(long, value_parser = parse_vec3, default_value = "0,0,6")]
    viewer: DVec3,
    /// Direction toward the directional light.
    #[arg(long, value_parser = parse_vec3, default_value = "-1,1,1.2")]
    light_dir: DVec3,
    /// Position of the point light.
    #[arg(long, value_parser = parse_vec3, default_value = "1.6,1.6,2.2")]
    point_light: DVec3,
    /// Position of the spotlight (aimed at the sphere's centre).
    #[arg(long, value_parser = parse_vec3, default_value = "-1.5,2.5,3.5")]
    spot: DVec3,
    /// Ambient radiance added everywhere, >= 0.
    #[arg(long, value_parser = parse_ambient, default_value = "0.02")]
    ambient: f64,
}

fn parse_vec3(s: &str) -> std::result::Result<DVec3, String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|p| p.trim().parse::<f64>())
        .collect::<std::result::Result<_, _>>()
        .map_err(|e| format!("{s:?}: expected three numbers x,y,z ({e})"))?;
    match v[..] {
        [x, y, z] if v.iter().all(|c| c.is_finite()) && (x, y, z) != (0.0, 0.0, 0.0) => {
            Ok(DVec3::new(x, y, z))
        }
        _ => Err(format!(
            "{s:?}: expected three finite numbers x,y,z, not all zero"
        )),
    }
}

/// The formats `export` writes.
#[derive(clap::ValueEnum, Clone, Copy, Debug)]
enum ExportFormat {
    /// NumPy .npz: brdf, stderr, stderr_ray and rays shaped [incident, θo, φo(, channel)],
    /// with the bin edges, incident angles, channel names and the scene.
    Npz,
    /// RGL measured-BSDF tensor file (.bsdf) for Mitsuba 3's and pbrt-v4's `measured`
    /// material (isotropic surfaces).
    Rgl,
    /// MERL .binary: the BRDF on MERL's (θh, θd, φd) grid (isotropic surfaces).
    Merl,
}

/// How progress is shown on stderr.
#[derive(clap::Args, Clone, Debug)]
struct ProgressArgs {
    /// Show no progress. (Otherwise: a bar on a terminal, and elsewhere, such as a Slurm log or
    /// a pipe, a plain line every MICROSURF_PROGRESS_SECONDS seconds, default 10.)
    #[arg(long)]
    quiet: bool,
}

fn parse_seconds(s: &str) -> std::result::Result<f64, String> {
    match s.parse::<f64>() {
        Ok(a) if a.is_finite() && a >= 0.0 => Ok(a),
        _ => Err(format!("{s:?}: expected a number of seconds >= 0")),
    }
}

fn parse_ambient(s: &str) -> std::result::Result<f64, String> {
    match s.parse::<f64>() {
        Ok(a) if a.is_finite() && a >= 0.0 => Ok(a),
        _ => Err(format!("{s:?}: expected a finite number >= 0")),
    }
}

impl SphereArgs {
    /// The default lights with these positions.
    fn lights(&self) -> plot::spheres::SphereLights {
        use plot::spheres::Light;
        let mut l = plot::spheres::SphereLights {
            viewer: self.viewer,
            ambient: self.ambient,
            ..Default::default()
        };
        for light in &mut l.lights {
            match light {
                Light::Directional { to_light, .. } => *to_light = self.light_dir,
                Light::Point { position, .. } => *position = self.point_light,
                Light::Spot { position, .. } => *position = self.spot,
            }
        }
        l
    }
}

#[derive(Subcommand)]
enum Command {
    /// Simulate a scene and write a run directory (run.json, table.csv, table.exr).
    Run {
        /// The scene file (TOML); see the README for every field.
        scene: PathBuf,
        /// Output run directory (replaced only if it is empty or a previous run directory).
        #[arg(long, default_value = "microsurf-out")]
        out: PathBuf,
        /// Replace a previous run directory even when it holds files microsurf did not write
        /// (they are deleted).
        #[arg(long)]
        force: bool,
        /// Also write the surface mesh as surface.ply.
        #[arg(long)]
        ply: bool,
        /// Worker threads (default: all cores). The result does not depend on it.
        #[arg(long, value_parser = clap::value_parser!(u16).range(1..=1024))]
        threads: Option<u16>,
        /// Do not write the pictures (lobes.png, hemisphere.png, spheres.png).
        #[arg(long)]
        no_plots: bool,
        /// Simulate only shard K of N (0 <= K < N) and write it to --out as a shard directory,
        /// for `microsurf merge`. The N shards merged are the one-process run, byte for byte.
        #[arg(long, value_name = "K/N")]
        shard: Option<String>,
        /// Write a checkpoint to OUT.checkpoint every SECONDS of the run, and on SIGINT or
        /// SIGTERM (then exit 130 or 143); 0 writes none, even on a signal.
        #[arg(long, value_name = "SECONDS", default_value = "60", value_parser = parse_seconds)]
        checkpoint_every: f64,
        /// Continue an interrupted run from OUT.checkpoint (same scene); the result is the
        /// uninterrupted run's, byte for byte.
        #[arg(long)]
        resume: bool,
        #[command(flatten)]
        progress: ProgressArgs,
        #[command(flatten)]
        spheres: SphereArgs,
    },
    /// Merge the shard directories of `run --shard K/N` into a run directory (or, with
    /// --partial, into one shard directory holding all of them).
    Merge {
        /// Shard directories, or directories of shard directories (merged in name order).
        #[arg(required = true, num_args = 1..)]
        shards: Vec<PathBuf>,
        /// Output run directory (a shard directory with --partial).
        #[arg(long)]
        out: PathBuf,
        /// Replace a previous output even when it holds files microsurf did not write.
        #[arg(long)]
        force: bool,
        /// Merge shards that are not the whole run into one shard directory, to merge further.
        #[arg(long)]
        partial: bool,
        /// Also write the surface mesh as surface.ply (rebuilt from the scene).
        #[arg(long)]
        ply: bool,
        /// Do not write the pictures.
        #[arg(long)]
        no_plots: bool,
        /// Worker threads for the comparison (default: all cores).
        #[arg(long, value_parser = clap::value_parser!(u16).range(1..=1024))]
        threads: Option<u16>,
        #[command(flatten)]
        progress: ProgressArgs,
        #[command(flatten)]
        spheres: SphereArgs,
    },
    /// Export a run directory's table in a format other tools read.
    Export {
        /// The run directory.
        run_dir: PathBuf,
        /// The format: npz (NumPy arrays), rgl (Mitsuba 3 / pbrt-v4 `measured`), merl (MERL
        /// .binary); see docs/run-directory.md#exports.
        #[arg(long, value_enum)]
        format: ExportFormat,
        /// The file to write (atomically).
        #[arg(long)]
        out: PathBuf,
        /// Replace an existing file.
        #[arg(long)]
        force: bool,
    },
    /// Draw the lobes of several run directories in one figure (plane of incidence, first
    /// channel, log scale), one panel per incident direction they share.
    Overlay {
        /// The run directories (two or more).
        #[arg(num_args = 2.., required = true)]
        run_dirs: Vec<PathBuf>,
        /// The PNG to write (atomically).
        #[arg(long)]
        out: PathBuf,
        /// Legend names, comma-separated, one per run (default: each run's surface).
        #[arg(long, value_delimiter = ',')]
        names: Vec<String>,
        /// Also each panel as a figure of its own, a paper's column wide, beside the figure
        /// (panel-<stem>-ti<θi>.png and .svg for --out <stem>.png).
        #[arg(long)]
        panels: bool,
        /// Replace an existing file.
        #[arg(long)]
        force: bool,
    },
    /// Write a scene's surface (its continuous field) as a heightmap: a .gsf or .npy grid of
    /// N × N heights over the tile, which is one length unit wide. Read back as
    /// `[surface] heightmap = FILE` with `periodize = "periodic"` and `detrend = "none"` it is
    /// the same surface.
    Surface {
        /// The scene file (default: the embedded default scene).
        scene: Option<PathBuf>,
        /// The .gsf or .npy file to write (atomically).
        #[arg(long)]
        out: PathBuf,
        /// Pixels along each side.
        #[arg(long, default_value_t = 512)]
        pixels: usize,
        /// Which realization of an ensemble scene.
        #[arg(long, default_value_t = 0)]
        realization: usize,
        /// Replace an existing file.
        #[arg(long)]
        force: bool,
    },
    /// Redraw the pictures of a run directory from its run.json and table.csv.
    Plot {
        /// The run directory.
        run_dir: PathBuf,
        /// Logarithmic lobes (hemisphere maps are logarithmic either way).
        #[arg(long)]
        log: bool,
        /// Also every lobe panel and hemisphere map as a figure of its own, a paper's column
        /// wide (panel-lobes-ti<θi>-plane/cross/cartesian and panel-hemisphere-ti<θi>, .png
        /// and .svg).
        #[arg(long)]
        panels: bool,
        /// One value scale per column of lobes.png (every plane of incidence shares one,
        /// every cross plane another), so rows can be compared; default: one per panel,
        /// labelled.
        #[arg(long)]
        shared_scale: bool,
        /// Each hemisphere map over its own colour range; default: one range for all maps.
        #[arg(long)]
        per_panel_colour: bool,
        #[command(flatten)]
        spheres: SphereArgs,
    },
    /// Fit and judge the reference models (Lambert, Phong, Blinn-Phong, Beckmann, GGX, and the
    /// measured-α and measured-NDF predictions) against a run directory's table; print a table
    /// and write compare.csv and compare.json into the run directory.
    Compare {
        /// The run directory.
        run_dir: PathBuf,
        /// Skip the measured-NDF prediction (it re-synthesises the mesh from the scene).
        #[arg(long)]
        no_mesh: bool,
        /// Judge only bins with at least this many rays.
        #[arg(long, default_value_t = 100)]
        min_rays: u64,
        /// Worker threads (default: all cores).
        #[arg(long, value_parser = clap::value_parser!(u16).range(1..=1024))]
        threads: Option<u16>,
    },
    /// Run a scene at several isotropic α (each into OUT/alpha_<α>/), compare each, and write
    /// OUT/sweep.csv and OUT/sweep.png (and orders.png for mirror facets with table.orders,
    /// retro.png for Lambertian facets).
    Sweep {
        /// The scene file (TOML); its alpha is replaced by each value of --alphas.
        scene: PathBuf,
        /// Comma-separated Beckmann α values in (0, 5].
        #[arg(long, default_value = "0.05,0.1,0.2,0.3,0.5,0.7,1.0")]
        alphas: String,
        /// Output directory (replaced only if it is empty or a previous sweep directory).
        #[arg(long, default_value = "microsurf-sweep")]
        out: PathBuf,
        /// Replace a previous sweep directory even when it holds files microsurf did not write
        /// (they are deleted).
        #[arg(long)]
        force: bool,
        /// Rays per incident direction (default: the scene's).
        #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
        rays: Option<u64>,
        /// Worker threads (default: all cores).
        #[arg(long, value_parser = clap::value_parser!(u16).range(1..=1024))]
        threads: Option<u16>,
        /// Do not draw sweep.png.
        #[arg(long)]
        no_plots: bool,
        /// Also each panel of sweep.png, orders.png and retro.png as a figure of its own, a
        /// paper's column wide (panel-sweep-a<α>, -exponents, -errors; panel-orders-<k>,
        /// panel-retro-<k>; .png and .svg).
        #[arg(long, conflicts_with = "no_plots")]
        panels: bool,
    },
    /// What accuracy costs in time: run the scene at increasing ray counts (rays/64 … rays)
    /// and write accuracy.csv (wall time, lobe error, albedo error, error against a reference).
    Accuracy {
        /// The scene file (TOML).
        scene: PathBuf,
        /// Output directory for accuracy.csv and accuracy.png (replaced only if it is empty or a
        /// previous accuracy directory).
        #[arg(long, default_value = "microsurf-accuracy")]
        out: PathBuf,
        /// Replace a previous accuracy directory even when it holds files microsurf did not
        /// write (they are deleted).
        #[arg(long)]
        force: bool,
        /// Also vary the point count (points/256 … points, at the scene's ray count).
        #[arg(long)]
        points: bool,
        /// Beam samplings to compare, comma-separated: independent, stratified, sobol, or all.
        #[arg(long, default_value = "all")]
        sampling: String,
        /// Effect sets to compare, comma-separated: scene (the scene's own), ndf-only,
        /// shadowing, single (shadowing and masking, one bounce), full, or all (the last four).
        #[arg(long, default_value = "scene")]
        effects: String,
        /// Where no exact reference exists, the reference is an independent run of this many
        /// times the scene's rays on its own streams; 0 uses each sampling's largest run.
        #[arg(long, default_value_t = 16)]
        reference_factor: u64,
        /// Also each panel of accuracy.png (one per effect set) as a figure of its own, a
        /// paper's column wide (panel-accuracy-<set>.png and .svg).
        #[arg(long)]
        panels: bool,
        /// Worker threads (default: all cores).
        #[arg(long, value_parser = clap::value_parser!(u16).range(1..=1024))]
        threads: Option<u16>,
    },
    /// Single scattering against Beckmann + Smith across roughness and incidence: run the
    /// scene's surface (its points, correlation length and realizations) at each isotropic α
    /// with shadowing and masking on, one bounce and reflectance 1, and write smith.csv,
    /// smith.json and smith.png (albedo gaps, chi-square and lobe differences against the
    /// height-correlated and separable Smith models at the measured α).
    Smith {
        /// The scene file (TOML); its alpha, effects, material and incident directions are
        /// replaced.
        scene: PathBuf,
        /// Comma-separated Beckmann α values in (0, 5].
        #[arg(long, default_value = "0.1,0.2,0.3,0.5,0.8")]
        alphas: String,
        /// Comma-separated incident polar angles in degrees, in [0, 89.99] (φi = 0).
        #[arg(long, default_value = "0,30,60,75,85")]
        theta_i: String,
        /// Rays per incident direction (default: the scene's), split over the realizations.
        #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
        rays: Option<u64>,
        /// Output directory for smith.csv, smith.json and smith.png (replaced only if it is
        /// empty or a previous Smith study directory).
        #[arg(long, default_value = "microsurf-smith")]
        out: PathBuf,
        /// Replace a previous Smith study directory even when it holds files microsurf did not
        /// write (they are deleted).
        #[arg(long)]
        force: bool,
        /// Also each panel of smith.png as a figure of its own, a paper's column wide
        /// (panel-smith-correlated and panel-smith-separable, .png and .svg).
        #[arg(long)]
        panels: bool,
        /// Worker threads (default: all cores). The result does not depend on it.
        #[arg(long, value_parser = clap::value_parser!(u16).range(1..=1024))]
        threads: Option<u16>,
    },
    /// Check the scene's surface against theory: NDF, NDF-only oracle, masking, single
    /// scattering, furnace, reciprocity, isotropy. Prints one line per check (name, statistic,
    /// threshold, PASS/FAIL/INFO/SKIP, SKIP naming why a check cannot be made on this surface);
    /// exits 0 if no asserted check fails, 1 if one fails.
    /// Only the scene's seed and surface are used: the checks use their own effects, tables
    /// and fixed ray counts (100 000 to 300 000 rays per direction, independent of beam.rays),
    /// so the default scene checks in well under a minute on 2 cores.
    Check {
        /// The scene file (TOML).
        scene: PathBuf,
    },
}

fn main() -> ExitCode {
    clean_up_on_signals();
    match real_main() {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::from(1),
        Err(e) if e.downcast_ref::<Interrupted>().is_some() => {
            let i = e.downcast_ref::<Interrupted>().expect("checked");
            eprintln!("microsurf: {i}");
            ExitCode::from((128 + i.signal).clamp(0, 255) as u8)
        }
        Err(e) => {
            eprintln!("error: {e}");
            for cause in e.chain().skip(1) {
                eprintln!("  caused by: {cause}");
            }
            ExitCode::from(2)
        }
    }
}

/// Set while a run can write a checkpoint when a signal stops it.
static CHECKPOINTING: AtomicBool = AtomicBool::new(false);
/// The signal that asked a checkpointing run to stop (0: none).
static STOP_SIGNAL: AtomicI32 = AtomicI32::new(0);

/// On SIGINT, SIGTERM or SIGHUP: during a run that checkpoints, the first SIGINT or SIGTERM
/// asks it to stop after the batch in hand and write its checkpoint (then it exits 128 + the
/// signal); otherwise, or on a second signal, remove the staging directories of outputs not yet
/// installed and end as the signal would have (so a shell sees the signal's exit status).
#[cfg(unix)]
fn clean_up_on_signals() {
    use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
    let Ok(mut signals) = signal_hook::iterator::Signals::new([SIGINT, SIGTERM, SIGHUP]) else {
        return;
    };
    std::thread::spawn(move || {
        for sig in signals.forever() {
            if sig != SIGHUP
                && CHECKPOINTING.load(Ordering::SeqCst)
                && STOP_SIGNAL
                    .compare_exchange(0, sig, Ordering::SeqCst, Ordering::SeqCst)
                    .is_ok()
            {
                eprintln!("microsurf: stopping after this batch to write a checkpoint");
                continue;
            }
            microsurf::io::atomic::remove_all_staging();
            let _ = signal_hook::low_level::emulate_default_handler(sig);
            std::process::exit(128 + sig);
        }
    });
}

#[cfg(not(unix))]
fn clean_up_on_signals() {}

/// Ok(false): a check failed (exit 1).
fn real_main() -> Result<bool> {
    let cli = Cli::parse();
    if let Some(Command::Check { scene }) = &cli.command {
        let s = Scene::load(scene).with_context(|| format!("loading scene {}", scene.display()))?;
        let lines =
            microsurf::run::check::run_battery(&s, microsurf::run::check::Sizes::default())?;
        print!("{}", microsurf::run::check::format_lines(&lines));
        return Ok(microsurf::run::check::all_pass(&lines));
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
            let how = RunHow {
                lights: Some(plot::spheres::SphereLights::default()),
                ..RunHow::default()
            };
            run(&scene, Path::new("microsurf-out"), &how)
        }
        Some(Command::Run {
            scene,
            out,
            force,
            ply,
            threads,
            no_plots,
            shard,
            checkpoint_every,
            resume,
            progress,
            spheres,
        }) => {
            let s = Scene::load(&scene)
                .with_context(|| format!("loading scene {}", scene.display()))?;
            let threads = threads.map(usize::from);
            if let Some(text) = shard {
                let piece = microsurf::run::shard::parse_shard(&text)
                    .map_err(|e| e.with_field_names(&[("shard", "--shard")]))?;
                if ply || resume {
                    anyhow::bail!(
                        "--shard writes a shard directory: --ply and --resume apply to whole runs \
                         (merge --ply writes the mesh)"
                    );
                }
                return run_shard(&s, piece, &out, force, threads, progress.quiet);
            }
            let lights = (!no_plots).then(|| spheres.lights());
            let how = RunHow {
                force,
                ply,
                threads,
                lights,
                checkpoint_every,
                resume,
                quiet: progress.quiet,
            };
            run(&s, &out, &how)
        }
        Some(Command::Merge {
            shards,
            out,
            force,
            partial,
            ply,
            no_plots,
            threads,
            progress,
            spheres,
        }) => {
            let lights = (!no_plots).then(|| spheres.lights());
            let how = RunHow {
                force,
                ply,
                threads: threads.map(usize::from),
                lights,
                quiet: progress.quiet,
                ..RunHow::default()
            };
            merge(&shards, &out, partial, &how)
        }
        Some(Command::Export {
            run_dir,
            format,
            out,
            force,
        }) => export(&run_dir, format, &out, force),
        Some(Command::Overlay {
            run_dirs,
            out,
            names,
            panels,
            force,
        }) => overlay(&run_dirs, &names, &out, panels, force),
        Some(Command::Surface {
            scene,
            out,
            pixels,
            realization,
            force,
        }) => {
            if !force && std::fs::symlink_metadata(&out).is_ok() {
                return Err(microsurf::Error::field(
                    "--out",
                    out.display(),
                    "a file that does not exist yet (surface replaces a file only with --force)",
                )
                .into());
            }
            let scene = match &scene {
                Some(p) => Scene::load(p)?,
                None => Scene::default_scene(),
            };
            microsurf::io::heightmap::write_field(
                scene.surface(),
                scene.seed(),
                realization,
                pixels,
                &out,
            )?;
            println!("wrote {}", out.display());
            Ok(())
        }
        Some(Command::Plot {
            run_dir,
            log,
            panels,
            shared_scale,
            per_panel_colour,
            spheres,
        }) => {
            let table = microsurf::io::read::read_run_dir(&run_dir)?;
            // The same overlays as `run` draws: the models of the comparison, made again from
            // the table (without the mesh, which no overlay needs).
            let models = compare::compare_run(&table, None, &CompareOptions::default())
                .map(|c| microsurf::run::sweep::overlays(&c, &table, 0))
                .unwrap_or_default();
            let opts = plot::PlotOptions {
                log_lobes: log,
                lights: spheres.lights(),
                models,
                panels,
                shared_lobe_scale: shared_scale,
                per_panel_colour,
                ..Default::default()
            };
            for p in plot::plot_table(&table, &run_dir, &opts)? {
                println!("wrote {}", p.display());
            }
            Ok(())
        }
        Some(Command::Compare {
            run_dir,
            no_mesh,
            min_rays,
            threads,
        }) => in_pool(threads.map(usize::from), || {
            compare(&run_dir, no_mesh, min_rays)
        }),
        Some(Command::Sweep {
            scene,
            alphas,
            out,
            force,
            rays,
            threads,
            no_plots,
            panels,
        }) => {
            let alphas = microsurf::run::sweep::parse_alphas(&alphas).map_err(flags)?;
            let s = Scene::load(&scene)
                .with_context(|| format!("loading scene {}", scene.display()))?;
            let opts = microsurf::run::sweep::SweepOptions {
                alphas,
                rays,
                threads: threads.map(usize::from),
                compare: CompareOptions::default(),
                plots: !no_plots,
                panels,
                force,
            };
            sweep(&s, &out, &opts)
        }
        Some(Command::Accuracy {
            scene,
            out,
            force,
            points,
            sampling,
            effects,
            reference_factor,
            panels,
            threads,
        }) => {
            let s = Scene::load(&scene)
                .with_context(|| format!("loading scene {}", scene.display()))?;
            let opts = microsurf::run::accuracy::StudyOptions {
                levels: 7,
                points_levels: if points { 5 } else { 0 },
                samplings: samplings(&sampling)?,
                effects: effect_sets(&effects)?,
                reference_factor,
            };
            accuracy(&s, &out, force, panels, &opts, threads.map(usize::from))
        }
        Some(Command::Smith {
            scene,
            alphas,
            theta_i,
            rays,
            out,
            force,
            panels,
            threads,
        }) => {
            let alphas = microsurf::run::sweep::parse_alphas(&alphas).map_err(flags)?;
            let theta_i = microsurf::run::smith::parse_theta_i(&theta_i).map_err(flags)?;
            let mut s = Scene::load(&scene)
                .with_context(|| format!("loading scene {}", scene.display()))?;
            if let Some(r) = rays {
                microsurf::scene::check_rays("--rays", r, theta_i.len())?;
                microsurf::scene::check_realization_rays("--rays", r, s.surface().realizations)?;
                s = s.with_rays(r)?;
            }
            let threads = threads.map(usize::from);
            smith(&s, &alphas, &theta_i, &out, force, panels, threads)
        }
        Some(Command::Check { .. }) => unreachable!("handled in real_main"),
    }
}

/// How `run` runs (the command line's options besides the scene and the output).
struct RunHow {
    force: bool,
    ply: bool,
    threads: Option<usize>,
    lights: Option<plot::spheres::SphereLights>,
    checkpoint_every: f64,
    resume: bool,
    quiet: bool,
}

impl Default for RunHow {
    fn default() -> Self {
        Self {
            force: false,
            ply: false,
            threads: None,
            lights: None,
            checkpoint_every: 60.0,
            resume: false,
            quiet: false,
        }
    }
}

/// A run stopped by a signal after writing its checkpoint: exit 128 + the signal.
#[derive(Debug)]
struct Interrupted {
    signal: i32,
    checkpoint: PathBuf,
}

impl std::fmt::Display for Interrupted {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "interrupted (signal {}): the work so far is in {}; continue it with the same \
             command and --resume",
            self.signal,
            self.checkpoint.display()
        )
    }
}

impl std::error::Error for Interrupted {}

/// Runs `scene` into `out`; with `how.lights`, also draws the pictures. Every batch of rays
/// traced is kept in a state that a checkpoint (every `how.checkpoint_every` seconds, and on
/// SIGINT or SIGTERM) writes to OUT.checkpoint, and `how.resume` continues from it.
fn run(scene: &Scene, out: &Path, how: &RunHow) -> Result<()> {
    use microsurf::io::shard::{read_shard_dir, write_shard_dir};
    use microsurf::report::partial::PartialRun;
    // Refused before the output directory is touched: a run that cannot fit is bad input.
    pipeline::check_memory(scene)?;
    let stage = Staging::create(out, DirKind::Run, how.force)?;
    let ckdir = checkpoint_dir(out);
    let mut state = PartialRun::new(scene, false);
    if how.resume {
        if !ckdir.exists() {
            return Err(microsurf::Error::field(
                "--resume",
                ckdir.display(),
                "a checkpoint of an interrupted run of this scene into --out (there is none)",
            )
            .into());
        }
        let c = read_shard_dir(&ckdir)?;
        if c.state.scene != *scene {
            return Err(microsurf::Error::RunFile {
                path: ckdir.clone(),
                message: "is the checkpoint of another scene: resume with the scene it was \
                          made from, or remove it to start again"
                    .into(),
            }
            .into());
        }
        state
            .merge(c.state)
            .map_err(|e| anyhow::anyhow!("{}: {e}", ckdir.display()))?;
    } else if ckdir.exists() && !how.force {
        return Err(microsurf::Error::OutputDir {
            path: out.to_path_buf(),
            message: format!(
                "{} holds the checkpoint of an interrupted run: continue it with --resume, or \
                 start again with --force (which discards it)",
                ckdir.display()
            ),
        }
        .into());
    }
    let start = std::time::Instant::now();
    let reporter = Reporter::new(how.quiet, "tracing");
    let every = how.checkpoint_every;
    let mut last = std::time::Instant::now();
    let mut written = false;
    CHECKPOINTING.store(every > 0.0, Ordering::SeqCst);
    let executed = in_pool(how.threads, || {
        state.timing.threads = rayon::current_num_threads();
        let all = 0..state.plan.len();
        Ok(pipeline::execute(
            &mut state,
            all,
            &|done, total| reporter.show(done, total),
            &mut |st| {
                let signal = STOP_SIGNAL.load(Ordering::SeqCst);
                if every > 0.0 && (signal != 0 || last.elapsed().as_secs_f64() >= every) {
                    write_shard_dir(st, &[], &ckdir, true)?;
                    written = true;
                    last = std::time::Instant::now();
                }
                Ok(signal != 0 && every > 0.0)
            },
        )?)
    });
    CHECKPOINTING.store(false, Ordering::SeqCst);
    let executed = executed?;
    reporter.finish();
    if executed.stopped {
        return Err(Interrupted {
            signal: STOP_SIGNAL.load(Ordering::SeqCst),
            checkpoint: ckdir,
        }
        .into());
    }
    let mut whole = PartialRun::new(scene, true);
    whole
        .merge(state)
        .map_err(|e| anyhow::anyhow!("completing the run: {e}"))?;
    let report = whole
        .finish(start.elapsed().as_secs_f64())
        .context("the run is incomplete")?;
    let mesh = match executed.first_mesh {
        Some(m) => m,
        None => in_pool(how.threads, || {
            Ok(pipeline::rebuild_mesh(&RunTable::from_report(&report))?)
        })?,
    };
    write_run(&report, &mesh, out, stage, how)?;
    if written || how.resume {
        std::fs::remove_dir_all(&ckdir)
            .with_context(|| format!("removing the checkpoint {}", ckdir.display()))?;
    }
    Ok(())
}

/// Writes a finished run into `stage` and installs it at `out`: the table files, the
/// comparison, the pictures with `lights`; then prints the summary.
fn write_run(
    report: &RunReport,
    mesh: &microsurf::engine::mesh::Mesh,
    out: &Path,
    stage: Staging,
    how: &RunHow,
) -> Result<()> {
    let quiet = how.quiet;
    microsurf::io::write_run_files(report, how.ply.then_some(mesh), &stage, "")?;
    let table = RunTable::from_report(report);
    // The table is the run's result: if the comparison or the pictures fail, the directory is
    // still installed with what is complete (each file is written whole or not at all), and the
    // error is reported after it.
    let extras = in_pool(how.threads, || {
        Ok((|| -> Result<(compare::Comparison, Vec<&str>)> {
            phase(quiet, "comparing with the reference models");
            let c = compare::compare_run(&table, Some(mesh), &CompareOptions::default())
                .with_context(|| {
                    format!("comparing {} with the reference models", out.display())
                })?;
            compare::write_comparison(&c, stage.path())?;
            let mut written = vec!["compare.csv", "compare.json"];
            if let Some(lights) = how.lights.clone() {
                phase(quiet, "drawing the pictures");
                let opts = plot::PlotOptions {
                    models: microsurf::run::sweep::overlays(&c, &table, 0),
                    lights,
                    ..Default::default()
                };
                plot::plot_table(&table, stage.path(), &opts)
                    .with_context(|| format!("drawing the pictures of {}", out.display()))?;
                written.extend(plot::PICTURES);
            }
            Ok((c, written))
        })())
    })?;
    stage.commit()?;
    print_summary(report, out);
    let (c, written) = extras?;
    warn_cannot_compare(&c, out);
    print!("{}", compare::format_comparison(&c));
    println!("wrote {}", written.join(", "));
    Ok(())
}

/// `run --shard K/N`: simulates shard K of N and writes it to `out` as a shard directory.
fn run_shard(
    scene: &Scene,
    piece: microsurf::io::shard::Piece,
    out: &Path,
    force: bool,
    threads: Option<usize>,
    quiet: bool,
) -> Result<()> {
    microsurf::run::shard::check_shard(scene, piece)
        .map_err(|e| e.with_field_names(&[("shard", "--shard")]))?;
    // Refuse an output that cannot be replaced before simulating anything.
    microsurf::io::atomic::check_replaceable(out, DirKind::Shard, force)?;
    let reporter = Reporter::new(quiet, "tracing");
    let state = in_pool(threads, || {
        Ok(microsurf::run::shard::simulate_shard(
            scene,
            piece,
            &|done, total| reporter.show(done, total),
        )?)
    })?;
    reporter.finish();
    microsurf::io::shard::write_shard_dir(&state, &[piece], out, force)?;
    let units = state.done.first().cloned().unwrap_or(0..0);
    println!(
        "wrote shard {}/{} (units {}..{} of {}) to {}",
        piece.k,
        piece.n,
        units.start,
        units.end,
        state.plan.len(),
        out.display()
    );
    Ok(())
}

/// `merge`: the shards into a run directory, or with `partial` into one shard directory.
fn merge(shards: &[PathBuf], out: &Path, partial: bool, how: &RunHow) -> Result<()> {
    use microsurf::run::shard::{Merged, merge as merge_shards, shard_dirs};
    let dirs = shard_dirs(shards)?;
    let kind = if partial {
        DirKind::Shard
    } else {
        DirKind::Run
    };
    microsurf::io::atomic::check_replaceable(out, kind, how.force)?;
    phase(
        how.quiet,
        &format!("merging {} shard directories", dirs.len()),
    );
    match merge_shards(&dirs, partial)? {
        Merged::Run(report) => {
            let stage = Staging::create(out, DirKind::Run, how.force)?;
            phase(how.quiet, "rebuilding the first realization's mesh");
            let mesh = in_pool(how.threads, || {
                Ok(pipeline::rebuild_mesh(&RunTable::from_report(&report))?)
            })?;
            write_run(&report, &mesh, out, stage, how)?;
            println!("merged {} shard directories", dirs.len());
        }
        Merged::Partial(state, pieces) => {
            microsurf::io::shard::write_shard_dir(&state, &pieces, out, how.force)?;
            let ks: Vec<String> = pieces.iter().map(|p| p.k.to_string()).collect();
            println!(
                "wrote a shard directory of shards {} of {} to {}",
                ks.join(", "),
                pieces[0].n,
                out.display()
            );
        }
    }
    Ok(())
}

/// `export`: the run directory's table as `format`, written atomically to `out`.
fn export(run_dir: &Path, format: ExportFormat, out: &Path, force: bool) -> Result<()> {
    let table = microsurf::io::read::read_run_dir(run_dir)?;
    if !force && std::fs::symlink_metadata(out).is_ok() {
        return Err(microsurf::Error::field(
            "--out",
            out.display(),
            "a file that does not exist yet (export replaces a file only with --force)",
        )
        .into());
    }
    use microsurf::run::export::Format;
    let format = match format {
        ExportFormat::Npz => Format::Npz,
        ExportFormat::Rgl => Format::Rgl,
        ExportFormat::Merl => Format::Merl,
    };
    let bytes = microsurf::run::export::export(&table, format)?;
    microsurf::io::atomic::write_file_atomic(out, &bytes)?;
    println!("wrote {}", out.display());
    Ok(())
}

/// `overlay`: the runs' plane-of-incidence lobes in one figure.
fn overlay(
    dirs: &[PathBuf],
    names: &[String],
    out: &Path,
    panels_too: bool,
    force: bool,
) -> Result<()> {
    if !names.is_empty() && names.len() != dirs.len() {
        return Err(microsurf::Error::field(
            "--names",
            names.join(","),
            format!("one name per run directory ({} given)", dirs.len()),
        )
        .into());
    }
    if out
        .extension()
        .is_none_or(|e| !e.eq_ignore_ascii_case("png"))
    {
        return Err(microsurf::Error::field(
            "--out",
            out.display(),
            "a path ending in .png (the SVG is written beside it, ending in .svg)",
        )
        .into());
    }
    let [png, svg] = microsurf::plot::figure_files(&out.display().to_string()).map(PathBuf::from);
    refuse_existing(&[png.clone(), svg.clone()], out, force)?;
    let tables = dirs
        .iter()
        .map(|d| microsurf::io::read::read_run_dir(d))
        .collect::<microsurf::Result<Vec<_>>>()?;
    let runs: Vec<(String, &microsurf::report::RunTable)> = tables
        .iter()
        .enumerate()
        .map(|(k, t)| {
            let name = names.get(k).cloned().unwrap_or_else(|| surface_name(t));
            (name, t)
        })
        .collect();
    let panels = microsurf::plot::overlay::overlay_panels(&runs);
    if panels.is_empty() {
        return Err(microsurf::Error::field(
            "RUN_DIR",
            dirs.iter()
                .map(|d| d.display().to_string())
                .collect::<Vec<_>>()
                .join(" "),
            "run directories that share at least one incident direction (θi and φi)",
        )
        .into());
    }
    let first = tables[0].scene.surface();
    let title = format!(
        "Lobes of {} runs (first channel), α = {}",
        tables.len(),
        microsurf::engine::tile::rms_alpha(first.alpha_x, first.alpha_y)
    );
    let panel_files: Vec<PathBuf> = if panels_too {
        microsurf::plot::overlay::overlay_panel_names(out, &panels)
            .iter()
            .flat_map(|p| microsurf::plot::figure_files(&p.display().to_string()))
            .map(PathBuf::from)
            .collect()
    } else {
        Vec::new()
    };
    refuse_existing(&panel_files, out, force)?;
    microsurf::plot::overlay::render_overlay(&title, &panels, out)?;
    if panels_too {
        microsurf::plot::overlay::render_overlay_panels(out, &panels)?;
    }
    println!(
        "wrote {} and {}{}",
        png.display(),
        svg.display(),
        panel_note(panel_files.len())
    );
    Ok(())
}

/// Unless `force`, refuses to write the picture `--out` (`out`) when one of `files` (its PNG,
/// SVG and panel figures) exists.
fn refuse_existing(files: &[PathBuf], out: &Path, force: bool) -> Result<()> {
    for f in files {
        if !force && std::fs::symlink_metadata(f).is_ok() {
            return Err(microsurf::Error::field(
                "--out",
                out.display(),
                format!(
                    "a picture whose files (PNG, SVG and any panel figures) do not exist yet \
                     ({} does; overlay replaces files only with --force)",
                    f.display()
                ),
            )
            .into());
        }
    }
    Ok(())
}

/// A legend name for a run: its surface's spectrum and parameters.
fn surface_name(t: &microsurf::report::RunTable) -> String {
    use microsurf::scene::Spectrum;
    let s = t.scene.surface();
    let alpha = if s.alpha_x == s.alpha_y {
        format!("α {}", s.alpha_x)
    } else {
        format!("αx {} αy {}", s.alpha_x, s.alpha_y)
    };
    let spectrum = match s.spectrum {
        Spectrum::Gaussian => "Gaussian".to_string(),
        Spectrum::Exponential { cutoff_length } => format!("exponential, cutoff {cutoff_length}"),
        Spectrum::PowerLaw {
            hurst,
            cutoff_length,
        } => format!("power law H {hurst}, cutoff {cutoff_length}"),
    };
    format!("{spectrum}, ℓ {}, {alpha}", s.correlation_length)
}

/// A line on stderr saying what a command is doing, unless `quiet`.
fn phase(quiet: bool, what: &str) {
    if !quiet {
        eprintln!("microsurf: {what}");
    }
}

/// A comparison that cannot be made is not an error: a warning on stderr (the reason is also in
/// compare.json), and the command still exits 0.
fn warn_cannot_compare(c: &compare::Comparison, dir: &Path) {
    if let Some(why) = &c.cannot_compare {
        eprintln!(
            "warning: {} was not compared with the reference models: {why}",
            dir.display()
        );
    }
}

/// The library names the sweep's and the Smith study's options by their field names; on the
/// command line they are flags.
fn flags(e: microsurf::Error) -> microsurf::Error {
    e.with_field_names(&[
        ("alphas", "--alphas"),
        ("rays", "--rays"),
        ("theta_i", "--theta-i"),
    ])
}

/// Progress on stderr: a bar on a terminal; elsewhere (a Slurm log, a pipe) a plain line
/// every `MICROSURF_PROGRESS_SECONDS` seconds (default 10) with the rays done, the rate and the
/// time left; nothing with `--quiet`. The library only reports how far it has got.
struct Reporter {
    bar: Option<indicatif::ProgressBar>,
    lines: Option<std::sync::Mutex<LineState>>,
    what: &'static str,
}

struct LineState {
    start: std::time::Instant,
    last: std::time::Instant,
    every: f64,
}

impl Reporter {
    fn new(quiet: bool, what: &'static str) -> Self {
        let terminal = std::io::stderr().is_terminal();
        let bar = (!quiet && terminal).then(|| {
            let b = indicatif::ProgressBar::new(0);
            b.set_style(
                indicatif::ProgressStyle::with_template(&format!(
                    "{{spinner}} {what} [{{bar:40}}] {{pos}}/{{len}} rays {{per_sec}} eta {{eta}}"
                ))
                .expect("static template")
                .progress_chars("=> "),
            );
            b
        });
        let every = std::env::var("MICROSURF_PROGRESS_SECONDS")
            .ok()
            .and_then(|v| v.parse::<f64>().ok())
            .filter(|v| v.is_finite() && *v >= 0.0)
            .unwrap_or(10.0);
        let now = std::time::Instant::now();
        let lines = (!quiet && !terminal).then(|| {
            std::sync::Mutex::new(LineState {
                start: now,
                last: now,
                every,
            })
        });
        Self { bar, lines, what }
    }

    /// `done` of `total` rays traced.
    fn show(&self, done: u64, total: u64) {
        if let Some(b) = &self.bar {
            if b.length() != Some(total) {
                b.set_length(total);
            }
            b.set_position(done);
        }
        if let Some(m) = &self.lines {
            let mut st = m.lock().unwrap_or_else(|e| e.into_inner());
            if st.last.elapsed().as_secs_f64() < st.every || total == 0 {
                return;
            }
            st.last = std::time::Instant::now();
            let t = st.start.elapsed().as_secs_f64();
            let rate = done as f64 / t.max(1e-9);
            let left = (total - done.min(total)) as f64 / rate.max(1e-9);
            eprintln!(
                "microsurf: {} {done} of {total} rays ({:.1} %), {}, {} left",
                self.what,
                100.0 * done as f64 / total as f64,
                rate_text(rate),
                duration_text(left)
            );
        }
    }

    fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}

/// A ray rate with three significant digits: "2.61 M rays/s".
fn rate_text(rate: f64) -> String {
    let (v, unit) = if rate >= 1e6 {
        (rate / 1e6, "M ")
    } else if rate >= 1e3 {
        (rate / 1e3, "k ")
    } else {
        (rate, "")
    };
    let digits = if v >= 100.0 {
        0
    } else if v >= 10.0 {
        1
    } else {
        2
    };
    format!("{v:.digits$} {unit}rays/s")
}

/// Seconds as "1 h 02 min", "3 min 05 s" or "42 s".
fn duration_text(s: f64) -> String {
    let s = s.round().max(0.0) as u64;
    if s >= 3600 {
        format!("{} h {:02} min", s / 3600, (s % 3600) / 60)
    } else if s >= 60 {
        format!("{} min {:02} s", s / 60, s % 60)
    } else {
        format!("{s} s")
    }
}

/// Runs `f` in a pool of `threads` workers (all cores when `None`): the one place the command
/// line builds its thread pools.
fn in_pool<T: Send>(threads: Option<usize>, f: impl FnOnce() -> Result<T> + Send) -> Result<T> {
    let mut b = rayon::ThreadPoolBuilder::new();
    if let Some(n) = threads {
        b = b.num_threads(n);
    }
    b.build()
        .with_context(|| {
            let n = threads.map_or_else(|| "one per core".into(), |n| n.to_string());
            format!("starting the worker threads (--threads: {n})")
        })?
        .install(f)
}

fn compare(run_dir: &Path, no_mesh: bool, min_rays: u64) -> Result<()> {
    let t0 = std::time::Instant::now();
    let table = microsurf::io::read::read_run_dir(run_dir)?;
    let mesh = if no_mesh || !compare::uses_mesh(&table) {
        None
    } else {
        Some(
            pipeline::rebuild_mesh(&table)
                .with_context(|| format!("rebuilding the mesh of {}", run_dir.display()))?,
        )
    };
    let opts = CompareOptions {
        min_rays,
        ..Default::default()
    };
    let c = compare::compare_run(&table, mesh.as_ref(), &opts)?;
    warn_cannot_compare(&c, run_dir);
    print!("{}", compare::format_comparison(&c));
    for p in compare::write_comparison(&c, run_dir)? {
        println!("wrote {}", p.display());
    }
    eprintln!("compare took {:.2} s", t0.elapsed().as_secs_f64());
    Ok(())
}

fn sweep(scene: &Scene, out: &Path, opts: &microsurf::run::sweep::SweepOptions) -> Result<()> {
    let rows = in_pool(opts.threads, || {
        Ok(
            microsurf::run::sweep::run_sweep_with(scene, out, opts, &|line| {
                eprintln!("microsurf: sweep: {line}")
            })
            .map_err(flags)?,
        )
    })?;
    for r in &rows {
        warn_cannot_compare(&r.comparison, &r.dir);
    }
    print!("{}", microsurf::run::sweep::sweep_csv_text(scene, &rows));
    let pictures: Vec<String> = ["sweep.png", "orders.png", "retro.png"]
        .into_iter()
        .filter(|f| opts.plots && out.join(f).is_file())
        .flat_map(plot::figure_files)
        .collect();
    let panel_files = std::fs::read_dir(out)
        .map(|d| {
            d.filter_map(|e| e.ok())
                .filter(|e| e.file_name().to_string_lossy().starts_with("panel-"))
                .count()
        })
        .unwrap_or(0);
    println!(
        "wrote {} run directories, {}{}{}",
        rows.len(),
        out.join("sweep.csv").display(),
        if pictures.is_empty() {
            String::new()
        } else {
            format!(" and {}", pictures.join(", "))
        },
        panel_note(if opts.panels { panel_files } else { 0 })
    );
    Ok(())
}

/// `--sampling`: comma-separated names, or "all".
fn samplings(arg: &str) -> Result<Vec<microsurf::scene::Sampling>> {
    use microsurf::scene::Sampling;
    names(
        "--sampling",
        arg,
        &microsurf::engine::gonio::sampling::ALL,
        Sampling::from_name,
        "independent, stratified, sobol",
    )
}

/// `--effects`: comma-separated names, or "all".
fn effect_sets(arg: &str) -> Result<Vec<microsurf::run::accuracy::EffectSet>> {
    use microsurf::run::accuracy::EffectSet;
    names(
        "--effects",
        arg,
        &EffectSet::ALL,
        EffectSet::from_name,
        "scene, ndf-only, shadowing, single, full",
    )
}

/// A flag's comma-separated list of names, each once in the order given, or "all" for `all`;
/// a name `parse` does not know is an error naming the flag and `accepted`.
fn names<T: Copy + PartialEq>(
    flag: &str,
    arg: &str,
    all: &[T],
    parse: impl Fn(&str) -> Option<T>,
    accepted: &str,
) -> Result<Vec<T>> {
    if arg == "all" {
        return Ok(all.to_vec());
    }
    let mut out = Vec::new();
    for name in arg.split(',') {
        let s = parse(name.trim()).ok_or_else(|| {
            microsurf::Error::field(
                flag,
                format!("{arg:?}"),
                format!("\"all\" or a comma-separated list of {accepted}"),
            )
        })?;
        if !out.contains(&s) {
            out.push(s);
        }
    }
    Ok(out)
}

fn accuracy(
    scene: &Scene,
    out: &Path,
    force: bool,
    panels: bool,
    opts: &microsurf::run::accuracy::StudyOptions,
    threads: Option<usize>,
) -> Result<()> {
    pipeline::check_memory(scene)?;
    let stage = Staging::create(out, DirKind::Accuracy, force)?;
    let rows = in_pool(threads, || {
        Ok(microsurf::run::accuracy::study_with(scene, opts)?)
    })?;
    stage.write_file("accuracy.csv", |w| {
        microsurf::run::accuracy::write_csv(&rows, w)
            .map_err(|e| microsurf::Error::io("writing", "accuracy.csv", e))
    })?;
    let points: Vec<_> = rows
        .iter()
        .filter(|r| r.study == "rays")
        .map(|r| r.point())
        .collect();
    microsurf::plot::accuracy::render_accuracy(
        &format!("{} rays per direction", scene.beam().rays),
        &points,
        &stage.path().join("accuracy.png"),
    )?;
    let panel_files = if panels {
        microsurf::plot::accuracy::render_accuracy_panels(&points, stage.path())?.len()
    } else {
        0
    };
    stage.commit()?;
    println!(
        "{:>7} {:>9} {:>12} {:>9} {:>11} {:>10} {:>12} {:>14} {:>12}",
        "study",
        "effects",
        "sampling",
        "points",
        "rays",
        "trace s",
        "lobe error",
        "albedo stderr",
        "vs reference"
    );
    let pct = |v: f64| {
        if v.is_finite() {
            format!("{:.3} %", 100.0 * v)
        } else {
            "-".into()
        }
    };
    for r in &rows {
        let e = r
            .ref_error
            .map(|e| format!("{} ({})", pct(e), r.reference))
            .unwrap_or_else(|| "reference".into());
        println!(
            "{:>7} {:>9} {:>12} {:>9} {:>11} {:>10.3} {:>13} {:>14.2e} {:>12}",
            r.study,
            r.effects,
            r.sampling,
            r.points,
            r.rays,
            r.trace_s,
            pct(r.rel_stderr),
            r.albedo_stderr,
            e
        );
    }
    println!(
        "wrote {}, accuracy.png and accuracy.svg{}",
        out.join("accuracy.csv").display(),
        panel_note(panel_files)
    );
    Ok(())
}

fn smith(
    scene: &Scene,
    alphas: &[f64],
    theta_i: &[f64],
    out: &Path,
    force: bool,
    panels: bool,
    threads: Option<usize>,
) -> Result<()> {
    microsurf::run::smith::validate(scene, alphas, theta_i).map_err(flags)?;
    if scene.surface().realizations < 2 {
        eprintln!(
            "warning: surface.realizations = 1: the error bars hold ray noise only, not the \
             variance between tiles, so the chi-square measures how this tile's NDF differs \
             from Beckmann rather than single scattering from Smith (set \
             surface.realizations, e.g. 32, for an ensemble)"
        );
    }
    let stage = Staging::create(out, DirKind::Smith, force)?;
    let reporter = Reporter::new(false, "tracing");
    let t0 = std::time::Instant::now();
    let rows = in_pool(threads, || {
        Ok(microsurf::run::smith::study_with(
            scene,
            alphas,
            theta_i,
            &|done, total| reporter.show(done, total),
        )?)
    })?;
    reporter.finish();
    let wall_s = t0.elapsed().as_secs_f64();
    stage.write_file("smith.csv", |w| microsurf::run::smith::write_csv(&rows, w))?;
    stage.write_file("smith.json", |w| {
        microsurf::run::smith::write_json(&rows, w)
    })?;
    let (correlated, separable) = microsurf::run::smith::gap_series(&rows);
    plot::smith::render_smith(
        &format!(
            "{} points, {} realizations, {} rays per direction",
            scene.surface().points,
            scene.surface().realizations,
            scene.beam().rays
        ),
        &correlated,
        &separable,
        &stage.path().join("smith.png"),
    )?;
    let panel_files = if panels {
        plot::smith::render_smith_panels(&correlated, &separable, stage.path())?.len()
    } else {
        0
    };
    stage.commit()?;
    println!(
        "{:>6} {:>8} {:>6} {:>8} {:>17} {:>9} {:>7} {:>9} {:>9} {:>9} {:>8} {:>7}",
        "alpha",
        "measured",
        "theta",
        "albedo",
        "stderr",
        "gap corr",
        "z",
        "gap sep",
        "chi2/dof",
        "p corr",
        "lobe L2",
        "verdict"
    );
    for r in &rows {
        println!(
            "{:>6} {:>8.4} {:>6} {:>8.4} {:>17.2e} {:>+9.4} {:>+7.1} {:>+9.4} {:>9.3} {:>9.2e} {:>7.2}% {:>7}",
            r.alpha_requested,
            r.alpha_measured,
            r.theta_i_deg,
            r.albedo_sim,
            r.albedo_sim_stderr,
            r.gap_correlated,
            r.gap_correlated_z,
            r.gap_separable,
            r.chi2_per_dof_correlated,
            r.p_correlated,
            100.0 * r.lobe_rel_l2_correlated,
            r.verdict
        );
    }
    println!(
        "study took {wall_s:.1} s; wrote {}, smith.json, smith.png and smith.svg{}",
        out.join("smith.csv").display(),
        panel_note(panel_files)
    );
    Ok(())
}

/// The end of a "wrote …" line for `files` single-panel figure files (PNG and SVG).
fn panel_note(files: usize) -> String {
    if files == 0 {
        String::new()
    } else {
        let n = files / 2;
        let s = if n == 1 { "" } else { "s" };
        format!(", plus {n} single-panel figure{s} (.png and .svg)")
    }
}

/// An α to four decimals, or to four significant digits when it is below 1e-3 (so that
/// α = 1e-300 does not print as 0.0000).
fn alpha4(a: f64) -> String {
    if a != 0.0 && a.abs() < 1e-3 {
        format!("{a:.3e}")
    } else {
        format!("{a:.4}")
    }
}

fn print_summary(r: &RunReport, out: &Path) {
    let s = &r.surface;
    println!(
        "surface: {} points, {} triangles, alpha requested {}, measured {} (x {}, y {}), {:.1} points per correlation length",
        s.points,
        s.triangles,
        alpha4(s.alpha_requested),
        alpha4(s.alpha_measured),
        alpha4(s.alpha_x_measured),
        alpha4(s.alpha_y_measured),
        s.points_per_correlation_length
    );
    let e = &r.ensemble;
    if e.realizations > 1 {
        println!(
            "ensemble: {} realizations of this surface, alpha measured {} +- {} (sd over \
             realizations); error bars include tile-to-tile variance",
            e.realizations,
            alpha4(e.alpha_measured_mean),
            alpha4(e.alpha_measured_sd)
        );
    } else {
        println!(
            "one realization of this surface: error bars hold ray noise only, not the \
             variance between tiles (set surface.realizations for an ensemble)"
        );
    }
    println!(
        "{:>8} {:>8} {:>24} {:>9} {:>9} {:>9} {:>9}  leaked/invalid",
        "theta_i", "phi_i", "albedo (per channel)", "1 bounce", "2", "3", ">3"
    );
    for inc in &r.incidents {
        let t = &inc.tally;
        let albedo: Vec<String> = inc.albedo().iter().map(|a| format!("{a:.4}")).collect();
        let b = inc.albedo_by_bounce();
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
    let err = microsurf::run::accuracy::lobe_rel_stderr(&r.incidents);
    let t = |target: f64| microsurf::run::accuracy::time_for_error(err, tm.trace_s, target);
    if err.is_finite() {
        println!(
            "accuracy: lobe standard error {:.3} % (energy-weighted); 1 % would take {:.1} s and 0.1 % {:.0} s of tracing",
            100.0 * err,
            t(0.01),
            t(0.001)
        );
    } else {
        println!("accuracy: no lobe standard error (no bin holds 2 or more paths)");
    }
    println!("wrote {}", out.display());
}
