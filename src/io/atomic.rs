//! Atomic installation of an output directory (a run, a sweep, an accuracy study), and the
//! rules for when an existing directory may be replaced.
//!
//! Every file is written into a fresh hidden sibling of the target (`.{name}.tmp-{pid}-{n}`),
//! synced, and the whole directory is then renamed into place, so readers see either the old
//! output or the complete new one, never a half-written mix, and every file in it comes from
//! one command.
//!
//! **What may be replaced.** microsurf replaces a directory only when it can prove it wrote it:
//! the directory holds a marker file, [`MARKER`], whose first line is [`MAGIC`], whose second
//! names a format this build knows (`format 1`) and whose third the kind of output
//! (`kind run`, `kind sweep`, `kind accuracy`); and nothing else is inside but the files
//! microsurf writes into that kind of directory ([`DirKind::owns`]). A file of another name
//! (notes.txt, analysis/fit.py) is refused by name unless the caller forces the replacement
//! (`--force`), which then deletes it; a directory without a valid marker (even one holding a
//! `run.json`) is never replaced, forced or not. An absent or empty directory may be written.
//!
//! **Interruption.** A staging directory is removed when its [`Staging`] is dropped without
//! being committed, and [`remove_all_staging`] removes every live one (the binary calls it on
//! SIGINT, SIGTERM and SIGHUP). A process killed outright (SIGKILL, power loss) leaves its
//! staging directory behind: the next [`Staging::create`] for the same output removes the
//! staging directories of processes that no longer exist, and puts back a previous output that
//! was moved aside (`.{name}.old-{pid}-{n}`) when the process died before the new one was in
//! place.

use crate::{Error, Result};
use std::ffi::OsString;
use std::fs::{self, File};
use std::io::{BufWriter, ErrorKind, Read};
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};

/// The marker file that proves a directory was written by microsurf.
pub const MARKER: &str = ".microsurf";

/// The marker's first line.
pub const MAGIC: &str = "microsurf output directory";

/// The marker format this build writes and reads.
pub const FORMAT: u32 = 1;

/// The largest marker that is read (a valid one is about 50 bytes).
const MARKER_MAX_BYTES: u64 = 4096;

/// At most this many unexpected files are named in a refusal.
const NAMED_EXTRAS: usize = 10;

/// The files of a run directory besides its pictures ([`RUN_PICTURES`]): what `run` and
/// `compare` write into it.
pub const RUN_FILES: &[&str] = &[
    "run.json",
    "table.csv",
    "orders.csv",
    "table.exr",
    "surface.ply",
    "compare.csv",
    "compare.json",
];

/// The pictures of a run directory (`run`, `plot`), each as PNG and as SVG, in the order they
/// are drawn; a run directory holds them beside [`RUN_FILES`].
pub const RUN_PICTURES: [&str; 6] = [
    "lobes.png",
    "lobes.svg",
    "hemisphere.png",
    "hemisphere.svg",
    "spheres.png",
    "spheres.svg",
];

/// The files of a sweep directory besides its `alpha_*` run directories.
pub const SWEEP_FILES: &[&str] = &[
    "sweep.csv",
    "sweep.png",
    "sweep.svg",
    "orders.png",
    "orders.svg",
    "retro.png",
    "retro.svg",
];

/// The files of an accuracy study directory.
pub const ACCURACY_FILES: &[&str] = &["accuracy.csv", "accuracy.png", "accuracy.svg"];

/// The files of a shard directory (`run --shard`, a partial merge, a checkpoint).
pub const SHARD_FILES: &[&str] = &["shard.json", "tallies.bin"];

/// The files of a Smith study directory.
pub const SMITH_FILES: &[&str] = &["smith.csv", "smith.json", "smith.png", "smith.svg"];

/// What kind of output a directory holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DirKind {
    /// A run directory (`microsurf run`).
    Run,
    /// A roughness sweep: `alpha_*` run directories, sweep.csv and sweep.png.
    Sweep,
    /// An accuracy study: accuracy.csv and accuracy.png.
    Accuracy,
    /// A single-scattering Smith study: smith.csv, smith.json and smith.png.
    Smith,
    /// A shard of a run, a partial merge or a checkpoint: shard.json and tallies.bin.
    Shard,
}

