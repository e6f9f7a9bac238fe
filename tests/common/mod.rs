//! Shared builders for the integration tests.
#![allow(dead_code)]

use microsurf::engine::mesh::{Mesh, triangulate};
use microsurf::engine::surface::{Heightfield, points};
use microsurf::scene::*;

/// A surface spec with the given α and point count (correlation length 0.1, jittered).
pub fn spec(alpha: f64, points: usize) -> SurfaceSpec {
    SurfaceSpec {
        alpha_x: alpha,
        alpha_y: alpha,
        correlation_length: 0.1,
        points,
        pattern: Pattern::Jittered,
        realizations: 1,
        spectrum: microsurf::scene::Spectrum::Gaussian,
        orientation_deg: 0.0,
        heightmap: None,
    }
}

/// The mesh of `spec` under `seed`.
pub fn mesh(spec: &SurfaceSpec, seed: u64) -> Mesh {
    let hf = Heightfield::gaussian(spec, seed).unwrap();
    let t = triangulate(&points::generate(spec.pattern, spec.points, seed)).unwrap();
    let h = hf.heights(&t.points);
    Mesh::from_triangulation(t, &h)
}

/// The seed of the scenes [`scene`] and [`parts`] build.
pub const SCENE_SEED: u64 = 7;

/// A validated scene with incident directions `theta_deg` at φi = 0, reflectance 1 on three
/// channels, seeded [`SCENE_SEED`].
pub fn scene(
    surface: SurfaceSpec,
    effects: Effects,
    theta_deg: &[f64],
    rays: u64,
    bins: (usize, usize),
) -> Scene {
    parts(surface, effects, theta_deg, rays, bins)
        .validate()
        .expect("a valid test scene")
}

/// The parts of [`scene`], to edit before validating them.
pub fn parts(
    surface: SurfaceSpec,
    effects: Effects,
    theta_deg: &[f64],
    rays: u64,
    bins: (usize, usize),
) -> SceneParts {
    SceneParts {
        seed: SCENE_SEED,
        surface,
        effects,
        material: Material {
            channels: vec!["r".into(), "g".into(), "b".into()],
            facet: microsurf::scene::FacetModel::Mirror,
            fresnel: Fresnel::None {
                reflectance: vec![1.0; 3],
            },
        },
        beam: Beam {
            rays,
            incident: theta_deg
                .iter()
                .map(|&t| Incident {
                    theta_i_deg: t,
                    phi_i_deg: 0.0,
                })
                .collect(),
            sampling: microsurf::scene::Sampling::Independent,
            replicates: 1,
        },
        table: TableSpec {
            theta_bins: bins.0,
            phi_bins: bins.1,
            orders: false,
        },
    }
}

pub fn effects(shadowing: bool, masking: bool, max_bounces: u32) -> Effects {
    Effects {
        shadowing,
        masking,
        max_bounces,
    }
}

/// Runs the microsurf binary with `args` in `cwd`: (exit code, stdout, stderr).
pub fn microsurf(args: &[&str], cwd: &std::path::Path) -> (i32, String, String) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_microsurf"))
        .args(args)
        .current_dir(cwd)
        .output()
        .expect("run microsurf");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// The sorted names of `dir`'s entries.
pub fn names(dir: &std::path::Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}
