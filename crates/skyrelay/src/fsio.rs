//! Reading input files and writing output files safely: the one place that
//! touches the file system for scenarios, policies, run directories and
//! tables. A leaf module: it knows nothing of what the files hold.
//!
//! - Inputs are opened only if they are regular files ([`open_input`],
//!   [`read_input`]), so a hostile path (a FIFO, `/dev/zero`) can neither
//!   block nor exhaust memory.
//! - Outputs are written under a temporary name and renamed into place once
//!   complete ([`AtomicFile`], [`write_atomic`]), so no reader ever sees a
//!   half-written file. The temporary name is unique to the process and the
//!   file is created exclusively (`O_EXCL`: an existing file or symlink of
//!   that name is never opened, so nothing is written through a planted
//!   link), and the rename refuses to replace anything but a regular file
//!   or a symlink (a device, FIFO or directory of that name). A large
//!   earlier file can be moved aside first and removed later, off the
//!   writer's path ([`AtomicFile::commit_aside`]).
//! - A run directory is locked while a run writes it ([`DirLock`]), so two
//!   runs never write one directory.

use std::fs::{self, File, OpenOptions};
use std::io::{self, BufWriter, Read, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// A file operation that failed, with the file it failed on.
#[derive(Debug, thiserror::Error)]
#[error("{}: {error}", path.display())]
pub struct FileError {
    /// The file or directory.
    pub path: PathBuf,
    /// The operating system's reason (in the message, not chained, so that
    /// it is printed once).
    pub error: io::Error,
}

impl FileError {
    /// `error` on `path`.
    pub fn new(path: &Path, error: io::Error) -> Self {
        FileError { path: path.to_path_buf(), error }
    }
}

/// A closure that attaches `path` to an [`io::Error`].
pub fn at(path: &Path) -> impl FnOnce(io::Error) -> FileError + '_ {
    move |error| FileError::new(path, error)
}

/// Temporary files made by this process so far (for unique names).
static PARTIALS: AtomicU64 = AtomicU64::new(0);

/// The suffix of every temporary file.
pub const PARTIAL_SUFFIX: &str = ".partial";

/// A new temporary name for `name`, unique to the process:
/// `.name.PID-N.partial`, which [`remove_stale_partials`] clears once the
/// process is gone.
fn partial_name(name: &str) -> String {
    let n = PARTIALS.fetch_add(1, Ordering::Relaxed);
    format!(".{name}.{}-{n}{PARTIAL_SUFFIX}", std::process::id())
}

/// Creates a new, empty temporary file for `dir/name`, exclusively:
/// `dir/.name.PID-N.partial` (`.name.PID-N.partial.EXT` when `extension` is
/// given, for writers that pick the format from it). Returns it open and
/// its path.
pub fn create_partial(dir: &Path, name: &str, extension: Option<&str>) -> Result<(File, PathBuf), FileError> {
    let mut tries = 0;
    loop {
        let mut file_name = partial_name(name);
        if let Some(ext) = extension {
            file_name.push('.');
            file_name.push_str(ext);
        }
        let partial = dir.join(file_name);
        match OpenOptions::new().write(true).create_new(true).open(&partial) {
            Ok(file) => return Ok((file, partial)),
            // Left by a killed process that had this process id, or
            // planted: take the next name, never that file.
            Err(e) if e.kind() == io::ErrorKind::AlreadyExists && tries < 64 => tries += 1,
            Err(e) => return Err(FileError::new(&partial, e)),
        }
    }
}

/// Whether an output may go to `target`: `Ok(false)` when nothing is there,
/// `Ok(true)` when a regular file or a symlink is (a rename replaces it,
/// never following the link), an error for anything else (a directory,
/// device or FIFO).
pub fn check_output(target: &Path) -> Result<bool, FileError> {
    let refuse = |what: &str| {
        Err(FileError::new(target, io::Error::new(io::ErrorKind::AlreadyExists, format!("exists and is {what}"))))
    };
    match fs::symlink_metadata(target) {
        Ok(meta) if meta.is_dir() => refuse("a directory, not a regular file"),
        Ok(meta) if !meta.is_file() && !meta.file_type().is_symlink() => refuse("not a regular file"),
        Ok(_) => Ok(true),
        Err(_) => Ok(false),
    }
}