impl DirKind {
    /// The word in the marker's `kind` line.
    pub fn name(self) -> &'static str {
        match self {
            DirKind::Run => "run",
            DirKind::Sweep => "sweep",
            DirKind::Accuracy => "accuracy",
            DirKind::Smith => "smith",
            DirKind::Shard => "shard",
        }
    }

    /// The kind in words, with its article.
    fn label(self) -> &'static str {
        match self {
            DirKind::Run => "a run",
            DirKind::Sweep => "a sweep",
            DirKind::Accuracy => "an accuracy study",
            DirKind::Smith => "a Smith study",
            DirKind::Shard => "a shard",
        }
    }

    fn from_name(s: &str) -> Option<Self> {
        [
            DirKind::Run,
            DirKind::Sweep,
            DirKind::Accuracy,
            DirKind::Smith,
            DirKind::Shard,
        ]
        .into_iter()
        .find(|k| k.name() == s)
    }

    fn files(self) -> &'static [&'static str] {
        match self {
            DirKind::Run => RUN_FILES,
            DirKind::Sweep => SWEEP_FILES,
            DirKind::Accuracy => ACCURACY_FILES,
            DirKind::Smith => SMITH_FILES,
            DirKind::Shard => SHARD_FILES,
        }
    }

    /// Whether a regular file called `name` directly inside a directory of this kind is one
    /// microsurf writes there: one of the kind's files, the marker, or the temporary file of an
    /// interrupted atomic write of one of them (`.{file}.tmp-{pid}-{n}`).
    pub fn owns(self, name: &str) -> bool {
        let pictures: &[&str] = if self == DirKind::Run {
            &RUN_PICTURES
        } else {
            &[]
        };
        let files = || self.files().iter().chain(pictures);
        name == MARKER
            || files().any(|f| *f == name || is_temp_of(name, f, "tmp"))
            || self.is_panel_figure(name)
    }

    /// How the single-panel figures (`--panels`) of this kind's figures begin.
    fn panel_prefixes(self) -> &'static [&'static str] {
        match self {
            DirKind::Run => &["panel-lobes-", "panel-hemisphere-"],
            DirKind::Sweep => &["panel-sweep-", "panel-orders-", "panel-retro-"],
            DirKind::Accuracy => &["panel-accuracy-"],
            DirKind::Smith => &["panel-smith-"],
            DirKind::Shard => &[],
        }
    }

    /// A single-panel figure of a directory of this kind (`--panels`: `panel-lobes-…` and
    /// `panel-hemisphere-…` in a run directory, `panel-sweep-…`, `panel-orders-…` and
    /// `panel-retro-…` in a sweep's, `panel-accuracy-…`, `panel-smith-…`; `.png` or `.svg`),
    /// or the temporary file of an interrupted write of one.
    fn is_panel_figure(self, name: &str) -> bool {
        let figure = |f: &str| {
            self.panel_prefixes().iter().any(|p| f.starts_with(p))
                && (f.ends_with(".png") || f.ends_with(".svg"))
                && !f.contains(['/', '\\'])
        };
        figure(name)
            || name.rfind(".tmp-").is_some_and(|k| {
                name.len() > 1 && figure(&name[1..k]) && is_temp_of(name, &name[1..k], "tmp")
            })
    }

    /// The per-α subdirectories of a sweep are run directories.
    fn owns_subdir(self, name: &str) -> bool {
        self == DirKind::Sweep && name.starts_with("alpha_")
    }
}

/// `.{base}.{kind}-{pid}-{n}` with decimal pid and n: (pid).
fn temp_pid(name: &str, base: &str, kind: &str) -> Option<u32> {
    let rest = name
        .strip_prefix('.')?
        .strip_prefix(base)?
        .strip_prefix('.')?
        .strip_prefix(kind)?
        .strip_prefix('-')?;
    let (pid, n) = rest.split_once('-')?;
    let digits = |s: &str| !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit());
    (digits(pid) && digits(n)).then(|| pid.parse().ok())?
}

fn is_temp_of(name: &str, base: &str, kind: &str) -> bool {
    temp_pid(name, base, kind).is_some()
}

/// Distinguishes sibling names made by one process.
static COUNTER: AtomicU64 = AtomicU64::new(0);

/// The staging directories of this process that are not yet committed or removed.
static LIVE: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

fn live() -> std::sync::MutexGuard<'static, Vec<PathBuf>> {
    LIVE.lock().unwrap_or_else(|e| e.into_inner())
}

