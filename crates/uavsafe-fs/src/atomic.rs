//! Atomic files and folders: the one way the project writes.
//!
//! A file `DIR/STEM.EXT` is written as `DIR/.STEM.tmp-PID-N.EXT` (PID = the writing process, N = a
//! process-wide counter, so no two writers, threads or processes, share a temporary; the extension
//! stays last for encoders that pick the format by it), fsynced, renamed over `DIR/STEM.EXT`, and
//! `DIR` is fsynced so the rename itself survives a power loss. A folder is built the same way
//! under a temporary name, every file and folder in it fsynced, then renamed to its final name
//! (an existing one is swapped out in one step where the OS can, `renameat2(RENAME_EXCHANGE)` on
//! Linux) and its parent fsynced. A reader therefore sees the old content or the new, never a
//! part: whatever is found under a final name is complete.
//!
//! A process killed mid-write leaves its temporary behind; the next writer of the same final name
//! removes the temporaries of processes that are no longer running (a live writer's are kept).

use std::ffi::OsStr;
use std::fs::{self, File, OpenOptions};
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use crate::error::FsError;

/// Between a final name's stem and the writer's `PID-N` in a temporary name.
const MARK: &str = ".tmp-";

/// Process-wide counter of temporaries (the N of `.STEM.tmp-PID-N.EXT`).
static NEXT: AtomicU64 = AtomicU64::new(0);

/// A final path split into what its temporaries are named from.
struct Target {
    parent: PathBuf,
    stem: String,
    ext: Option<String>,
}

impl Target {
    fn new(path: &Path) -> Result<Self, FsError> {
        let bad = |msg| FsError::Path {
            path: path.to_path_buf(),
            msg,
        };
        let name = path.file_name().ok_or_else(|| {
            bad("has no file name; expected a path that ends in a file or folder name")
        })?;
        let name = Path::new(
            name.to_str()
                .ok_or_else(|| bad("file name is not UTF-8; expected a UTF-8 name"))?,
        );
        let stem = name
            .file_stem()
            .and_then(OsStr::to_str)
            .unwrap_or_default()
            .to_string();
        let ext = name.extension().and_then(OsStr::to_str).map(str::to_string);
        let parent = match path.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        Ok(Target { parent, stem, ext })
    }

    /// A fresh temporary name of this target, in the same folder.
    fn temporary(&self) -> PathBuf {
        let n = NEXT.fetch_add(1, Ordering::Relaxed);
        let mut name = format!(".{}{MARK}{}-{n}", self.stem, std::process::id());
        if let Some(e) = &self.ext {
            name.push('.');
            name.push_str(e);
        }
        self.parent.join(name)
    }

    /// The PID in `name` when `name` is one of this target's temporaries.
    fn writer_of(&self, name: &str) -> Option<u32> {
        let rest = name.strip_prefix('.')?.strip_prefix(self.stem.as_str())?;
        let mut rest = rest.strip_prefix(MARK)?;
        if let Some(e) = &self.ext {
            rest = rest.strip_suffix(e.as_str())?.strip_suffix('.')?;
        }
        let (pid, n) = rest.split_once('-')?;
        let digits = |s: &str| !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit());
        (digits(pid) && digits(n)).then(|| pid.parse().ok())?
    }

    /// Removes the temporaries of this target left by writers that are no longer running. Best
    /// effort: what cannot be listed or removed stays (it is never read as the final file).
    fn remove_stale(&self) {
        let Ok(entries) = fs::read_dir(&self.parent) else {
            return;
        };
        for e in entries.flatten() {
            let name = e.file_name();
            let Some(pid) = name.to_str().and_then(|n| self.writer_of(n)) else {
                continue;
            };
            if process_alive(pid) {
                continue;
            }
            let p = e.path();
            let _ = match e.file_type() {
                Ok(t) if t.is_dir() => fs::remove_dir_all(&p),
                _ => fs::remove_file(&p),
            };
        }
    }
}

/// `true` unless process `pid` is known not to run (this process counts as running: its own
/// temporaries may be in use by another thread).
fn process_alive(pid: u32) -> bool {
    if pid == std::process::id() {
        return true;
    }
    #[cfg(unix)]
    {
        let Ok(pid) = libc::pid_t::try_from(pid) else {
            return true;
        };
        // SAFETY: signal 0 only checks that the process exists; nothing is sent.
        if unsafe { libc::kill(pid, 0) } == 0 {
            return true;
        }
        io::Error::last_os_error().raw_os_error() != Some(libc::ESRCH)
    }
    #[cfg(not(unix))]
    {
        true
    }
}

