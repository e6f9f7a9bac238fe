//! Runs in pieces: shard K of N of a run, and the merge of shards into the run.
//!
//! A run's units of work are its ray batches ([`crate::report::partial::Plan`]); shard K of N
//! is the K-th of N contiguous, as-even-as-possible ranges of them. Each unit draws its rays
//! from streams keyed by its realization, direction and batch, and the batches' tallies are
//! added exactly, so the N shards merged are the one-process run bit for bit: the same
//! surfaces, the same paths and the same sums, rounded once.

use super::pipeline::{Progress, execute};
use crate::io::shard::{Piece, ShardDir, read_shard_dir};
use crate::report::RunReport;
use crate::report::partial::PartialRun;
use crate::scene::Scene;
use crate::{Error, Result};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// What `--shard` accepts.
const SHARD_ACCEPTED: &str = "K/N with whole numbers 0 <= K < N, e.g. 3/8";

/// Parses `K/N` (the `--shard` option).
pub fn parse_shard(text: &str) -> Result<Piece> {
    let bad = || Error::field("shard", format!("{text:?}"), SHARD_ACCEPTED);
    let (k, n) = text.split_once('/').ok_or_else(bad)?;
    let k: u64 = k.trim().parse().map_err(|_| bad())?;
    let n: u64 = n.trim().parse().map_err(|_| bad())?;
    if n == 0 || k >= n {
        return Err(bad());
    }
    Ok(Piece { k, n })
}

/// Checks that `scene` can be cut into `piece.n` shards: at least one unit each.
pub fn check_shard(scene: &Scene, piece: Piece) -> Result<()> {
    let plan = crate::report::partial::Plan::new(scene);
    if piece.n > plan.len() {
        return Err(Error::field(
            "shard",
            format!("{}/{}", piece.k, piece.n),
            format!(
                "at most {} shards: the run has {} units of work (realizations x incident \
                 directions x batches of {} rays)",
                plan.len(),
                plan.len(),
                crate::gonio::BATCH_RAYS
            ),
        ));
    }
    Ok(())
}

/// Simulates shard `piece` of `scene` on the current thread pool.
pub fn simulate_shard(scene: &Scene, piece: Piece, progress: Progress<'_>) -> Result<PartialRun> {
    check_shard(scene, piece)?;
    super::pipeline::check_memory(scene)?;
    let start = Instant::now();
    let mut state = PartialRun::new(scene, false);
    state.timing.threads = rayon::current_num_threads();
    let units = state.plan.shard(piece.k, piece.n);
    execute(&mut state, units, progress, &mut |_| Ok(false))?;
    state.timing.total_s = start.elapsed().as_secs_f64();
    Ok(state)
}

/// The shard directories named by `args`, in name order: each argument is a shard directory,
/// or a directory whose subdirectories are shard directories (so `merge shards/` and
/// `merge shards/*` both work).
pub fn shard_dirs(args: &[PathBuf]) -> Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    for a in args {
        if a.join("shard.json").exists() || !a.is_dir() {
            out.push(a.clone());
            continue;
        }
        let mut subs: Vec<PathBuf> = std::fs::read_dir(a)
            .map_err(|e| Error::io("reading", a, e))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.join("shard.json").exists())
            .collect();
        if subs.is_empty() {
            return Err(Error::RunFile {
                path: a.clone(),
                message: "is neither a shard directory nor a directory of shard directories".into(),
            });
        }
        subs.sort();
        out.extend(subs);
    }
    if out.is_empty() {
        return Err(Error::field(
            "shards",
            "\"\"",
            "at least one shard directory",
        ));
    }
    Ok(out)
}

/// What a merge made.
#[derive(Debug)]
pub enum Merged {
    /// Every shard was there: the finished run.
    Run(Box<RunReport>),
    /// Some were missing and a partial merge was asked for: the union, to merge further.
    Partial(Box<PartialRun>, Vec<Piece>),
}