/// Removes every staging directory of this process that is not committed, and keeps any later
/// one from being committed. For a signal handler that then ends the process: a commit in
/// progress finishes its renames first, so the output is the old one or the new one.
pub fn remove_all_staging() {
    let mut dirs = live();
    for d in dirs.drain(..) {
        // A writer may still be adding files: try a few times.
        for _ in 0..5 {
            if fs::remove_dir_all(&d).is_ok() || !d.exists() {
                break;
            }
        }
    }
    // Leave the lock poisoned-free but held until the process ends: no commit may follow.
    std::mem::forget(dirs);
}

/// A temporary sibling directory of the output, removed on drop unless it was committed.
#[derive(Debug)]
pub struct Staging {
    dir: PathBuf,
    out: PathBuf,
    parent: PathBuf,
    name: OsString,
    kind: DirKind,
    force: bool,
    committed: bool,
    /// The parent directories this staging created, deepest first (removed again, when empty,
    /// if the output is never installed).
    created: Vec<PathBuf>,
}

impl Staging {
    /// Checks that `out` may be written as a directory of `kind` ([`check_replaceable`]), cleans
    /// up what interrupted microsurf processes left beside it, creates its parent if needed and
    /// a fresh empty staging directory beside it. Call it before the work that fills it, so that
    /// a refusal comes before any simulation.
    pub fn create(out: &Path, kind: DirKind, force: bool) -> Result<Self> {
        let (parent, name) = split(out)?;
        if parent.is_dir() {
            clean_stale(&parent, &name, out);
        }
        check_replaceable(out, kind, force)?;
        let created: Vec<PathBuf> = parent
            .ancestors()
            .take_while(|p| !p.as_os_str().is_empty() && fs::symlink_metadata(p).is_err())
            .map(Path::to_path_buf)
            .collect();
        fs::create_dir_all(&parent).map_err(|e| Error::io("creating", &parent, e))?;
        for _ in 0..64 {
            let dir = sibling(&parent, &name, "tmp");
            let mut reg = live();
            match fs::create_dir(&dir) {
                Ok(()) => {
                    reg.push(dir.clone());
                    return Ok(Self {
                        dir,
                        out: out.to_path_buf(),
                        parent,
                        name,
                        kind,
                        force,
                        committed: false,
                        created,
                    });
                }
                Err(e) if e.kind() == ErrorKind::AlreadyExists => continue,
                Err(e) => return Err(Error::io("creating", dir, e)),
            }
        }
        Err(Error::OutputDir {
            path: out.to_path_buf(),
            message: "could not find a free name for a temporary directory beside it".into(),
        })
    }

    /// The staging directory itself.
    pub fn path(&self) -> &Path {
        &self.dir
    }

    /// The final output directory.
    pub fn out(&self) -> &Path {
        &self.out
    }

    /// Writes file `name` (a path relative to the output directory; parent directories are
    /// created) in the staging directory through `f`, then flushes and syncs it. I/O errors name
    /// the file's final path inside the output directory.
    pub fn write_file(
        &self,
        name: &str,
        f: impl FnOnce(&mut BufWriter<File>) -> Result<()>,
    ) -> Result<()> {
        let shown = self.out.join(name);
        let target = self.dir.join(name);
        if let Some(p) = target.parent() {
            fs::create_dir_all(p).map_err(|e| Error::io("creating", &shown, e))?;
        }
        let file = File::create(&target).map_err(|e| Error::io("creating", &shown, e))?;
        let mut w = BufWriter::new(file);
        f(&mut w).map_err(|e| match e {
            Error::Io { action, source, .. } => Error::Io {
                action,
                path: shown.clone(),
                source,
            },
            other => other,
        })?;
        let file = w
            .into_inner()
            .map_err(|e| Error::io("writing", &shown, e.into_error()))?;
        file.sync_all().map_err(|e| Error::io("syncing", &shown, e))
    }

    /// Writes the marker of a directory of `kind` at `sub` (relative to the output directory;
    /// "" for the output itself). [`Staging::commit`] writes the output's own marker.
    pub fn write_marker(&self, sub: &str, kind: DirKind) -> Result<()> {
        let name = if sub.is_empty() {
            MARKER.to_string()
        } else {
            format!("{sub}/{MARKER}")
        };
        self.write_file(&name, |w| {
            use std::io::Write;
            write!(
                w,
                "{MAGIC}\nformat {FORMAT}\nkind {}\nversion {}\n",
                kind.name(),
                env!("CARGO_PKG_VERSION")
            )
            .map_err(|e| Error::io("writing", MARKER, e))
        })
    }