/// `true` when `name` is the name of a temporary of this module (`.STEM.tmp-PID-N[.EXT]`), for
/// readers that list a folder and must skip writes in progress or left by a killed process.
pub fn is_temporary_name(name: &OsStr) -> bool {
    let Some(n) = name.to_str() else {
        return false;
    };
    let Some(i) = n.rfind(MARK).filter(|_| n.starts_with('.')) else {
        return false;
    };
    let rest = &n[i + MARK.len()..];
    let id = rest.split_once('.').map_or(rest, |(id, _)| id);
    let digits = |s: &str| !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit());
    id.split_once('-')
        .is_some_and(|(pid, k)| digits(pid) && digits(k))
}

/// fsync of a folder, so that the entries created or renamed in it are on disk.
fn sync_dir(dir: &Path) -> Result<(), FsError> {
    #[cfg(unix)]
    {
        File::open(dir)
            .and_then(|d| d.sync_all())
            .map_err(|e| FsError::io(dir, "fsync of the folder", e))
    }
    #[cfg(not(unix))]
    {
        // Folders cannot be opened for fsync here; the rename is as durable as the OS makes it.
        let _ = dir;
        Ok(())
    }
}

/// fsync of an existing file.
fn sync_file(path: &Path) -> Result<(), FsError> {
    OpenOptions::new()
        .write(true)
        .open(path)
        .and_then(|f| f.sync_all())
        .map_err(|e| FsError::io(path, "fsync", e))
}

/// fsync of every file and folder under `dir`, and of `dir` itself.
fn sync_tree(dir: &Path) -> Result<(), FsError> {
    let entries = fs::read_dir(dir).map_err(|e| FsError::io(dir, "listing the folder", e))?;
    for e in entries {
        let e = e.map_err(|e| FsError::io(dir, "listing the folder", e))?;
        let t = e
            .file_type()
            .map_err(|err| FsError::io(e.path(), "reading the file type", err))?;
        if t.is_dir() {
            sync_tree(&e.path())?;
        } else if t.is_file() {
            sync_file(&e.path())?;
        }
    }
    sync_dir(dir)
}

/// Renames `tmp` to `path` and fsyncs their folder.
fn rename_synced(tmp: &Path, path: &Path, parent: &Path) -> Result<(), FsError> {
    fs::rename(tmp, path).map_err(|e| {
        FsError::io(
            path,
            format!("renaming the temporary {} to it", tmp.display()),
            e,
        )
    })?;
    sync_dir(parent)
}

/// Creates `dir` and its missing ancestors, fsyncing the parent of each folder it creates.
pub fn create_dir_all(dir: &Path) -> Result<(), FsError> {
    let mut missing = Vec::new();
    let mut p = Some(dir);
    while let Some(d) = p {
        if d.as_os_str().is_empty() || fs::symlink_metadata(d).is_ok() {
            break;
        }
        missing.push(d);
        p = d.parent();
    }
    if missing.is_empty() {
        return Ok(());
    }
    fs::create_dir_all(dir).map_err(|e| FsError::io(dir, "creating the folder", e))?;
    for d in missing.iter().rev() {
        match d.parent() {
            Some(parent) if !parent.as_os_str().is_empty() => sync_dir(parent)?,
            _ => sync_dir(Path::new("."))?,
        }
    }
    Ok(())
}

/// Writes `bytes` to `path` atomically (see the module docs), creating its folder.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), FsError> {
    let mut f = AtomicFile::create(path)?;
    f.write_all(bytes)
        .map_err(|e| FsError::io(&f.tmp, "writing the temporary file", e))?;
    f.commit()
}

/// Lets `write` create the file at the temporary path it is given (an encoder that wants a path:
/// plotters, `image`), then fsyncs and renames it to `path`. The temporary keeps `path`'s
/// extension last. On an error of `write` the temporary is removed and the error returned.
pub fn write_atomic_with<E: From<FsError>>(
    path: &Path,
    write: impl FnOnce(&Path) -> Result<(), E>,
) -> Result<(), E> {
    let pending = PendingFile::create(path)?;
    write(pending.temporary_path())?;
    Ok(pending.commit()?)
}

/// A temporary path for a file that a writer creates itself and keeps open for a while (an
/// encoder that owns its file); [`PendingFile::commit`] fsyncs it and gives it its final name.
/// Dropped without a commit, the temporary is removed.
pub struct PendingFile {
    tmp: PathBuf,
    path: PathBuf,
    parent: PathBuf,
    committed: bool,
}