/// Reads and merges shard directories. Refused (naming the directory): a directory that is not a
/// readable, undamaged shard of this version; shards of different scenes or shard counts; a
/// repeated or overlapping shard; and, unless `partial`, missing shards.
pub fn merge(dirs: &[PathBuf], partial: bool) -> Result<Merged> {
    let mut read: Vec<(PathBuf, ShardDir)> = Vec::with_capacity(dirs.len());
    for d in dirs {
        read.push((d.clone(), read_shard_dir(d)?));
    }
    let refuse = |path: &Path, message: String| Error::RunFile {
        path: path.to_path_buf(),
        message,
    };
    let (first_path, first) = &read[0];
    let scene = first.state.scene.clone();
    let n = match first.pieces.first() {
        Some(p) => p.n,
        None => {
            return Err(refuse(
                first_path,
                "holds no shard (a checkpoint is resumed with run --resume, not merged)".into(),
            ));
        }
    };
    let mut seen: Vec<(Piece, PathBuf)> = Vec::new();
    for (path, s) in &read {
        if s.state.scene != scene {
            return Err(refuse(
                path,
                format!(
                    "is a shard of another scene than {} (shards merge only with shards of the \
                     same scene)",
                    first_path.display()
                ),
            ));
        }
        for p in &s.pieces {
            if p.n != n {
                return Err(refuse(
                    path,
                    format!(
                        "is shard {}/{} but {} is of {n} shards",
                        p.k,
                        p.n,
                        first_path.display()
                    ),
                ));
            }
            if let Some((_, other)) = seen.iter().find(|(q, _)| q == p) {
                return Err(refuse(
                    path,
                    format!(
                        "repeats shard {}/{n}, which {} already holds",
                        p.k,
                        other.display()
                    ),
                ));
            }
            seen.push((*p, path.clone()));
        }
        // A shard holds exactly its pieces' units.
        let mut want: Vec<std::ops::Range<u64>> = Vec::new();
        let mut ks: Vec<u64> = s.pieces.iter().map(|p| p.k).collect();
        ks.sort_unstable();
        for k in ks {
            let r = s.state.plan.shard(k, n);
            match want.last_mut() {
                Some(last) if last.end == r.start => last.end = r.end,
                _ => want.push(r),
            }
        }
        if want != s.state.done {
            return Err(refuse(
                path,
                format!(
                    "holds units {:?}, not those of its shards ({want:?})",
                    s.state.done
                ),
            ));
        }
    }
    let missing: Vec<u64> = (0..n)
        .filter(|k| !seen.iter().any(|(p, _)| p.k == *k))
        .collect();
    read.sort_by_key(|(_, s)| s.state.done.first().map_or(0, |r| r.start));
    let mut pieces: Vec<Piece> = seen.into_iter().map(|(p, _)| p).collect();
    pieces.sort();
    let complete = missing.is_empty();
    if !complete && !partial {
        let list: Vec<String> = missing.iter().map(|k| format!("{k}/{n}")).collect();
        return Err(Error::field(
            "shards",
            format!("{} directories", dirs.len()),
            format!(
                "every shard of the run; missing: {} (or merge --partial to merge these into \
                 a shard of their own)",
                list.join(", ")
            ),
        ));
    }
    let mut state = PartialRun::new(&scene, complete);
    for (path, s) in read {
        state.merge(s.state).map_err(|e| refuse(&path, e))?;
    }
    if complete {
        let timing_total = state.timing.total_s;
        let report = state
            .finish(timing_total)
            .expect("every shard is in, so every unit is");
        Ok(Merged::Run(Box::new(report)))
    } else {
        Ok(Merged::Partial(Box::new(state), pieces))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shard_syntax() {
        assert_eq!(parse_shard("3/8").unwrap(), Piece { k: 3, n: 8 });
        for bad in ["", "3", "8/8", "1/0", "-1/4", "a/b", "1/2/3"] {
            let e = parse_shard(bad).unwrap_err().to_string();
            assert!(e.starts_with("shard = "), "{bad}: {e}");
        }
    }
}