    /// Puts the staging directory in place of the output, after writing its marker and checking
    /// once more that the output may be replaced. A previous output is moved aside first and
    /// removed once the new one is in place.
    pub fn commit(mut self) -> Result<()> {
        self.write_marker("", self.kind)?;
        sync_dir(&self.dir)?;
        let out = self.out.clone();
        let mut reg = live();
        if !reg.contains(&self.dir) {
            // Interrupted: the staging directory is gone and the process is ending.
            return Err(Error::OutputDir {
                path: out,
                message: "interrupted before the output was installed".into(),
            });
        }
        // Another process writing the same output may install its own between this one's
        // moving the previous output aside and installing: then the output is that process's,
        // and this one moves it aside in turn (a few times at most), so the last to install
        // wins and no moved-aside directory is left behind.
        let mut attempt = 0;
        let old = loop {
            let old = if check_replaceable(&out, self.kind, self.force)? {
                let old = sibling(&self.parent, &self.name, "old");
                fs::rename(&out, &old).map_err(|e| Error::io("moving aside", &out, e))?;
                Some(old)
            } else {
                None
            };
            match fs::rename(&self.dir, &out) {
                Ok(()) => break old,
                Err(e) => {
                    if let Some(old) = &old
                        && fs::rename(old, &out).is_err()
                    {
                        // The output was installed by another process meanwhile: the previous
                        // one is superseded either way.
                        let _ = fs::remove_dir_all(old);
                    }
                    attempt += 1;
                    if attempt < 8 && fs::symlink_metadata(&out).is_ok() {
                        continue;
                    }
                    // The staging directory is removed on drop.
                    return Err(Error::io("installing", &out, e));
                }
            }
        };
        self.committed = true;
        reg.retain(|d| d != &self.dir);
        drop(reg);
        sync_dir(&self.parent)?;
        if let Some(old) = old {
            fs::remove_dir_all(&old)
                .map_err(|e| Error::io("removing the previous output", old, e))?;
        }
        Ok(())
    }
}

impl Drop for Staging {
    fn drop(&mut self) {
        if !self.committed {
            let _ = fs::remove_dir_all(&self.dir);
            live().retain(|d| d != &self.dir);
            for p in &self.created {
                let _ = fs::remove_dir(p);
            }
        }
    }
}

/// Writes one file atomically: `bytes` go to a fresh hidden sibling of `path`
/// (`.{name}.tmp-{pid}-{n}`, a temporary [`DirKind::owns`] recognises), which is synced and
/// renamed over `path`, so a reader sees the old file or the complete new one. The temporary is
/// removed on failure. For the files `compare` and `plot` add to an existing run directory, and
/// for single files inside a staging directory.
pub fn write_file_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    use std::io::Write;
    let (parent, name) = split(path)?;
    let tmp = sibling(&parent, &name, "tmp");
    let result = (|| {
        let mut f = File::create(&tmp).map_err(|e| Error::io("creating", path, e))?;
        f.write_all(bytes)
            .map_err(|e| Error::io("writing", path, e))?;
        f.sync_all().map_err(|e| Error::io("syncing", path, e))?;
        fs::rename(&tmp, path).map_err(|e| Error::io("installing", path, e))
    })();
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    result
}

/// `out`'s parent directory (`.` for a bare name) and final name component.
fn split(out: &Path) -> Result<(PathBuf, OsString)> {
    let name = out.file_name().ok_or_else(|| Error::OutputDir {
        path: out.to_path_buf(),
        message: "the path has no final name component".into(),
    })?;
    let parent = match out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    Ok((parent, name.to_os_string()))
}

/// A fresh hidden sibling name: `.{name}.{kind}-{pid}-{n}`.
fn sibling(parent: &Path, name: &OsString, kind: &str) -> PathBuf {
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let mut s = OsString::from(".");
    s.push(name);
    s.push(format!(".{kind}-{}-{n}", std::process::id()));
    parent.join(s)
}

/// Whether process `pid` may still be running. Without a process table to look in (no
/// `/proc`), every process counts as running, so nothing of another process is removed.
fn process_alive(pid: u32) -> bool {
    let proc = Path::new("/proc");
    !proc.join("self").exists() || proc.join(pid.to_string()).exists()
}

