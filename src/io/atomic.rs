//! Atomic installation of a run directory.
//!
//! Every file is written into a fresh hidden sibling of the target (`.{name}.tmp-{pid}-{n}`),
//! synced, and the whole directory is then renamed into place, so readers see either the old run
//! or the complete new one, never a half-written mix. A target that exists is replaced only when
//! it is an empty directory or a previous run directory (it holds `run.json`); anything else is
//! refused untouched. The staging directory is removed whenever the write does not complete.

use crate::{Error, Result};
use std::ffi::OsString;
use std::fs::{self, File};
use std::io::{BufWriter, ErrorKind};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// The file whose presence marks a directory as a microsurf run directory.
pub const MARKER: &str = "run.json";

/// Distinguishes sibling names made by one process.
static COUNTER: AtomicU64 = AtomicU64::new(0);

/// A temporary sibling directory of the output, removed on drop unless it was committed.
#[derive(Debug)]
pub struct Staging {
    dir: PathBuf,
    out: PathBuf,
    parent: PathBuf,
    name: OsString,
    committed: bool,
}

impl Staging {
    /// Checks that `out` may be written (absent, empty, or a previous run directory), creates its
    /// parent if needed and a fresh empty staging directory beside it.
    pub fn create(out: &Path) -> Result<Self> {
        let (parent, name) = split(out)?;
        replaceable(out)?;
        fs::create_dir_all(&parent).map_err(|e| Error::io("creating", &parent, e))?;
        for _ in 0..64 {
            let dir = sibling(&parent, &name, "tmp");
            match fs::create_dir(&dir) {
                Ok(()) => {
                    return Ok(Self {
                        dir,
                        out: out.to_path_buf(),
                        parent,
                        name,
                        committed: false,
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

    /// Writes file `name` in the staging directory through `f`, then flushes and syncs it.
    /// I/O errors name the file's final path inside the output directory.
    pub fn write_file(
        &self,
        name: &str,
        f: impl FnOnce(&mut BufWriter<File>) -> Result<()>,
    ) -> Result<()> {
        let shown = self.out.join(name);
        let file =
            File::create(self.dir.join(name)).map_err(|e| Error::io("creating", &shown, e))?;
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

    /// Puts the staging directory in place of the output. A previous run directory is moved
    /// aside first and removed once the new one is in place.
    pub fn commit(mut self) -> Result<()> {
        sync_dir(&self.dir)?;
        let out = self.out.clone();
        if replaceable(&out)? {
            let old = sibling(&self.parent, &self.name, "old");
            fs::rename(&out, &old).map_err(|e| Error::io("moving aside", &out, e))?;
            if let Err(e) = fs::rename(&self.dir, &out) {
                // Put the previous run back; the staging directory is removed on drop.
                let _ = fs::rename(&old, &out);
                return Err(Error::io("installing", &out, e));
            }
            self.committed = true;
            sync_dir(&self.parent)?;
            fs::remove_dir_all(&old).map_err(|e| Error::io("removing the previous run", old, e))?;
        } else {
            fs::rename(&self.dir, &out).map_err(|e| Error::io("installing", &out, e))?;
            self.committed = true;
        }
        sync_dir(&self.parent)
    }
}

impl Drop for Staging {
    fn drop(&mut self) {
        if !self.committed {
            let _ = fs::remove_dir_all(&self.dir);
        }
    }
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

/// Whether `out` exists (`true`) and may be replaced, or is absent (`false`). An error when it
/// exists and is neither an empty directory nor a run directory.
pub fn replaceable(out: &Path) -> Result<bool> {
    let refuse = |what: &str| Error::OutputDir {
        path: out.to_path_buf(),
        message: format!(
            "{what}, not a microsurf run directory (no {MARKER}); it will not be replaced"
        ),
    };
    let meta = match fs::symlink_metadata(out) {
        Ok(m) => m,
        Err(e) if e.kind() == ErrorKind::NotFound => return Ok(false),
        Err(e) => return Err(Error::io("inspecting", out, e)),
    };
    if meta.file_type().is_symlink() {
        return Err(refuse("is a symbolic link"));
    }
    if !meta.is_dir() {
        return Err(refuse("is a file"));
    }
    match fs::symlink_metadata(out.join(MARKER)) {
        Ok(m) if m.is_file() => return Ok(true),
        Ok(_) => {}
        Err(e) if e.kind() == ErrorKind::NotFound => {}
        Err(e) => return Err(Error::io("inspecting", out.join(MARKER), e)),
    }
    let mut entries = fs::read_dir(out).map_err(|e| Error::io("listing", out, e))?;
    match entries.next() {
        None => Ok(true),
        Some(_) => Err(refuse("is a directory with other files")),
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
    use std::io::Write;

    fn names(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn staging_is_a_hidden_sibling_and_commit_installs_it() {
        let tmp = tempfile::tempdir().unwrap();
        let out = tmp.path().join("run");
        let s = Staging::create(&out).unwrap();
        let staged = s.path().to_path_buf();
        assert_eq!(staged.parent(), Some(tmp.path()));
        let name = staged.file_name().unwrap().to_string_lossy().into_owned();
        assert!(name.starts_with(".run.tmp-"), "{name}");
        s.write_file(MARKER, |w| {
            w.write_all(b"{}")
                .map_err(|e| Error::io("writing", MARKER, e))
        })
        .unwrap();
        s.commit().unwrap();
        assert!(!staged.exists());
        assert_eq!(fs::read(out.join(MARKER)).unwrap(), b"{}");
        assert_eq!(names(tmp.path()), ["run"]);
    }

    #[test]
    fn dropped_staging_leaves_nothing_behind() {
        let tmp = tempfile::tempdir().unwrap();
        let s = Staging::create(&tmp.path().join("run")).unwrap();
        s.write_file("a.txt", |w| {
            w.write_all(b"x")
                .map_err(|e| Error::io("writing", "a.txt", e))
        })
        .unwrap();
        drop(s);
        assert!(names(tmp.path()).is_empty());
    }

    #[test]
    fn write_errors_name_the_final_path() {
        let tmp = tempfile::tempdir().unwrap();
        let out = tmp.path().join("run");
        let s = Staging::create(&out).unwrap();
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
    fn only_empty_and_run_directories_are_replaceable() {
        let tmp = tempfile::tempdir().unwrap();
        let p = tmp.path();
        assert!(!replaceable(&p.join("absent")).unwrap());
        fs::create_dir(p.join("empty")).unwrap();
        assert!(replaceable(&p.join("empty")).unwrap());
        fs::create_dir(p.join("run")).unwrap();
        fs::write(p.join("run").join(MARKER), "{}").unwrap();
        assert!(replaceable(&p.join("run")).unwrap());
        fs::create_dir(p.join("photos")).unwrap();
        fs::write(p.join("photos").join("a.jpg"), "x").unwrap();
        let e = replaceable(&p.join("photos")).unwrap_err().to_string();
        assert!(
            e.contains("not a microsurf run directory") && e.contains("will not be replaced"),
            "{e}"
        );
        fs::write(p.join("file"), "x").unwrap();
        assert!(matches!(
            replaceable(&p.join("file")),
            Err(Error::OutputDir { .. })
        ));
    }
}
