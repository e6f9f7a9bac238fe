//! Hand-built reports, tables and meshes shared by the unit tests of every module (compiled
//! for tests only).

/// Reports and meshes for the io tests.
pub(crate) mod io {
    /// The sorted names of `dir`'s entries.
    pub fn names(dir: &std::path::Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    use crate::mesh::Mesh;
    use crate::report::{EnsembleReport, IncidentResult, RunReport, SurfaceReport, Timing};
    use crate::scene::*;
    use crate::table::{Binning, Tally};
    use glam::DVec3;

    /// Two incident directions, a 2 × 4 binning (θo edges 0°, 45°, 90°), channels "r" and "g",
    /// 100 launched paths each.
    pub fn report() -> RunReport {
        let incident = vec![
            Incident {
                theta_i_deg: 30.0,
                phi_i_deg: 0.0,
            },
            Incident {
                theta_i_deg: 60.0,
                phi_i_deg: 90.0,
            },
        ];
        let scene = Scene {
            seed: 42,
            surface: SurfaceSpec {
                alpha_x: 0.3,
                alpha_y: 0.3,
                correlation_length: 0.05,
                points: 1000,
                pattern: Pattern::Jittered,
                realizations: 1,
                spectrum: crate::surface::Spectrum::Gaussian,
                orientation_deg: 0.0,
                heightmap: None,
            },
            effects: Effects {
                shadowing: true,
                masking: true,
                max_bounces: 3,
            },
            material: Material {
                channels: vec!["r".into(), "g".into()],
                facet: crate::scene::FacetModel::Mirror,
                fresnel: Fresnel::Schlick { f0: vec![0.9, 0.5] },
            },
            beam: Beam {
                rays: 100,
                incident: incident.clone(),
                sampling: crate::scene::Sampling::Independent,
                replicates: 1,
            },
            table: TableSpec {
                theta_bins: 2,
                phi_bins: 4,
                orders: false,
            },
        };
        let incidents: Vec<IncidentResult> = incident
            .iter()
            .enumerate()
            .map(|(i, &inc)| {
                let mut tally = Tally::new(Binning::new(2, 4), 2, 3);
                tally.counters.launched = 100;
                for k in 0..60u32 {
                    let bin = (k as usize * 3 + i) % 8;
                    tally.add_escaped(bin, 1 + k % 3, &[0.9 - 0.001 * k as f64, 0.5]);
                }
                tally.counters.terminated = 40;
                tally.edge_skips = 3;
                IncidentResult::single(inc, tally, 250 + i as u64)
            })
            .collect();
        let surface = SurfaceReport {
            alpha_requested: 0.3,
            alpha_measured: 0.29,
            alpha_x_requested: 0.3,
            alpha_y_requested: 0.3,
            alpha_x_measured: 0.28,
            alpha_y_measured: 0.3,
            orientation_deg_requested: 0.0,
            orientation_deg_measured: None,
            orientation_deg_field: None,
            alpha_field: 0.295,
            points: 998,
            points_requested: 1000,
            duplicates_merged: 2,
            triangles: 1996,
            modes: 64,
            points_per_correlation_length: 1.58,
            height_min: -0.1,
            height_max: 0.12,
            height_rms: 0.03,
            heightmap: None,
        };
        let albedo: Vec<Vec<f64>> = incidents.iter().map(IncidentResult::albedo).collect();
        RunReport {
            version: "0.1.0".into(),
            ensemble: EnsembleReport::one_tile(
                scene.seed,
                scene.beam.rays,
                surface.clone(),
                albedo,
            ),
            scene,
            surface,
            timing: Timing {
                trace_s: 0.5,
                total_s: 1.0,
                rays_per_s: 400.0,
                threads: 2,
                ..Timing::default()
            },
            incidents,
            orders: Vec::new(),
        }
    }

    /// A one-vertex torus: two triangles covering the unit square, both crossing the border.
    pub fn one_vertex_torus() -> Mesh {
        Mesh {
            vertices: vec![DVec3::new(0.25, 0.25, 0.0)],
            triangles: vec![[0, 0, 0], [0, 0, 0]],
            shifts: vec![[[0, 0], [1, 0], [1, 1]], [[0, 0], [1, 1], [0, 1]]],
        }
    }
}

/// Tables for the plot and tabulated-BRDF tests.
pub(crate) mod tables {
    use crate::report::SurfaceReport;
    use crate::report::{IncidentTable, RunTable};
    use crate::scene::*;
    use crate::table::{Binning, Counters};
    use glam::DVec3;