/// Removes the staging directories that dead microsurf processes left beside `out`, and puts
/// back a previous output that a dead process moved aside but did not replace.
fn clean_stale(parent: &Path, name: &OsString, out: &Path) {
    let Some(name) = name.to_str() else { return };
    let Ok(entries) = fs::read_dir(parent) else {
        return;
    };
    let me = std::process::id();
    for e in entries.flatten() {
        let Some(n) = e.file_name().to_str().map(str::to_owned) else {
            continue;
        };
        let is_dir = e.file_type().is_ok_and(|t| t.is_dir());
        for kind in ["tmp", "old"] {
            let Some(pid) = temp_pid(&n, name, kind) else {
                continue;
            };
            if !is_dir || pid == me || process_alive(pid) {
                continue;
            }
            let path = e.path();
            if kind == "old" && fs::symlink_metadata(out).is_err() {
                let _ = fs::rename(&path, out);
            } else {
                let _ = fs::remove_dir_all(&path);
            }
        }
    }
}

/// What an existing directory holds, as far as replacing it goes.
enum Found {
    /// A microsurf directory of this kind: the paths inside it (relative) that it does not own.
    Ours(Vec<PathBuf>),
    /// A microsurf directory of another kind.
    Other(DirKind),
    /// No valid marker: why not.
    Foreign(String),
}

/// Reads `dir`'s marker: its kind, or why it is not a valid marker.
fn read_marker(dir: &Path) -> std::result::Result<DirKind, String> {
    let path = dir.join(MARKER);
    let meta = match fs::symlink_metadata(&path) {
        Ok(m) => m,
        Err(e) if e.kind() == ErrorKind::NotFound => return Err(format!("no {MARKER} marker")),
        Err(e) => return Err(format!("its {MARKER} marker cannot be inspected ({e})")),
    };
    if !meta.is_file() || meta.len() > MARKER_MAX_BYTES {
        return Err(format!("its {MARKER} is not a microsurf marker"));
    }
    let mut text = String::new();
    File::open(&path)
        .and_then(|f| f.take(MARKER_MAX_BYTES).read_to_string(&mut text))
        .map_err(|e| format!("its {MARKER} marker cannot be read ({e})"))?;
    let mut lines = text.lines();
    if lines.next() != Some(MAGIC) {
        return Err(format!("its {MARKER} is not a microsurf marker"));
    }
    match lines.next().and_then(|l| l.strip_prefix("format ")) {
        Some(v) if v == FORMAT.to_string() => {}
        Some(v) => {
            return Err(format!(
                "its {MARKER} marker has format {v:.20}, and this microsurf knows format {FORMAT}"
            ));
        }
        None => return Err(format!("its {MARKER} marker has no format line")),
    }
    lines
        .next()
        .and_then(|l| l.strip_prefix("kind "))
        .and_then(DirKind::from_name)
        .ok_or_else(|| format!("its {MARKER} marker names no known kind of output"))
}

/// Inspects an existing directory that microsurf may or may not have written as `kind`.
fn inspect(dir: &Path, kind: DirKind) -> Result<Found> {
    let found = match read_marker(dir) {
        Ok(k) if k == kind => k,
        Ok(k) => return Ok(Found::Other(k)),
        Err(why) => return Ok(Found::Foreign(why)),
    };
    let mut extras = Vec::new();
    let mut names: Vec<(OsString, fs::FileType)> = Vec::new();
    for e in fs::read_dir(dir).map_err(|e| Error::io("listing", dir, e))? {
        let e = e.map_err(|e| Error::io("listing", dir, e))?;
        let t = e
            .file_type()
            .map_err(|err| Error::io("inspecting", e.path(), err))?;
        names.push((e.file_name(), t));
    }
    names.sort_by(|a, b| a.0.cmp(&b.0));
    for (n, t) in names {
        let s = n.to_str();
        if t.is_file() && s.is_some_and(|s| found.owns(s)) {
            continue;
        }
        if t.is_dir() && s.is_some_and(|s| found.owns_subdir(s)) {
            match inspect(&dir.join(&n), DirKind::Run)? {
                Found::Ours(inner) => {
                    extras.extend(inner.into_iter().map(|p| Path::new(&n).join(p)));
                    continue;
                }
                Found::Other(_) | Found::Foreign(_) => {}
            }
        }
        extras.push(PathBuf::from(&n));
    }
    Ok(Found::Ours(extras))
}

