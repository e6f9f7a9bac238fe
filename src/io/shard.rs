//! Shard directories: the state of a run over some of its units ([`PartialRun`]), written so
//! that it merges without loss. `run --shard K/N` writes one, `merge --partial` writes the
//! union of several, and a checkpoint is one.
//!
//! A shard directory holds `shard.json` (what it is: format, version, scene and its digest, the
//! pieces and units it covers, surface statistics, timing, and the digest of the tallies) and
//! `tallies.bin` (the sums, little-endian):
//!
//! ```text
//! magic      b"microsurf tallies\n" (18 bytes), then u32 format version (1), u32 cell count
//! per cell   u32 realization, u32 direction, u8 kind (0 complete, 1 partial),
//!            u64 first batch, u64 end batch, u64 segments,
//!            u64 launched, escaped, terminated, leaked, invalid, edge_skips,
//!            u64 rays per bin (bins),
//!            then five arrays: Σw and Σw² (bins × channels each), albedo Σw and Σw² (channels
//!            each), Σw of the first channel by bounce (max_bounces):
//!            a complete cell's values as f64; a partial cell's as u8 n then n f64 partials
//!            (the exact sum's non-overlapping expansion, see `table::exact`).
//! ```
//!
//! Reading checks everything: the marker, the format version, the microsurf version, the scene
//! against its digest, the tallies against theirs, every count and length against the scene's
//! shape, and that the cells are exactly the units the shard says it covers.

use super::atomic::{DirKind, Staging};
use super::digest;
use crate::report::Timing;
use crate::report::partial::{Cell, PartialRun};
use crate::scene::Scene;
use crate::table::exact::{ExactSum, ExactTally};
use crate::table::{Counters, Tally};
use crate::tile::SurfaceReport;
use crate::{Error, Result};
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::ops::Range;
use std::path::Path;

/// The shard format this build writes and reads.
pub const SHARD_FORMAT: u32 = 1;

const MAGIC: &[u8; 18] = b"microsurf tallies\n";

/// Largest shard.json read (scene and surfaces of up to 1024 realizations fit many times).
const MAX_JSON_BYTES: u64 = 64 << 20;

/// One piece of a run: shard `k` of `n`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
pub struct Piece {
    /// Shard number, from 0.
    pub k: u64,
    /// Shards the run was cut into.
    pub n: u64,
}

/// A shard directory read back.
#[derive(Debug, Clone)]
pub struct ShardDir {
    /// The pieces it holds (one for `run --shard`, several for a partial merge; none for a
    /// checkpoint).
    pub pieces: Vec<Piece>,
    /// Its state.
    pub state: PartialRun,
}

