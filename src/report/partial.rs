//! A run in pieces: the plan that cuts a run into units of work, and the state of a run over
//! some of its units (a shard, a checkpoint), which merges exactly with the states of the
//! other units into the run.
//!
//! A run's units are its batches of rays ([`crate::gonio::batches`]), numbered realization by
//! realization, then incident direction by direction, then batch by batch. Every unit draws its
//! rays from streams keyed by (realization seed, direction, batch), and each unit's tally is
//! added exactly ([`crate::table::exact`]), so the state of any set of units is independent of
//! how they were grouped and the states of disjoint sets add up to the state of their union.
//!
//! A *cell* is one (realization, direction) pair. While some of its batches are missing its
//! sums are kept exact ([`Cell::Partial`]); once all are in they are rounded to the f64 tally a
//! one-process run has ([`Cell::Complete`]). A state that is to become a whole run *folds*
//! realizations into the ensemble's running means in realization order as soon as all of a
//! realization's cells are complete, so a run's memory does not grow with its realizations or
//! rays; a shard keeps its cells as they are, for the merge to fold.

use super::{EnsembleReport, RealizationReport, RunReport, Timing};
use crate::report::realization_rays;
use crate::scene::Scene;
use crate::table::exact::ExactTally;
use crate::table::{Binning, IncidentResult, ORDERS, Tally};
use crate::tile::SurfaceReport;
use std::collections::BTreeMap;
use std::ops::Range;

/// The units of work of a scene, in order.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Plan {
    directions: u64,
    /// Rays per direction of each realization.
    rays: Vec<u64>,
    /// First unit of each realization, and the total at the end.
    offsets: Vec<u64>,
}

/// One unit of work: batch `batch` of direction `direction` of realization `realization`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Unit {
    /// Realization number.
    pub realization: usize,
    /// Incident direction number.
    pub direction: usize,
    /// Batch number within the cell.
    pub batch: u64,
}

impl Plan {
    /// The plan of `scene`.
    pub fn new(scene: &Scene) -> Self {
        let r = scene.surface.realizations.max(1);
        let directions = scene.beam.incident.len() as u64;
        let rays: Vec<u64> = (0..r)
            .map(|k| realization_rays(scene.beam.rays, r, k))
            .collect();
        let mut offsets = Vec::with_capacity(r + 1);
        let mut at = 0u64;
        for &n in &rays {
            offsets.push(at);
            at += directions * crate::gonio::batches(n);
        }
        offsets.push(at);
        Self {
            directions,
            rays,
            offsets,
        }
    }

    /// Units in the run.
    pub fn len(&self) -> u64 {
        *self.offsets.last().expect("offsets end with the total")
    }

    /// True for a plan of no units (never for a valid scene).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Realizations in the run.
    pub fn realizations(&self) -> usize {
        self.rays.len()
    }

    /// Rays per direction of realization `r`.
    pub fn rays(&self, r: usize) -> u64 {
        self.rays[r]
    }

    /// Batches of each of realization `r`'s cells.
    pub fn batches(&self, r: usize) -> u64 {
        crate::gonio::batches(self.rays[r])
    }

    /// Unit number `i` (< [`Plan::len`]).
    pub fn unit(&self, i: u64) -> Unit {
        let r = self.offsets.partition_point(|&o| o <= i) - 1;
        let nb = self.batches(r);
        let local = i - self.offsets[r];
        Unit {
            realization: r,
            direction: (local / nb) as usize,
            batch: local % nb,
        }
    }

    /// Unit number of batch `batch` of cell (r, d).
    pub fn index(&self, r: usize, d: usize, batch: u64) -> u64 {
        self.offsets[r] + d as u64 * self.batches(r) + batch
    }