/// Whether `out` exists (`true`) and may be replaced by a directory of `kind`, or is absent
/// (`false`). An error ([`Error::OutputDir`]) when it exists and is neither empty nor provably a
/// microsurf directory of `kind`, or (unless `force`) holds files microsurf did not write.
pub fn check_replaceable(out: &Path, kind: DirKind, force: bool) -> Result<bool> {
    let what = kind.label();
    let refuse = |message: String| Error::OutputDir {
        path: out.to_path_buf(),
        message,
    };
    let meta = match fs::symlink_metadata(out) {
        Ok(m) => m,
        Err(e) if e.kind() == ErrorKind::NotFound => return Ok(false),
        Err(e) => return Err(Error::io("inspecting", out, e)),
    };
    if meta.file_type().is_symlink() {
        return Err(refuse(format!(
            "is a symbolic link, not {what} directory of microsurf; it will not be replaced"
        )));
    }
    if !meta.is_dir() {
        return Err(refuse(format!(
            "is a file, not {what} directory of microsurf; it will not be replaced"
        )));
    }
    if fs::read_dir(out)
        .map_err(|e| Error::io("listing", out, e))?
        .next()
        .is_none()
    {
        return Ok(true);
    }
    match inspect(out, kind)? {
        Found::Ours(extras) if extras.is_empty() || force => Ok(true),
        Found::Ours(extras) => {
            let mut named: Vec<String> = extras
                .iter()
                .take(NAMED_EXTRAS)
                .map(|p| p.display().to_string())
                .collect();
            if extras.len() > NAMED_EXTRAS {
                named.push(format!("and {} more", extras.len() - NAMED_EXTRAS));
            }
            Err(refuse(format!(
                "is {what} directory of microsurf, but it also holds files microsurf did not write: {}; move them elsewhere, or pass --force to replace the directory and delete them",
                named.join(", ")
            )))
        }
        Found::Other(k) => Err(refuse(format!(
            "is {} directory of microsurf, not {what} directory; it will not be replaced",
            k.label()
        ))),
        Found::Foreign(why) => Err(refuse(format!(
            "is a directory with other files and {why}, so it is not a directory microsurf wrote; it will not be replaced (choose another --out, or empty it yourself)"
        ))),
    }
}