impl PendingFile {
    /// A fresh temporary path for `path` (its folder is created; the file is not).
    pub fn create(path: &Path) -> Result<Self, FsError> {
        let target = Target::new(path)?;
        create_dir_all(&target.parent)?;
        target.remove_stale();
        Ok(PendingFile {
            tmp: target.temporary(),
            path: path.to_path_buf(),
            parent: target.parent,
            committed: false,
        })
    }

    /// The temporary path to write to (with the final extension last).
    pub fn temporary_path(&self) -> &Path {
        &self.tmp
    }

    /// fsyncs the file the writer made at [`PendingFile::temporary_path`] (closed by then), renames it to
    /// its final path and fsyncs the folder.
    pub fn commit(mut self) -> Result<(), FsError> {
        if !self.tmp.is_file() {
            return Err(FsError::Io {
                path: self.tmp.clone(),
                action: format!("writing {}", self.path.display()),
                source: io::Error::new(
                    io::ErrorKind::NotFound,
                    "the writer did not create the temporary file it was given",
                ),
            });
        }
        sync_file(&self.tmp)?;
        rename_synced(&self.tmp, &self.path, &self.parent)?;
        self.committed = true;
        Ok(())
    }
}

impl Drop for PendingFile {
    fn drop(&mut self) {
        if !self.committed {
            let _ = fs::remove_file(&self.tmp);
        }
    }
}

/// A file being written under a temporary name; [`AtomicFile::commit`] publishes it. Dropped
/// without a commit, the temporary is removed. Buffered.
pub struct AtomicFile {
    file: Option<BufWriter<File>>,
    tmp: PathBuf,
    path: PathBuf,
    parent: PathBuf,
    committed: bool,
}

impl AtomicFile {
    /// Starts writing `path` (creating its folder).
    pub fn create(path: &Path) -> Result<Self, FsError> {
        let target = Target::new(path)?;
        create_dir_all(&target.parent)?;
        target.remove_stale();
        let tmp = target.temporary();
        let file = OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&tmp)
            .map_err(|e| FsError::io(&tmp, "creating the temporary file", e))?;
        Ok(AtomicFile {
            file: Some(BufWriter::new(file)),
            tmp,
            path: path.to_path_buf(),
            parent: target.parent,
            committed: false,
        })
    }

    /// The final path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Flushes, fsyncs and renames the file to its final path, then fsyncs the folder.
    pub fn commit(mut self) -> Result<(), FsError> {
        let Some(w) = self.file.take() else {
            return Err(FsError::io(
                &self.tmp,
                "committing",
                io::Error::other("already closed"),
            ));
        };
        let file = w
            .into_inner()
            .map_err(|e| FsError::io(&self.tmp, "writing the temporary file", e.into_error()))?;
        file.sync_all()
            .map_err(|e| FsError::io(&self.tmp, "fsync", e))?;
        drop(file);
        rename_synced(&self.tmp, &self.path, &self.parent)?;
        self.committed = true;
        Ok(())
    }
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        match &mut self.file {
            Some(f) => f.write(buf),
            None => Err(io::Error::other("already closed")),
        }
    }

    fn flush(&mut self) -> io::Result<()> {
        match &mut self.file {
            Some(f) => f.flush(),
            None => Ok(()),
        }
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if !self.committed {
            self.file = None;
            let _ = fs::remove_file(&self.tmp);
        }
    }
}

/// A folder being built under a temporary name; [`PendingDir::publish`] gives it its final name.
/// Dropped without publishing, the temporary folder is removed.
pub struct PendingDir {
    tmp: PathBuf,
    path: PathBuf,
    target: Target,
    published: bool,
}

impl PendingDir {
    /// Starts the folder `path` (creating its parent). `path` itself is untouched until
    /// [`PendingDir::publish`].
    pub fn create(path: &Path) -> Result<Self, FsError> {
        let target = Target::new(path)?;
        create_dir_all(&target.parent)?;
        target.remove_stale();
        let tmp = target.temporary();
        fs::create_dir(&tmp).map_err(|e| FsError::io(&tmp, "creating the temporary folder", e))?;
        Ok(PendingDir {
            tmp,
            path: path.to_path_buf(),
            target,
            published: false,
        })
    }

    /// The temporary folder to write into.
    pub fn temporary_path(&self) -> &Path {
        &self.tmp
    }

    /// The final path.
    pub fn final_path(&self) -> &Path {
        &self.path
    }

    /// fsyncs everything in the folder, renames it to its final path (replacing a folder there)
    /// and fsyncs the parent.
    pub fn publish(mut self) -> Result<(), FsError> {
        sync_tree(&self.tmp)?;
        if fs::symlink_metadata(&self.path).is_err() {
            rename_synced(&self.tmp, &self.path, &self.target.parent)?;
        } else {
            self.replace()?;
        }
        self.published = true;
        Ok(())
    }