    /// A Beckmann-like lobe: D(h) / (4 cos θi cos θo) with slope parameters `ax`, `ay`, plus
    /// a diffuse floor of 0.02 / sr.
    pub fn lobe(ax: f64, ay: f64, wi: DVec3, wo: DVec3) -> f64 {
        let h = (wi + wo).normalize();
        let c2 = h.z * h.z;
        let e = (h.x * h.x / (ax * ax) + h.y * h.y / (ay * ay)) / c2;
        let d = (-e).exp() / (std::f64::consts::PI * ax * ay * c2 * c2);
        d / (4.0 * wi.z * wo.z.max(1e-3)) + 0.02
    }

    /// An isotropic run table whose bins hold [`lobe`] evaluated at the bin centres, for the
    /// incident directions `(θi°, φi°)` and `(theta_bins, phi_bins)`. One channel, "r".
    pub fn synthetic_table(alpha: f64, incident: &[(f64, f64)], bins: (usize, usize)) -> RunTable {
        synthetic_anisotropic(alpha, alpha, incident, bins)
    }

    /// [`synthetic_table`] with αx = `ax`, αy = `ay`.
    pub fn synthetic_anisotropic(
        ax: f64,
        ay: f64,
        incident: &[(f64, f64)],
        bins: (usize, usize),
    ) -> RunTable {
        let alpha = ((ax * ax + ay * ay) / 2.0).sqrt();
        let binning = Binning::new(bins.0, bins.1);
        let incidents: Vec<Incident> = incident
            .iter()
            .map(|&(t, p)| Incident {
                theta_i_deg: t,
                phi_i_deg: p,
            })
            .collect();
        let tables: Vec<IncidentTable> = incidents
            .iter()
            .map(|&inc| {
                let wi = crate::geometry::direction_deg(inc.theta_i_deg, inc.phi_i_deg);
                let mut brdf = Vec::with_capacity(binning.len());
                for ti in 0..bins.0 {
                    for pi in 0..bins.1 {
                        let t = (ti as f64 + 0.5) * 90.0 / bins.0 as f64;
                        let p = (pi as f64 + 0.5) * 360.0 / bins.1 as f64;
                        brdf.push(lobe(ax, ay, wi, crate::geometry::direction_deg(t, p)));
                    }
                }
                let n = brdf.len();
                IncidentTable {
                    incident: inc,
                    counters: Counters {
                        launched: 1000,
                        escaped: 1000,
                        ..Counters::default()
                    },
                    albedo: vec![1.0],
                    albedo_stderr: vec![0.0],
                    albedo_stderr_ray: vec![0.0],
                    albedo_by_bounce: vec![1.0],
                    stderr_ray: brdf.iter().map(|f| 0.05 * f).collect(),
                    stderr: brdf.iter().map(|f| 0.05 * f).collect(),
                    brdf,
                    rays: vec![10; n],
                    segments: 0,
                    edge_skips: 0,
                }
            })
            .collect();
        let surface = SurfaceReport {
            alpha_requested: alpha,
            alpha_measured: alpha,
            alpha_x_requested: ax,
            alpha_y_requested: ay,
            alpha_x_measured: ax,
            alpha_y_measured: ay,
            orientation_deg_requested: 0.0,
            orientation_deg_measured: None,
            orientation_deg_field: None,
            alpha_field: alpha,
            points: 1024,
            points_requested: 1024,
            duplicates_merged: 0,
            triangles: 2048,
            modes: 10,
            points_per_correlation_length: 1.6,
            height_min: -0.1,
            height_max: 0.1,
            height_rms: 0.03,
            heightmap: None,
        };
        RunTable {
            version: "test".into(),
            scene: Scene {
                seed: 1,
                surface: SurfaceSpec {
                    alpha_x: ax,
                    alpha_y: ay,
                    correlation_length: 0.05,
                    points: 1024,
                    pattern: Pattern::Jittered,
                    realizations: 1,
                    spectrum: crate::surface::Spectrum::Gaussian,
                    orientation_deg: 0.0,
                    heightmap: None,
                },
                effects: Effects {
                    shadowing: true,
                    masking: true,
                    max_bounces: 8,
                },
                material: Material {
                    channels: vec!["r".into()],
                    facet: crate::scene::FacetModel::Mirror,
                    fresnel: Fresnel::None {
                        reflectance: vec![1.0],
                    },
                },
                beam: Beam {
                    rays: 1000,
                    incident: incidents,
                    sampling: crate::scene::Sampling::Independent,
                    replicates: 1,
                },
                table: TableSpec {
                    theta_bins: bins.0,
                    phi_bins: bins.1,
                    orders: false,
                },
            },
            surface: surface.clone(),
            ensemble: crate::report::EnsembleReport::one_tile(
                1,
                1000,
                surface.clone(),
                vec![vec![1.0]; tables.len()],
            ),
            timing: Default::default(),
            binning,
            incidents: tables,
            orders: Vec::new(),
        }
    }
}