/// Makes a directory's entries durable (a no-op where directories cannot be opened as files).
fn sync_dir(dir: &Path) -> Result<()> {
    #[cfg(unix)]
    {
        let d = File::open(dir).map_err(|e| Error::io("opening", dir, e))?;
        d.sync_all().map_err(|e| Error::io("syncing", dir, e))?;
    }
    #[cfg(not(unix))]
    let _ = dir;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixtures::io::names;
    use std::io::Write;

    fn write(s: &Staging, name: &str, bytes: &[u8]) {
        s.write_file(name, |w| {
            w.write_all(bytes).map_err(|e| Error::io("writing", "x", e))
        })
        .unwrap();
    }

    /// A committed run directory at `out` holding run.json.
    fn run_dir(out: &Path) {
        let s = Staging::create(out, DirKind::Run, false).unwrap();
        write(&s, "run.json", b"{}");
        s.commit().unwrap();
    }

    #[test]
    fn a_single_file_is_replaced_atomically_and_leaves_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.png");
        write_file_atomic(&p, b"one").unwrap();
        write_file_atomic(&p, b"two").unwrap();
        assert_eq!(fs::read(&p).unwrap(), b"two");
        assert_eq!(names(dir.path()), ["a.png"]);
        let missing = dir.path().join("no").join("a.png");
        assert!(write_file_atomic(&missing, b"x").is_err());
        assert_eq!(names(dir.path()), ["a.png"]);
    }

    #[test]
    fn staging_is_a_hidden_sibling_and_commit_installs_it_with_its_marker() {
        let tmp = tempfile::tempdir().unwrap();
        let out = tmp.path().join("run");
        let s = Staging::create(&out, DirKind::Run, false).unwrap();
        let staged = s.path().to_path_buf();
        assert_eq!(staged.parent(), Some(tmp.path()));
        let name = staged.file_name().unwrap().to_string_lossy().into_owned();
        assert!(name.starts_with(".run.tmp-"), "{name}");
        write(&s, "run.json", b"{}");
        s.commit().unwrap();
        assert!(!staged.exists());
        assert_eq!(fs::read(out.join("run.json")).unwrap(), b"{}");
        assert_eq!(names(&out), [MARKER, "run.json"]);
        assert_eq!(read_marker(&out), Ok(DirKind::Run));
        assert_eq!(names(tmp.path()), ["run"]);
    }

    #[test]
    fn dropped_staging_leaves_nothing_behind() {
        let tmp = tempfile::tempdir().unwrap();
        let s = Staging::create(&tmp.path().join("run"), DirKind::Run, false).unwrap();
        write(&s, "a/b.txt", b"x");
        drop(s);
        assert!(names(tmp.path()).is_empty());
        // Nor the parents it had to create.
        let s = Staging::create(&tmp.path().join("p/q/run"), DirKind::Run, false).unwrap();
        drop(s);
        assert!(names(tmp.path()).is_empty());
    }

    #[test]
    fn write_errors_name_the_final_path() {
        let tmp = tempfile::tempdir().unwrap();
        let out = tmp.path().join("run");
        let s = Staging::create(&out, DirKind::Run, false).unwrap();
        let err = s
            .write_file("x.bin", |_| {
                Err(Error::io(
                    "writing",
                    "x.bin",
                    std::io::Error::other("disk full"),
                ))
            })
            .unwrap_err();
        match err {
            Error::Io { path, .. } => assert_eq!(path, out.join("x.bin")),
            e => panic!("unexpected {e}"),
        }
    }

    #[test]
    fn a_foreign_run_json_does_not_make_a_run_directory() {
        let tmp = tempfile::tempdir().unwrap();
        let p = tmp.path().join("proj");
        fs::create_dir(&p).unwrap();
        fs::write(p.join("run.json"), r#"{"my":"config"}"#).unwrap();
        fs::write(p.join("thesis.tex"), "precious").unwrap();
        for force in [false, true] {
            let e = Staging::create(&p, DirKind::Run, force).unwrap_err();
            let msg = e.to_string();
            assert!(
                msg.contains("no .microsurf marker") && msg.contains("will not be replaced"),
                "{msg}"
            );
        }
        assert_eq!(names(&p), ["run.json", "thesis.tex"]);
        assert_eq!(names(tmp.path()), ["proj"]);
    }

    #[test]
    fn markers_are_checked_for_magic_format_and_kind() {
        let tmp = tempfile::tempdir().unwrap();
        let p = tmp.path().join("d");
        fs::create_dir(&p).unwrap();
        fs::write(p.join("run.json"), "{}").unwrap();
        let cases = [
            ("", "not a microsurf marker"),
            ("microsurf output directory\n", "no format line"),
            (
                "microsurf output directory\nformat 2\nkind run\n",
                "format 2",
            ),
            (
                "microsurf output directory\nformat 1\nkind photos\n",
                "no known kind",
            ),
            ("my notes\nformat 1\nkind run\n", "not a microsurf marker"),
        ];
        for (text, want) in cases {
            fs::write(p.join(MARKER), text).unwrap();
            let msg = check_replaceable(&p, DirKind::Run, true)
                .unwrap_err()
                .to_string();
            assert!(msg.contains(want), "{text:?}: {msg}");
        }
        fs::write(
            p.join(MARKER),
            "microsurf output directory\nformat 1\nkind run\n",
        )
        .unwrap();
        assert!(check_replaceable(&p, DirKind::Run, false).unwrap());
        let msg = check_replaceable(&p, DirKind::Sweep, true)
            .unwrap_err()
            .to_string();
        assert!(
            msg.contains("is a run directory of microsurf, not a sweep"),
            "{msg}"
        );
    }

    #[test]
    fn extra_files_are_named_and_only_force_replaces_them() {
        let tmp = tempfile::tempdir().unwrap();
        let out = tmp.path().join("run");
        run_dir(&out);
        fs::write(out.join("notes.txt"), "mine").unwrap();
        fs::create_dir(out.join("analysis")).unwrap();
        fs::write(out.join("analysis").join("fit.py"), "mine").unwrap();
        let msg = Staging::create(&out, DirKind::Run, false)
            .unwrap_err()
            .to_string();
        assert!(
            msg.contains("analysis, notes.txt") && msg.contains("--force"),
            "{msg}"
        );
        assert_eq!(names(&out), [MARKER, "analysis", "notes.txt", "run.json"]);
        let s = Staging::create(&out, DirKind::Run, true).unwrap();
        write(&s, "table.csv", b"x");
        s.commit().unwrap();
        assert_eq!(names(&out), [MARKER, "table.csv"]);
    }

    #[test]
    fn a_sweep_owns_its_run_directories_and_names_extras_inside_them() {
        let tmp = tempfile::tempdir().unwrap();
        let out = tmp.path().join("sweep");
        let s = Staging::create(&out, DirKind::Sweep, false).unwrap();
        write(&s, "alpha_0.1/run.json", b"{}");
        s.write_marker("alpha_0.1", DirKind::Run).unwrap();
        write(&s, "sweep.csv", b"a");
        s.commit().unwrap();
        assert!(check_replaceable(&out, DirKind::Sweep, false).unwrap());
        fs::write(out.join("alpha_0.1").join("notes.txt"), "mine").unwrap();
        let msg = check_replaceable(&out, DirKind::Sweep, false)
            .unwrap_err()
            .to_string();
        assert!(msg.contains("alpha_0.1/notes.txt"), "{msg}");
        // A run directory is not a sweep, nor a sweep a run.
        assert!(check_replaceable(&out, DirKind::Run, true).is_err());
    }

    #[test]
    fn temporaries_of_interrupted_writes_are_owned() {
        assert!(DirKind::Run.owns(".compare.csv.tmp-123-0"));
        assert!(DirKind::Run.owns("lobes.png"));
        assert!(!DirKind::Run.owns(".compare.csv.tmp-123-"));
        assert!(!DirKind::Run.owns(".notes.txt.tmp-1-0"));
        assert!(DirKind::Run.owns("panel-lobes-ti30-plane.svg"));
        assert!(DirKind::Run.owns("panel-hemisphere-ti30-pi45.png"));
        assert!(DirKind::Run.owns(".panel-lobes-ti30-plane.png.tmp-12-3"));
        assert!(!DirKind::Run.owns("panel-lobes-notes.txt"));
        assert!(!DirKind::Run.owns(".panel-lobes-ti30-plane.png.tmp-12-"));
        assert!(!DirKind::Sweep.owns("panel-lobes-ti30-plane.png"));
        assert!(DirKind::Sweep.owns("panel-sweep-a0.3.png"));
        assert!(DirKind::Sweep.owns("panel-retro-1.svg"));
        assert!(DirKind::Accuracy.owns("panel-accuracy-full.png"));
        assert!(DirKind::Smith.owns(".panel-smith-separable.svg.tmp-7-1"));
        assert!(!DirKind::Smith.owns("panel-accuracy-full.png"));
        assert!(!DirKind::Shard.owns("panel-lobes-ti30-plane.png"));
        assert!(!DirKind::Run.owns("sweep.csv"));
        assert!(DirKind::Accuracy.owns("accuracy.png"));
    }

    #[test]
    fn stale_staging_of_dead_processes_is_removed_and_a_moved_aside_run_restored() {
        if !Path::new("/proc/self").exists() {
            eprintln!("skipped: no process table to tell dead processes");
            return;
        }
        // A pid that is not running: one past the kernel's largest, which never exists.
        let dead = fs::read_to_string("/proc/sys/kernel/pid_max")
            .ok()
            .and_then(|s| s.trim().parse::<u32>().ok())
            .unwrap_or(4_194_304)
            + 1;
        assert!(!process_alive(dead));
        let tmp = tempfile::tempdir().unwrap();
        let out = tmp.path().join("run");
        let stale = tmp.path().join(format!(".run.tmp-{dead}-0"));
        fs::create_dir(&stale).unwrap();
        fs::write(stale.join("table.csv"), vec![0u8; 1000]).unwrap();
        // The previous run, moved aside by a process that died before installing its own.
        let aside = tmp.path().join(format!(".run.old-{dead}-1"));
        fs::create_dir(&aside).unwrap();
        fs::write(aside.join("run.json"), "previous").unwrap();
        fs::write(
            aside.join(MARKER),
            format!("{MAGIC}\nformat {FORMAT}\nkind run\n"),
        )
        .unwrap();
        // Another live process's staging directory (ours, under another name) is kept.
        let other = tmp.path().join(".other.tmp-1-0");
        fs::create_dir(&other).unwrap();
        let s = Staging::create(&out, DirKind::Run, false).unwrap();
        assert!(!stale.exists());
        assert!(!aside.exists());
        assert_eq!(
            fs::read_to_string(out.join("run.json")).unwrap(),
            "previous"
        );
        assert!(other.exists());
        drop(s);
    }

    #[test]
    fn staging_taken_from_the_registry_is_never_committed() {
        // What remove_all_staging does to each directory, without holding the registry (which
        // would block every later commit of this test process); the signal itself is tested
        // on the binary (tests/output_dirs.rs).
        let tmp = tempfile::tempdir().unwrap();
        let s = Staging::create(&tmp.path().join("run"), DirKind::Run, false).unwrap();
        assert!(live().contains(&s.dir));
        let dir = s.dir.clone();
        live().retain(|d| d != &dir);
        let e = s.commit().unwrap_err().to_string();
        assert!(e.contains("interrupted"), "{e}");
        assert!(!dir.exists());
        assert!(!tmp.path().join("run").exists());
    }
}