    /// Puts the temporary folder in the place of the existing final one.
    fn replace(&self) -> Result<(), FsError> {
        #[cfg(target_os = "linux")]
        {
            if exchange(&self.tmp, &self.path)? {
                sync_dir(&self.target.parent)?;
                // The old content now lies under the temporary name: garbage, removed best
                // effort (a later writer removes it otherwise).
                let _ = fs::remove_dir_all(&self.tmp);
                return Ok(());
            }
        }
        // No atomic exchange here: move the old folder aside first (a reader in between finds
        // no folder, never a partial one), then remove it.
        let old = self.target.temporary();
        fs::rename(&self.path, &old).map_err(|e| {
            FsError::io(
                &self.path,
                format!("moving the folder it replaces aside to {}", old.display()),
                e,
            )
        })?;
        rename_synced(&self.tmp, &self.path, &self.target.parent)?;
        let _ = fs::remove_dir_all(&old);
        Ok(())
    }
}

/// Swaps `a` and `b` in one step; `Ok(false)` where the filesystem cannot.
#[cfg(target_os = "linux")]
fn exchange(a: &Path, b: &Path) -> Result<bool, FsError> {
    use std::ffi::CString;
    use std::os::unix::ffi::OsStrExt;
    let c = |p: &Path| {
        CString::new(p.as_os_str().as_bytes()).map_err(|_| FsError::Path {
            path: p.to_path_buf(),
            msg: "contains a NUL byte",
        })
    };
    let (ca, cb) = (c(a)?, c(b)?);
    // SAFETY: two valid NUL-terminated paths relative to the working directory.
    let r = unsafe {
        libc::renameat2(
            libc::AT_FDCWD,
            ca.as_ptr(),
            libc::AT_FDCWD,
            cb.as_ptr(),
            libc::RENAME_EXCHANGE,
        )
    };
    if r == 0 {
        return Ok(true);
    }
    let e = io::Error::last_os_error();
    match e.raw_os_error() {
        Some(libc::EINVAL) | Some(libc::ENOSYS) | Some(libc::EOPNOTSUPP) => Ok(false),
        _ => Err(FsError::io(
            b,
            format!("exchanging it with the new folder {}", a.display()),
            e,
        )),
    }
}

impl Drop for PendingDir {
    fn drop(&mut self) {
        if !self.published {
            let _ = fs::remove_dir_all(&self.tmp);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The PID of a process that has exited (a child that was waited for).
    fn dead_pid() -> u32 {
        let mut c = std::process::Command::new("true").spawn().unwrap();
        let pid = c.id();
        c.wait().unwrap();
        pid
    }

    fn names(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn a_file_is_replaced_whole_and_no_temporary_remains() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("sub/results.json");
        write_atomic(&p, b"first").unwrap();
        write_atomic(&p, b"second, longer").unwrap();
        assert_eq!(fs::read(&p).unwrap(), b"second, longer");
        assert_eq!(names(&d.path().join("sub")), ["results.json"]);
    }

    #[test]
    fn temporaries_are_unique_per_writer_and_keep_the_extension_last() {
        let t = Target::new(Path::new("out/pr.png")).unwrap();
        let (a, b) = (t.temporary(), t.temporary());
        assert_ne!(a, b);
        let pid = std::process::id();
        for p in [&a, &b] {
            let n = p.file_name().unwrap().to_str().unwrap();
            assert!(n.starts_with(&format!(".pr.tmp-{pid}-")), "{n}");
            assert_eq!(p.extension().unwrap(), "png");
            assert_eq!(t.writer_of(n), Some(pid));
            assert!(is_temporary_name(OsStr::new(n)), "{n}");
        }
        // Two files of one stem (the issue's `with_extension("tmp")` clash) get different names.
        let svg = Target::new(Path::new("out/pr.svg")).unwrap().temporary();
        assert_ne!(svg.with_extension(""), a.with_extension(""));
        for not in [
            "pr.png",
            ".pr.png",
            ".pr.tmp-x-1.png",
            ".pr.tmp-12.png",
            "a.tmp",
        ] {
            assert!(!is_temporary_name(OsStr::new(not)), "{not}");
        }
        assert_eq!(t.writer_of(".pr.tmp-12-3.svg"), None);
        let bare = Target::new(Path::new("latest")).unwrap();
        assert_eq!(bare.writer_of(".latest.tmp-12-3"), Some(12));
        assert!(is_temporary_name(OsStr::new(".latest.tmp-12-3")));
    }

    #[test]
    fn a_failed_encoder_leaves_neither_file_nor_temporary() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("plot.png");
        let r: Result<(), FsError> = write_atomic_with(&p, |tmp| {
            fs::write(tmp, b"half").unwrap();
            Err(FsError::Path {
                path: tmp.to_path_buf(),
                msg: "encoder failed",
            })
        });
        assert!(r.is_err());
        assert!(names(d.path()).is_empty());
        write_atomic_with(&p, |tmp| {
            assert_eq!(tmp.extension().unwrap(), "png");
            fs::write(tmp, b"png").map_err(|e| FsError::io(tmp, "test", e))
        })
        .unwrap();
        assert_eq!(fs::read(&p).unwrap(), b"png");
        // A writer that writes nothing is an error naming the path; its source() says why.
        let e = write_atomic_with::<FsError>(&d.path().join("none.gif"), |_| Ok(())).unwrap_err();
        let cause = std::error::Error::source(&e).map(|c| c.to_string());
        assert!(e.to_string().contains("none.gif"), "{e}");
        assert!(
            cause.as_ref().is_some_and(|c| c.contains("did not create")),
            "{cause:?}"
        );
    }

    #[test]
    fn an_uncommitted_file_is_never_seen_under_its_name() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("log.jsonl");
        write_atomic(&p, b"old\n").unwrap();
        let mut f = AtomicFile::create(&p).unwrap();
        f.write_all(b"new, unfinished").unwrap();
        f.flush().unwrap();
        assert_eq!(fs::read(&p).unwrap(), b"old\n");
        drop(f);
        assert_eq!(fs::read(&p).unwrap(), b"old\n");
        assert_eq!(names(d.path()), ["log.jsonl"]);
    }