/// Renames the finished temporary file `partial` over `target`, which must
/// be absent, a regular file or a symlink (replaced itself, never
/// followed); `partial` is removed if it cannot be.
pub fn commit_partial(partial: &Path, target: &Path) -> Result<(), FileError> {
    if let Err(e) = check_output(target) {
        let _ = fs::remove_file(partial);
        return Err(e);
    }
    fs::rename(partial, target).map_err(|e| {
        let _ = fs::remove_file(partial);
        FileError::new(target, e)
    })
}

/// Removes the temporary files that earlier, killed processes left for
/// `dir/name` (`.name.*.partial*`). Call it only while holding the
/// directory's [`DirLock`], so that no live writer's file is removed.
pub fn remove_stale_partials(dir: &Path, name: &str) -> Result<(), FileError> {
    let prefix = format!(".{name}.");
    for entry in fs::read_dir(dir).map_err(at(dir))? {
        let entry = entry.map_err(at(dir))?;
        let file_name = entry.file_name();
        let file_name = file_name.to_string_lossy();
        if file_name.starts_with(&prefix) && file_name.contains(PARTIAL_SUFFIX) {
            // Unlinks the entry itself: a symlink is removed, not followed.
            fs::remove_file(entry.path()).map_err(at(&entry.path()))?;
        }
    }
    Ok(())
}

/// An exclusive advisory lock (`flock`) on a directory, held until dropped:
/// a run holds its run directory's, so a second run into the same
/// directory is refused instead of writing into the first one's files. The
/// lock goes with the process, also when it is killed.
/// (On platforms other than Unix a directory cannot be opened to lock it,
/// and the lock is not taken.)
#[derive(Debug)]
pub struct DirLock {
    _dir: Option<File>,
}

impl DirLock {
    /// Locks `dir`; `Ok(None)` if another process holds its lock.
    #[cfg(unix)]
    pub fn try_acquire(dir: &Path) -> Result<Option<DirLock>, FileError> {
        let file = File::open(dir).map_err(at(dir))?;
        match file.try_lock() {
            Ok(()) => Ok(Some(DirLock { _dir: Some(file) })),
            Err(fs::TryLockError::WouldBlock) => Ok(None),
            Err(fs::TryLockError::Error(e)) => Err(FileError::new(dir, e)),
        }
    }

    /// Locks `dir` (not on this platform: see the type's documentation).
    #[cfg(not(unix))]
    pub fn try_acquire(_dir: &Path) -> Result<Option<DirLock>, FileError> {
        Ok(Some(DirLock { _dir: None }))
    }
}

/// The buffer of an [`AtomicFile`]'s writer: 64 KiB (a few system calls
/// per megabyte, little memory paged in for a small file; larger writes
/// pass it without a copy).
pub const BUFFER_BYTES: usize = 1 << 16;

/// A file written under a temporary name ([`create_partial`]) and renamed
/// into place by [`AtomicFile::commit`]; dropped uncommitted, it removes
/// itself.
#[derive(Debug)]
pub struct AtomicFile {
    partial: PathBuf,
    target: PathBuf,
    writer: Option<BufWriter<File>>,
}

impl AtomicFile {
    /// Starts writing `dir/name` under a new temporary name.
    pub fn create(dir: &Path, name: &str) -> Result<Self, FileError> {
        let (file, partial) = create_partial(dir, name, None)?;
        Ok(Self { writer: Some(BufWriter::with_capacity(BUFFER_BYTES, file)), target: dir.join(name), partial })
    }

    /// The file it will become once committed.
    pub fn target(&self) -> &Path {
        &self.target
    }

    /// The writer.
    pub fn writer(&mut self) -> &mut BufWriter<File> {
        self.writer.as_mut().expect("an AtomicFile has its writer until committed")
    }

    /// Flushes and renames the file into place (see [`commit_partial`]).
    pub fn commit(mut self) -> Result<(), FileError> {
        self.close()?;
        commit_partial(&self.partial, &self.target)
    }