#[derive(Serialize, Deserialize)]
struct SurfaceEntry {
    realization: usize,
    surface: SurfaceReport,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct ShardJson {
    format: String,
    format_version: u32,
    version: String,
    pieces: Vec<Piece>,
    units: Vec<[u64; 2]>,
    units_total: u64,
    scene_sha256: String,
    tallies_sha256: String,
    tallies_bytes: u64,
    surfaces: Vec<SurfaceEntry>,
    timing: Timing,
    scene: serde_json::Value,
}

/// SHA-256 of the scene's JSON form (as run.json and shard.json hold it).
pub fn scene_digest(scene: &Scene) -> Result<String> {
    let text = serde_json::to_string(scene).map_err(|e| Error::Encode {
        what: "shard.json".into(),
        message: e.to_string(),
    })?;
    Ok(sha256(text.as_bytes()))
}

/// Writes `state` (holding `pieces`) as a shard directory at `out`, atomically (staged, then
/// renamed into place). `force` as for a run directory.
pub fn write_shard_dir(
    state: &PartialRun,
    pieces: &[Piece],
    out: &Path,
    force: bool,
) -> Result<()> {
    let stage = Staging::create(out, DirKind::Shard, force)?;
    let mut bytes = Vec::new();
    write_tallies(state, &mut bytes).map_err(|e| Error::io("writing", "tallies.bin", e))?;
    let tallies_sha256 = sha256(&bytes);
    let tallies_bytes = bytes.len() as u64;
    stage.write_file("tallies.bin", |w| {
        w.write_all(&bytes)
            .map_err(|e| Error::io("writing", "tallies.bin", e))
    })?;
    let json = ShardJson {
        format: "microsurf shard".into(),
        format_version: SHARD_FORMAT,
        version: env!("CARGO_PKG_VERSION").into(),
        pieces: pieces.to_vec(),
        units: state.done.iter().map(|r| [r.start, r.end]).collect(),
        units_total: state.plan.len(),
        scene_sha256: scene_digest(&state.scene)?,
        tallies_sha256,
        tallies_bytes,
        surfaces: state
            .surfaces
            .iter()
            .map(|(r, s)| SurfaceEntry {
                realization: *r,
                surface: s.clone(),
            })
            .collect(),
        timing: state.timing.clone(),
        scene: serde_json::to_value(&state.scene).map_err(|e| Error::Encode {
            what: "shard.json".into(),
            message: e.to_string(),
        })?,
    };
    stage.write_file("shard.json", |w| {
        serde_json::to_writer_pretty(&mut *w, &json).map_err(|e| Error::Encode {
            what: "shard.json".into(),
            message: e.to_string(),
        })?;
        w.write_all(b"\n")
            .map_err(|e| Error::io("writing", "shard.json", e))
    })?;
    stage.commit()
}

fn sha256(bytes: &[u8]) -> String {
    let mut h = digest::HashingWriter::new(std::io::sink());
    h.write_all(bytes).expect("a sink takes every byte");
    h.finish()
}

fn write_tallies(state: &PartialRun, w: &mut impl Write) -> std::io::Result<()> {
    w.write_all(MAGIC)?;
    w.write_all(&SHARD_FORMAT.to_le_bytes())?;
    w.write_all(&(state.cells.len() as u32).to_le_bytes())?;
    let u64s = |w: &mut dyn Write, v: &[u64]| -> std::io::Result<()> {
        for x in v {
            w.write_all(&x.to_le_bytes())?;
        }
        Ok(())
    };
    for (&(r, d), cell) in &state.cells {
        w.write_all(&(r as u32).to_le_bytes())?;
        w.write_all(&(d as u32).to_le_bytes())?;
        let nb = state.plan.batches(r);
        let (kind, batches, segments, counts) = match cell {
            Cell::Complete { tally, segments } => (0u8, 0..nb, *segments, tally),
            Cell::Partial {
                batches,
                tally,
                segments,
            } => (1u8, batches.clone(), *segments, tally.counts()),
        };
        w.write_all(&[kind])?;
        u64s(w, &[batches.start, batches.end, segments])?;
        let c = counts.counters;
        u64s(
            w,
            &[
                c.launched,
                c.escaped,
                c.terminated,
                c.leaked,
                c.invalid,
                counts.edge_skips,
            ],
        )?;
        u64s(w, &counts.rays)?;
        match cell {
            Cell::Complete { tally, .. } => {
                for v in [
                    &tally.sum_w,
                    &tally.sum_w2,
                    &tally.albedo_w,
                    &tally.albedo_w2,
                    &tally.by_bounce,
                ] {
                    for x in v.iter() {
                        w.write_all(&x.to_le_bytes())?;
                    }
                }
            }
            Cell::Partial { tally, .. } => {
                for v in tally.sums() {
                    for s in v {
                        let p = s.partials();
                        w.write_all(&[p.len() as u8])?;
                        for x in &p {
                            w.write_all(&x.to_le_bytes())?;
                        }
                    }
                }
            }
        }
    }
    Ok(())
}

/// Reads and checks a shard directory.
pub fn read_shard_dir(dir: &Path) -> Result<ShardDir> {
    let bad = |message: String| Error::RunFile {
        path: dir.to_path_buf(),
        message,
    };
    match super::atomic::check_replaceable(dir, DirKind::Shard, false) {
        Ok(true) => {}
        Ok(false) => return Err(bad("is not a shard directory (it does not exist)".into())),
        Err(e) => {
            return Err(bad(format!(
                "is not a shard directory written by microsurf run --shard or merge --partial ({e})"
            )));
        }
    }
    let json_path = dir.join("shard.json");
    let text = read_limited(&json_path, MAX_JSON_BYTES)?;
    let json: ShardJson = serde_json::from_slice(&text).map_err(|e| Error::RunFile {
        path: json_path.clone(),
        message: format!("not a valid shard.json: {e}"),
    })?;
    let badj = |message: String| Error::RunFile {
        path: json_path.clone(),
        message,
    };
    if json.format != "microsurf shard" || json.format_version != SHARD_FORMAT {
        return Err(badj(format!(
            "format {:?} version {}; this microsurf reads \"microsurf shard\" version {SHARD_FORMAT}",
            json.format, json.format_version
        )));
    }
    if json.version != env!("CARGO_PKG_VERSION") {
        return Err(badj(format!(
            "written by microsurf {}; this is microsurf {} (shards merge only with the version \
             that wrote them, which guarantees the same paths)",
            json.version,
            env!("CARGO_PKG_VERSION")
        )));
    }
    let scene = Scene::from_json_value(json.scene.clone(), &json_path.display().to_string())?;
    if scene_digest(&scene)? != json.scene_sha256 {
        return Err(badj(
            "scene_sha256 is not the digest of its scene: the file was edited or damaged".into(),
        ));
    }
    let mut state = PartialRun::new(&scene, false);
    if json.units_total != state.plan.len() {
        return Err(badj(format!(
            "units_total = {} but its scene has {} units",
            json.units_total,
            state.plan.len()
        )));
    }
    for p in &json.pieces {
        if p.n == 0 || p.k >= p.n || p.n > state.plan.len() {
            return Err(badj(format!(
                "piece {}/{} is not a shard of a run of {} units",
                p.k,
                p.n,
                state.plan.len()
            )));
        }
    }
    let tallies_path = dir.join("tallies.bin");
    let bytes = read_limited(&tallies_path, json.tallies_bytes.saturating_add(1))?;
    let badt = |message: String| Error::RunFile {
        path: tallies_path.clone(),
        message,
    };
    if bytes.len() as u64 != json.tallies_bytes {
        return Err(badt(format!(
            "{} bytes but shard.json says {}: truncated or replaced",
            bytes.len(),
            json.tallies_bytes
        )));
    }
    if sha256(&bytes) != json.tallies_sha256 {
        return Err(badt(
            "its SHA-256 is not shard.json's tallies_sha256: damaged".into(),
        ));
    }
    for s in json.surfaces {
        if s.realization >= state.plan.realizations() {
            return Err(badj(format!(
                "surfaces: realization {} is not in a run of {}",
                s.realization,
                state.plan.realizations()
            )));
        }
        state
            .add_surface(s.realization, &s.surface)
            .map_err(&badj)?;
    }
    read_tallies(&bytes, &mut state).map_err(badt)?;
    let units: Vec<Range<u64>> = json.units.iter().map(|[a, b]| *a..*b).collect();
    if units != state.done {
        return Err(badj(format!(
            "units {:?} are not the units its tallies hold ({:?})",
            units, state.done
        )));
    }
    for &(r, _) in state.cells.keys() {
        if !state.surfaces.contains_key(&r) {
            return Err(badj(format!(
                "has tallies of realization {r} but not its surface statistics"
            )));
        }
    }
    state.timing = json.timing;
    Ok(ShardDir {
        pieces: json.pieces,
        state,
    })
}

fn read_limited(path: &Path, max: u64) -> Result<Vec<u8>> {
    use std::io::Read;
    let f = std::fs::File::open(path).map_err(|e| Error::io("reading", path, e))?;
    let mut v = Vec::new();
    f.take(max.saturating_add(1))
        .read_to_end(&mut v)
        .map_err(|e| Error::io("reading", path, e))?;
    if v.len() as u64 > max {
        return Err(Error::RunFile {
            path: path.to_path_buf(),
            message: format!("larger than the {max} bytes expected"),
        });
    }
    Ok(v)
}

/// A cursor over tallies.bin whose reads fail with the offset instead of panicking.
struct Cursor<'a> {
    b: &'a [u8],
    at: usize,
}