    /// The units of shard `k` of `n` (0 ≤ k < n ≤ len): contiguous, disjoint, covering the
    /// run, and as even as whole units allow.
    pub fn shard(&self, k: u64, n: u64) -> Range<u64> {
        let u = u128::from(self.len());
        let cut = |j: u64| (u * u128::from(j) / u128::from(n)) as u64;
        cut(k)..cut(k + 1)
    }

    /// The cells a range of units touches, in order, each with its batch range.
    pub fn cells(&self, units: Range<u64>) -> Vec<(usize, usize, Range<u64>)> {
        let mut out: Vec<(usize, usize, Range<u64>)> = Vec::new();
        let mut i = units.start;
        while i < units.end {
            let u = self.unit(i);
            let nb = self.batches(u.realization);
            let end_b = (u.batch + (units.end - i)).min(nb);
            out.push((u.realization, u.direction, u.batch..end_b));
            i += end_b - u.batch;
        }
        out
    }
}

/// One (realization, direction) cell's sums.
#[derive(Debug, Clone, PartialEq)]
pub enum Cell {
    /// Some batches, with exact sums.
    Partial {
        /// Batches summed (contiguous).
        batches: Range<u64>,
        /// Their exact sums.
        tally: ExactTally,
        /// Ray segments traced.
        segments: u64,
    },
    /// Every batch, rounded once: the cell's tally in a one-process run.
    Complete {
        /// The rounded tally.
        tally: Tally,
        /// Ray segments traced.
        segments: u64,
    },
}

/// Why two states do not add up.
pub type MergeError = String;

/// The state of a run over some of its units.
#[derive(Debug, Clone)]
pub struct PartialRun {
    /// The scene.
    pub scene: Scene,
    /// Its units.
    pub plan: Plan,
    /// Units summed, as sorted disjoint ranges.
    pub done: Vec<Range<u64>>,
    /// Cells not yet folded, by (realization, direction).
    pub cells: BTreeMap<(usize, usize), Cell>,
    /// Surface statistics of every realization built, by realization.
    pub surfaces: BTreeMap<usize, SurfaceReport>,
    /// Stage times summed over the pieces (total_s summed too).
    pub timing: Timing,
    fold: bool,
    folded: usize,
    incidents: Vec<IncidentResult>,
    members: Vec<RealizationReport>,
}

impl PartialRun {
    /// An empty state of `scene`. With `fold`, realizations are folded into the ensemble as
    /// soon as they are complete (a run, a merge); without, cells are kept (a shard).
    pub fn new(scene: &Scene, fold: bool) -> Self {
        Self {
            scene: scene.clone(),
            plan: Plan::new(scene),
            done: Vec::new(),
            cells: BTreeMap::new(),
            surfaces: BTreeMap::new(),
            timing: Timing::default(),
            fold,
            folded: 0,
            incidents: Vec::new(),
            members: Vec::new(),
        }
    }

    /// Units summed so far.
    pub fn units_done(&self) -> u64 {
        self.done.iter().map(|r| r.end - r.start).sum()
    }

    /// True when every unit of the plan is in.
    pub fn is_complete(&self) -> bool {
        self.units_done() == self.plan.len()
    }

    /// True when unit `i` is in.
    pub fn has_unit(&self, i: u64) -> bool {
        self.done.iter().any(|r| r.contains(&i))
    }

    fn mark_done(&mut self, units: Range<u64>) -> Result<(), MergeError> {
        if units.is_empty() {
            return Ok(());
        }
        if let Some(o) = self
            .done
            .iter()
            .find(|r| r.start < units.end && units.start < r.end)
        {
            return Err(format!(
                "units {}..{} overlap units {}..{} already merged",
                units.start, units.end, o.start, o.end
            ));
        }
        self.done.push(units);
        self.done.sort_by_key(|r| r.start);
        // Join neighbours.
        let mut joined: Vec<Range<u64>> = Vec::with_capacity(self.done.len());
        for r in self.done.drain(..) {
            match joined.last_mut() {
                Some(last) if last.end == r.start => last.end = r.end,
                _ => joined.push(r),
            }
        }
        self.done = joined;
        Ok(())
    }