    /// Flushes and renames the file into place as [`AtomicFile::commit`]
    /// does, but an earlier regular file at the target is first renamed
    /// aside, to a temporary name of this process's own, and handed back
    /// whole ([`Replaced`]) for the caller to remove when it suits it (on
    /// another thread, say).
    ///
    /// Why: a rename over a file whose blocks are on disk frees them inside
    /// the rename. On ext4 mounted with `discard` that waits for the
    /// device's discard, queued behind the write-back that ext4 starts for
    /// the new file when it replaces another by rename: 3.5 to 6.4 ms for
    /// the paper run's 3.4 MB `trajectory.csv` on the machine this was
    /// measured on (README, "Performance"). Renamed into a free name the
    /// new file is only a rename, and the old one's blocks are freed by an
    /// unlink that overlaps the rest of the caller's work.
    ///
    /// The target is missing only between the two renames; if the second
    /// fails, the earlier file is renamed back. A target that is a symlink
    /// is replaced as [`AtomicFile::commit`] replaces it (nothing is moved
    /// aside), and so is a file that cannot be moved aside.
    pub fn commit_aside(mut self) -> Result<Option<Replaced>, FileError> {
        self.close()?;
        // Anything else at the target (a symlink, or a directory that
        // commit_partial refuses) is left to commit_partial.
        let earlier_file = fs::symlink_metadata(&self.target).is_ok_and(|m| m.is_file());
        let aside = if earlier_file { self.move_aside() } else { None };
        match commit_partial(&self.partial, &self.target) {
            Ok(()) => Ok(aside.map(|path| Replaced { path })),
            Err(e) => {
                if let Some(aside) = &aside {
                    let _ = fs::rename(aside, &self.target);
                }
                Err(e)
            }
        }
    }

    /// Flushes the writer and closes the temporary file, which is removed
    /// if that fails.
    fn close(&mut self) -> Result<(), FileError> {
        let writer = self.writer.take().expect("committed once");
        match writer.into_inner() {
            Ok(file) => {
                drop(file);
                Ok(())
            }
            Err(e) => {
                let _ = fs::remove_file(&self.partial);
                Err(FileError::new(&self.partial, e.into_error()))
            }
        }
    }

    /// Renames the file at the target to a new temporary name beside it
    /// (`.name.PID-N.partial`, so that one a killed process left is cleared
    /// by [`remove_stale_partials`]) and returns that name; `None`, with
    /// the file left where it was, when that name is taken or the rename
    /// fails.
    fn move_aside(&self) -> Option<PathBuf> {
        let dir = self.target.parent()?;
        let aside = dir.join(partial_name(self.target.file_name()?.to_str()?));
        // Only to a free name, so that moving replaces nothing.
        let free = fs::symlink_metadata(&aside).is_err();
        (free && fs::rename(&self.target, &aside).is_ok()).then_some(aside)
    }
}

/// An earlier file that [`AtomicFile::commit_aside`] moved aside, whole,
/// under a hidden temporary name: removed by [`Replaced::remove`] or when
/// dropped (a process killed first leaves it to the next writer's
/// [`remove_stale_partials`]).
#[derive(Debug)]
pub struct Replaced {
    path: PathBuf,
}

impl Replaced {
    /// Where the earlier file is now.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Removes the earlier file (best effort, as when dropped).
    pub fn remove(self) {}
}

impl Drop for Replaced {
    fn drop(&mut self) {
        let _ = fs::remove_file(&self.path);
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if self.writer.take().is_some() {
            let _ = fs::remove_file(&self.partial);
        }
    }
}

/// Opens an input file for reading, with its length (bytes). Anything but
/// a regular file (a FIFO, `/dev/zero`, a directory) is refused rather than
/// opened, so a hostile path cannot block.
pub fn open_input(path: &Path) -> io::Result<(File, u64)> {
    // stat before open: opening a FIFO would block until a writer comes.
    let meta = fs::metadata(path)?;
    if !meta.is_file() {
        let kind = if meta.is_dir() { "a directory" } else { "not a regular file" };
        return Err(io::Error::new(io::ErrorKind::InvalidInput, kind));
    }
    Ok((File::open(path)?, meta.len()))
}