impl Cursor<'_> {
    fn take(&mut self, n: usize) -> Result<&[u8], String> {
        let end = self.at.checked_add(n).filter(|&e| e <= self.b.len());
        let Some(end) = end else {
            return Err(format!(
                "truncated: {n} more bytes expected at offset {}",
                self.at
            ));
        };
        let s = &self.b[self.at..end];
        self.at = end;
        Ok(s)
    }
    fn u8(&mut self) -> Result<u8, String> {
        Ok(self.take(1)?[0])
    }
    fn u32(&mut self) -> Result<u32, String> {
        Ok(u32::from_le_bytes(
            self.take(4)?.try_into().expect("4 bytes"),
        ))
    }
    fn u64(&mut self) -> Result<u64, String> {
        Ok(u64::from_le_bytes(
            self.take(8)?.try_into().expect("8 bytes"),
        ))
    }
    fn f64(&mut self) -> Result<f64, String> {
        let at = self.at;
        let x = f64::from_le_bytes(self.take(8)?.try_into().expect("8 bytes"));
        if !x.is_finite() {
            return Err(format!("a sum that is not finite ({x}) at offset {at}"));
        }
        Ok(x)
    }
}

fn read_tallies(bytes: &[u8], state: &mut PartialRun) -> Result<(), String> {
    let mut c = Cursor { b: bytes, at: 0 };
    if c.take(MAGIC.len())? != MAGIC {
        return Err("does not start with the tallies magic".into());
    }
    let v = c.u32()?;
    if v != SHARD_FORMAT {
        return Err(format!(
            "format version {v}; this microsurf reads {SHARD_FORMAT}"
        ));
    }
    let cells = c.u32()?;
    let binning = state.binning();
    let channels = state.scene.tally_channels();
    let bounces = state.scene.effects.max_bounces;
    let shape = Tally::new(binning, channels, bounces);
    for _ in 0..cells {
        let r = c.u32()? as usize;
        let d = c.u32()? as usize;
        let kind = c.u8()?;
        let (b0, b1, segments) = (c.u64()?, c.u64()?, c.u64()?);
        let mut t = shape.clone();
        let counters = Counters {
            launched: c.u64()?,
            escaped: c.u64()?,
            terminated: c.u64()?,
            leaked: c.u64()?,
            invalid: c.u64()?,
        };
        t.counters = counters;
        t.edge_skips = c.u64()?;
        for x in t.rays.iter_mut() {
            *x = c.u64()?;
        }
        let cell = format!("cell ({r}, {d})");
        if r >= state.plan.realizations() {
            return Err(format!("{cell}: no such realization"));
        }
        if !counters.balanced() || t.rays.iter().sum::<u64>() != counters.escaped {
            return Err(format!(
                "{cell}: its counters do not add up (launched {}, escaped {}, rays per bin {})",
                counters.launched,
                counters.escaped,
                t.rays.iter().sum::<u64>()
            ));
        }
        let rays_r = state.plan.rays(r);
        let want: u64 = (b0..b1.min(state.plan.batches(r)))
            .map(|b| crate::gonio::batch_rays(rays_r, b))
            .sum();
        if counters.launched != want {
            return Err(format!(
                "{cell}: launched = {} but batches {b0}..{b1} hold {want} rays",
                counters.launched
            ));
        }
        match kind {
            0 => {
                if (b0, b1) != (0, state.plan.batches(r)) {
                    return Err(format!("{cell}: complete but batches {b0}..{b1}"));
                }
                for v in [
                    &mut t.sum_w,
                    &mut t.sum_w2,
                    &mut t.albedo_w,
                    &mut t.albedo_w2,
                    &mut t.by_bounce,
                ] {
                    for x in v.iter_mut() {
                        *x = c.f64()?;
                    }
                }
                state
                    .add_complete(r, d, t, segments)
                    .map_err(|e| format!("{cell}: {e}"))?;
            }
            1 => {
                let lens = [
                    shape.sum_w.len(),
                    shape.sum_w2.len(),
                    shape.albedo_w.len(),
                    shape.albedo_w2.len(),
                    shape.by_bounce.len(),
                ];
                let mut sums: [Vec<ExactSum>; 5] = Default::default();
                for (k, &n) in lens.iter().enumerate() {
                    let mut v = Vec::with_capacity(n);
                    for _ in 0..n {
                        let m = c.u8()? as usize;
                        let mut p = Vec::with_capacity(m);
                        for _ in 0..m {
                            p.push(c.f64()?);
                        }
                        v.push(ExactSum::from_partials(&p));
                    }
                    sums[k] = v;
                }
                let exact = ExactTally::from_parts(t, sums).expect("lengths from the shape");
                state
                    .add_batches(r, d, b0..b1, exact, segments)
                    .map_err(|e| format!("{cell}: {e}"))?;
            }
            k => return Err(format!("{cell}: kind {k} is neither 0 nor 1")),
        }
    }
    if c.at != bytes.len() {
        return Err(format!("{} bytes after the last cell", bytes.len() - c.at));
    }
    Ok(())
}