    /// Records realization `r`'s surface statistics (the same for every piece that built it).
    pub fn add_surface(&mut self, r: usize, s: &SurfaceReport) -> Result<(), MergeError> {
        match self.surfaces.get(&r) {
            Some(old) if old != s => Err(format!(
                "realization {r}'s surface statistics differ between pieces"
            )),
            Some(_) => Ok(()),
            None => {
                if r >= self.folded {
                    self.surfaces.insert(r, s.clone());
                }
                Ok(())
            }
        }
    }

    /// Adds the batches `batches` of cell (r, d), summed exactly into `tally`, with their
    /// segments. The surface of realization `r` must have been added first (to fold it).
    pub fn add_batches(
        &mut self,
        r: usize,
        d: usize,
        batches: Range<u64>,
        tally: ExactTally,
        segments: u64,
    ) -> Result<(), MergeError> {
        self.check_cell(r, d)?;
        let nb = self.plan.batches(r);
        if batches.start >= batches.end || batches.end > nb {
            return Err(format!(
                "cell ({r}, {d}): batches {}..{} are not within 0..{nb}",
                batches.start, batches.end
            ));
        }
        let first = self.plan.index(r, d, batches.start);
        self.mark_done(first..first + (batches.end - batches.start))?;
        let cell = match self.cells.remove(&(r, d)) {
            None => Cell::Partial {
                batches,
                tally,
                segments,
            },
            Some(Cell::Partial {
                batches: have,
                tally: mut acc,
                segments: s,
            }) => {
                acc.merge(&tally);
                let joined = if have.end == batches.start {
                    have.start..batches.end
                } else if batches.end == have.start {
                    batches.start..have.end
                } else {
                    return Err(format!(
                        "cell ({r}, {d}): batches {}..{} do not adjoin {}..{}",
                        batches.start, batches.end, have.start, have.end
                    ));
                };
                Cell::Partial {
                    batches: joined,
                    tally: acc,
                    segments: s + segments,
                }
            }
            Some(Cell::Complete { .. }) => {
                return Err(format!("cell ({r}, {d}) is already complete"));
            }
        };
        let cell = match cell {
            Cell::Partial {
                batches,
                tally,
                segments,
            } if batches == (0..nb) => Cell::Complete {
                tally: tally.round(),
                segments,
            },
            c => c,
        };
        self.cells.insert((r, d), cell);
        self.fold_ready();
        Ok(())
    }

    /// Adds a complete cell's rounded tally (from a shard file).
    pub fn add_complete(
        &mut self,
        r: usize,
        d: usize,
        tally: Tally,
        segments: u64,
    ) -> Result<(), MergeError> {
        self.check_cell(r, d)?;
        if self.cells.contains_key(&(r, d)) {
            return Err(format!("cell ({r}, {d}) is given twice"));
        }
        let first = self.plan.index(r, d, 0);
        self.mark_done(first..first + self.plan.batches(r))?;
        self.cells
            .insert((r, d), Cell::Complete { tally, segments });
        self.fold_ready();
        Ok(())
    }

    fn check_cell(&self, r: usize, d: usize) -> Result<(), MergeError> {
        if r >= self.plan.realizations() || d as u64 >= self.plan.directions {
            return Err(format!(
                "cell ({r}, {d}) is not in a run of {} realizations x {} directions",
                self.plan.realizations(),
                self.plan.directions
            ));
        }
        if r < self.folded {
            return Err(format!("realization {r} is already complete"));
        }
        Ok(())
    }