    #[test]
    fn a_folder_appears_whole_and_replaces_the_old_one() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("box-0003");
        let pending = PendingDir::create(&p).unwrap();
        fs::write(pending.temporary_path().join("model.bpk"), b"weights 1").unwrap();
        fs::create_dir(pending.temporary_path().join("inner")).unwrap();
        fs::write(pending.temporary_path().join("inner/state.json"), b"{}").unwrap();
        assert!(!p.exists());
        pending.publish().unwrap();
        assert_eq!(fs::read(p.join("model.bpk")).unwrap(), b"weights 1");
        let pending = PendingDir::create(&p).unwrap();
        fs::write(pending.temporary_path().join("model.bpk"), b"weights 2").unwrap();
        pending.publish().unwrap();
        assert_eq!(names(&p), ["model.bpk"]);
        assert_eq!(fs::read(p.join("model.bpk")).unwrap(), b"weights 2");
        assert_eq!(names(d.path()), ["box-0003"]);
        // Dropped unpublished: nothing left.
        let pending = PendingDir::create(&d.path().join("other")).unwrap();
        fs::write(pending.temporary_path().join("x"), b"x").unwrap();
        drop(pending);
        assert_eq!(names(d.path()), ["box-0003"]);
    }

    #[test]
    fn temporaries_of_killed_writers_are_removed_and_live_ones_kept() {
        let d = tempfile::tempdir().unwrap();
        let dead = dead_pid();
        let me = std::process::id();
        let stale_file = d.path().join(format!(".cache.tmp-{dead}-7.u8"));
        let stale_dir = d.path().join(format!(".rec.tmp-{dead}-0"));
        let live = d.path().join(format!(".cache.tmp-{me}-99999.u8"));
        let other = d.path().join(format!(".other.tmp-{dead}-1.u8"));
        fs::write(&stale_file, b"half").unwrap();
        fs::create_dir(&stale_dir).unwrap();
        fs::write(stale_dir.join("recording.toml"), b"name").unwrap();
        fs::write(&live, b"in use").unwrap();
        fs::write(&other, b"not ours").unwrap();
        write_atomic(&d.path().join("cache.u8"), b"c").unwrap();
        assert!(!stale_file.exists() && live.exists() && other.exists());
        PendingDir::create(&d.path().join("rec"))
            .unwrap()
            .publish()
            .unwrap();
        assert!(!stale_dir.exists());
    }

    #[test]
    fn errors_name_the_path() {
        let d = tempfile::tempdir().unwrap();
        let blocker = d.path().join("file");
        fs::write(&blocker, b"x").unwrap();
        let e = write_atomic(&blocker.join("sub/out.json"), b"y")
            .unwrap_err()
            .to_string();
        assert!(e.contains("file/sub") || e.contains("file"), "{e}");
        let e = write_atomic(Path::new("/"), b"y").unwrap_err().to_string();
        assert!(e.contains("no file name"), "{e}");
    }
}