/// Reads a whole input file (a scenario, a policy) of at most `limit`
/// bytes. Anything but a regular file is refused rather than read (see
/// [`open_input`]), so a hostile path cannot block or exhaust memory.
pub fn read_input(path: &Path, limit: u64) -> io::Result<Vec<u8>> {
    let (file, len) = open_input(path)?;
    let mut bytes = Vec::with_capacity(len.min(limit) as usize);
    file.take(limit + 1).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > limit {
        return Err(io::Error::new(io::ErrorKind::InvalidData, format!("larger than {} MiB", limit >> 20)));
    }
    Ok(bytes)
}

/// The directory (`.` for a bare name) and the file name of an output
/// `path`, where its temporary file goes and what it is called.
pub fn dir_and_name(path: &Path) -> Result<(&Path, &str), FileError> {
    let name = path
        .file_name()
        .and_then(|n| n.to_str())
        .ok_or_else(|| FileError::new(path, io::Error::new(io::ErrorKind::InvalidInput, "not a file name")))?;
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    Ok((dir, name))
}

/// Writes `bytes` to the file `path` through a temporary file in the same
/// directory, renamed into place once complete.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), FileError> {
    let (dir, name) = dir_and_name(path)?;
    let mut file = AtomicFile::create(dir, name)?;
    file.writer().write_all(bytes).map_err(at(path))?;
    file.commit()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn atomic_file_appears_only_when_committed() {
        let dir = tempfile::tempdir().unwrap();
        let mut f = AtomicFile::create(dir.path(), "a.txt").unwrap();
        f.writer().write_all(b"hello").unwrap();
        assert!(!dir.path().join("a.txt").exists());
        f.commit().unwrap();
        assert_eq!(fs::read(dir.path().join("a.txt")).unwrap(), b"hello");
        let dropped = AtomicFile::create(dir.path(), "b.txt").unwrap();
        drop(dropped);
        assert_eq!(fs::read_dir(dir.path()).unwrap().count(), 1, "an uncommitted file leaves nothing");
    }

    #[cfg(unix)]
    #[test]
    fn temporary_files_never_follow_planted_symlinks_nor_replace_devices() {
        let dir = tempfile::tempdir().unwrap();
        let victim = dir.path().join("victim.txt");
        fs::write(&victim, b"keep me").unwrap();
        // Links planted at every name a writer might pick.
        for name in [".a.txt.partial", &format!(".a.txt.{}-0.partial", std::process::id())] {
            std::os::unix::fs::symlink(&victim, dir.path().join(name)).unwrap();
        }
        write_atomic(&dir.path().join("a.txt"), b"new").unwrap();
        assert_eq!(fs::read(&victim).unwrap(), b"keep me");
        assert_eq!(fs::read(dir.path().join("a.txt")).unwrap(), b"new");
        // A symlink target is replaced itself, not written through.
        std::os::unix::fs::symlink(&victim, dir.path().join("b.txt")).unwrap();
        write_atomic(&dir.path().join("b.txt"), b"b").unwrap();
        assert!(fs::symlink_metadata(dir.path().join("b.txt")).unwrap().is_file());
        assert_eq!(fs::read(&victim).unwrap(), b"keep me");
        // A directory (like a device or FIFO) of the target's name is refused.
        fs::create_dir(dir.path().join("c.txt")).unwrap();
        let e = write_atomic(&dir.path().join("c.txt"), b"c").unwrap_err();
        assert!(e.to_string().contains("exists and is a directory"), "{e}");
        // Under the lock, the planted partials are cleared; no temporary
        // file of this process is left behind.
        remove_stale_partials(dir.path(), "a.txt").unwrap();
        let left: Vec<_> = fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n.contains(PARTIAL_SUFFIX))
            .collect();
        assert!(left.is_empty(), "{left:?}");
    }

    /// The names in `dir`, sorted.
    fn names(dir: &Path) -> Vec<String> {
        let mut names: Vec<_> =
            fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
        names.sort();
        names
    }

    #[test]
    fn a_commit_aside_hands_back_the_earlier_file_whole_until_removed() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("t.csv");
        // Nothing there: a plain commit, nothing handed back.
        let mut f = AtomicFile::create(dir.path(), "t.csv").unwrap();
        f.writer().write_all(b"first").unwrap();
        assert!(f.commit_aside().unwrap().is_none());
        assert_eq!(fs::read(&target).unwrap(), b"first");
        // An earlier file: moved aside whole under a temporary name.
        let mut f = AtomicFile::create(dir.path(), "t.csv").unwrap();
        f.writer().write_all(b"second").unwrap();
        let earlier = f.commit_aside().unwrap().expect("the earlier file");
        assert_eq!(fs::read(&target).unwrap(), b"second");
        assert_eq!(fs::read(earlier.path()).unwrap(), b"first");
        let hidden = earlier.path().file_name().unwrap().to_string_lossy().into_owned();
        assert!(hidden.starts_with(".t.csv.") && hidden.ends_with(PARTIAL_SUFFIX), "{hidden}");
        assert_eq!(names(dir.path()), [hidden.as_str(), "t.csv"]);
        earlier.remove();
        assert_eq!(names(dir.path()), ["t.csv"]);
        // Dropped, it is removed too; a killed process's is a stale partial.
        let f = AtomicFile::create(dir.path(), "t.csv").unwrap();
        let earlier = f.commit_aside().unwrap().expect("the earlier file");
        let path = earlier.path().to_path_buf();
        std::mem::forget(earlier);
        remove_stale_partials(dir.path(), "t.csv").unwrap();
        assert!(!path.exists());
        let f = AtomicFile::create(dir.path(), "t.csv").unwrap();
        drop(f.commit_aside().unwrap());
        assert_eq!(names(dir.path()), ["t.csv"]);
        assert_eq!(fs::read(&target).unwrap(), b"");
    }

    #[test]
    fn a_commit_aside_that_fails_puts_the_earlier_file_back() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("t.csv");
        write_atomic(&target, b"earlier").unwrap();
        let mut f = AtomicFile::create(dir.path(), "t.csv").unwrap();
        f.writer().write_all(b"new").unwrap();
        // The new file's rename fails: its temporary file is gone.
        fs::remove_file(&f.partial).unwrap();
        assert!(f.commit_aside().is_err());
        assert_eq!(fs::read(&target).unwrap(), b"earlier");
        assert_eq!(names(dir.path()), ["t.csv"]);
    }

    #[cfg(unix)]
    #[test]
    fn a_commit_aside_replaces_a_symlink_itself_and_refuses_a_directory() {
        let dir = tempfile::tempdir().unwrap();
        let victim = dir.path().join("victim.txt");
        fs::write(&victim, b"keep me").unwrap();
        std::os::unix::fs::symlink(&victim, dir.path().join("t.csv")).unwrap();
        let mut f = AtomicFile::create(dir.path(), "t.csv").unwrap();
        f.writer().write_all(b"new").unwrap();
        assert!(f.commit_aside().unwrap().is_none(), "a link is replaced, not moved aside");
        assert!(fs::symlink_metadata(dir.path().join("t.csv")).unwrap().is_file());
        assert_eq!(fs::read(&victim).unwrap(), b"keep me");
        fs::create_dir(dir.path().join("d.csv")).unwrap();
        let e = AtomicFile::create(dir.path(), "d.csv").unwrap().commit_aside().unwrap_err();
        assert!(e.to_string().contains("exists and is a directory"), "{e}");
        assert_eq!(names(dir.path()), ["d.csv", "t.csv", "victim.txt"]);
    }

    #[cfg(unix)]
    #[test]
    fn a_locked_directory_is_refused_until_released() {
        let dir = tempfile::tempdir().unwrap();
        let held = DirLock::try_acquire(dir.path()).unwrap().expect("free");
        assert!(DirLock::try_acquire(dir.path()).unwrap().is_none(), "a second lock is refused");
        drop(held);
        assert!(DirLock::try_acquire(dir.path()).unwrap().is_some());
    }

    #[test]
    fn inputs_must_be_regular_files_within_the_limit() {
        let dir = tempfile::tempdir().unwrap();
        assert!(read_input(dir.path(), 10).unwrap_err().to_string().contains("directory"));
        let p = dir.path().join("x");
        write_atomic(&p, b"0123456789").unwrap();
        assert_eq!(read_input(&p, 10).unwrap().len(), 10);
        assert!(read_input(&p, 9).unwrap_err().to_string().contains("larger than"));
    }
}