    /// Adds another state of the same scene (a shard): its cells, surfaces and timing.
    pub fn merge(&mut self, o: PartialRun) -> Result<(), MergeError> {
        if o.scene != self.scene {
            return Err("it is a shard of another scene".into());
        }
        for (r, s) in &o.surfaces {
            self.add_surface(*r, s)?;
        }
        for ((r, d), cell) in o.cells {
            match cell {
                Cell::Partial {
                    batches,
                    tally,
                    segments,
                } => self.add_batches(r, d, batches, tally, segments)?,
                Cell::Complete { tally, segments } => self.add_complete(r, d, tally, segments)?,
            }
        }
        let t = &mut self.timing;
        t.surface_s += o.timing.surface_s;
        t.mesh_s += o.timing.mesh_s;
        t.accel_s += o.timing.accel_s;
        t.trace_s += o.timing.trace_s;
        t.total_s += o.timing.total_s;
        t.threads = t.threads.max(o.timing.threads);
        Ok(())
    }

    /// Folds every leading realization whose cells are all complete.
    fn fold_ready(&mut self) {
        if !self.fold {
            return;
        }
        let dirs = self.plan.directions as usize;
        while self.folded < self.plan.realizations() {
            let r = self.folded;
            let ready = self.surfaces.contains_key(&r)
                && (0..dirs)
                    .all(|d| matches!(self.cells.get(&(r, d)), Some(Cell::Complete { .. })));
            if !ready {
                return;
            }
            let mut results = Vec::with_capacity(dirs);
            for d in 0..dirs {
                let Some(Cell::Complete { tally, segments }) = self.cells.remove(&(r, d)) else {
                    unreachable!("checked complete");
                };
                results.push(IncidentResult::single(
                    self.scene.beam.incident[d],
                    self.scene.fold_replicates(&tally),
                    segments,
                ));
            }
            if self.incidents.is_empty() {
                self.incidents = results;
            } else {
                for (acc, x) in self.incidents.iter_mut().zip(&results) {
                    acc.add_realization(x);
                }
            }
            let surface = self.surfaces.remove(&r).expect("checked present");
            self.members.push(RealizationReport {
                index: r,
                seed: crate::rng::realization_seed(self.scene.seed, r),
                rays: self.plan.rays(r),
                surface,
                albedo: Vec::new(),
            });
            self.folded += 1;
        }
    }

    /// The finished run, once every unit is in (`None` before). `timing`'s rates are derived
    /// here from the summed stage times; `total_s` is the caller's.
    pub fn finish(mut self, total_s: f64) -> Option<RunReport> {
        if !self.fold || self.folded < self.plan.realizations() {
            return None;
        }
        let (incidents, orders) = if self.scene.table.orders {
            let c = self.scene.channel_count();
            let total = self
                .incidents
                .iter()
                .map(|i| i.channel_group(0, c))
                .collect();
            let orders = self
                .incidents
                .iter()
                .map(|i| (1..=ORDERS).map(|k| i.channel_group(k, c)).collect())
                .collect();
            (total, orders)
        } else {
            (self.incidents, Vec::new())
        };
        for (r, m) in self.members.iter_mut().enumerate() {
            m.albedo = incidents
                .iter()
                .map(|i| i.ensemble.albedo_of[r].clone())
                .collect();
        }
        let total: u64 = self.plan.rays.iter().sum::<u64>() * self.plan.directions;
        let segments: u64 = incidents.iter().map(|i| i.segments).sum();
        let mut timing = self.timing;
        timing.total_s = total_s;
        timing.rays_per_s = total as f64 / timing.trace_s.max(1e-9);
        timing.segments_per_s = segments as f64 / timing.trace_s.max(1e-9);
        let ensemble = EnsembleReport::new(self.members);
        Some(RunReport {
            version: env!("CARGO_PKG_VERSION").to_string(),
            scene: self.scene,
            surface: ensemble.surface(),
            ensemble,
            timing,
            incidents,
            orders,
        })
    }

    /// The binning of the scene's table.
    pub fn binning(&self) -> Binning {
        Binning::new(self.scene.table.theta_bins, self.scene.table.phi_bins)
    }
}
