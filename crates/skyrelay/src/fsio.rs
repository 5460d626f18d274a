//! Reading input files and writing output files safely: the one place that
//! touches the file system for scenarios, policies, run directories and
//! tables. A leaf module: it knows nothing of what the files hold.
//!
//! - Inputs are opened only if they are regular files ([`open_input`],
//!   [`read_input`]), so a hostile path (a FIFO, `/dev/zero`) can neither
//!   block nor exhaust memory.
//! - Outputs are written under a temporary name and renamed into place once
//!   complete ([`AtomicFile`], [`write_atomic`]), so no reader ever sees a
//!   half-written file.

use std::fs::{self, File};
use std::io::{self, BufWriter, Read, Write};
use std::path::{Path, PathBuf};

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

/// A file written under a temporary name and renamed into place by
/// [`AtomicFile::commit`]; dropped uncommitted, it removes itself.
#[derive(Debug)]
pub struct AtomicFile {
    partial: PathBuf,
    target: PathBuf,
    writer: Option<BufWriter<File>>,
}

impl AtomicFile {
    /// Starts writing `dir/name` as `dir/.name.partial`.
    pub fn create(dir: &Path, name: &str) -> Result<Self, FileError> {
        let partial = dir.join(format!(".{name}.partial"));
        let file = File::create(&partial).map_err(at(&partial))?;
        Ok(Self { writer: Some(BufWriter::with_capacity(1 << 20, file)), target: dir.join(name), partial })
    }

    /// The file it will become once committed.
    pub fn target(&self) -> &Path {
        &self.target
    }

    /// The writer.
    pub fn writer(&mut self) -> &mut BufWriter<File> {
        self.writer.as_mut().expect("an AtomicFile has its writer until committed")
    }

    /// Flushes and renames the file into place.
    pub fn commit(mut self) -> Result<(), FileError> {
        let writer = self.writer.take().expect("committed once");
        let file = writer.into_inner().map_err(|e| FileError::new(&self.partial, e.into_error()))?;
        drop(file);
        fs::rename(&self.partial, &self.target).map_err(at(&self.target))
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

/// Writes `bytes` to the file `path` through a temporary file in the same
/// directory, renamed into place once complete.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), FileError> {
    let name = path
        .file_name()
        .and_then(|n| n.to_str())
        .ok_or_else(|| FileError::new(path, io::Error::new(io::ErrorKind::InvalidInput, "not a file name")))?;
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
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
