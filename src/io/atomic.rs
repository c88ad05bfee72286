//! Every output file is written atomically: into a temporary file in the
//! same folder, flushed to disk (fsync), then renamed over the target. On
//! any failure the temporary file is removed, so no partial file remains
//! and an existing file at the target is untouched.
//!
//! `OBSDET_FAULT_WRITE=N` makes every write fail after N bytes, as a full
//! disk would (tests of this path; read once per process).
use crate::error::{Error, Result};
use std::io::{Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// `bytes` into `path`, atomically.
pub fn write(path: &Path, bytes: &[u8]) -> Result<()> {
    write_with(path, |w| w.write_all(bytes))
}

/// Whatever `fill` writes, into `path`, atomically.
pub fn write_with(path: &Path, fill: impl FnOnce(&mut dyn Write) -> std::io::Result<()>) -> Result<()> {
    let mut pending = Pending::create(path)?;
    let filled = (|| {
        let mut buffered = std::io::BufWriter::new(&mut pending);
        fill(&mut buffered)?;
        buffered.flush()
    })();
    filled.map_err(|e| Error::io(path, e))?;
    pending.commit()
}

/// An output being written: a temporary file beside its target, renamed
/// over it by [`Pending::commit`]; dropped uncommitted, it is removed. For
/// writers that seek (an MCAP bag's summary) or run across many frames.
pub struct Pending {
    file: Limited,
    temp: PathBuf,
    path: PathBuf,
    committed: bool,
}

impl Pending {
    /// A temporary file beside `path`, renamed onto it by `commit`.
    pub fn create(path: &Path) -> Result<Self> {
        let temp = temporary(path)?;
        let file =
            std::fs::OpenOptions::new().write(true).create_new(true).open(&temp).map_err(|e| Error::io(path, e))?;
        Ok(Pending { file: Limited { file, left: injected_limit() }, temp, path: path.to_path_buf(), committed: false })
    }

    /// The target path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Syncs the file and renames it over the target.
    pub fn commit(mut self) -> Result<()> {
        let done = self.file.file.sync_all().and_then(|_| std::fs::rename(&self.temp, &self.path));
        done.map_err(|e| Error::io(&self.path, e))?;
        self.committed = true;
        // The rename itself is durable once the folder is synced; best effort
        // (some filesystems refuse to open a folder for syncing).
        if let Some(dir) = self.path.parent().filter(|d| !d.as_os_str().is_empty()) {
            if let Ok(d) = std::fs::File::open(dir) {
                let _ = d.sync_all();
            }
        }
        Ok(())
    }
}

impl Drop for Pending {
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_file(&self.temp);
        }
    }
}

impl Write for Pending {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.file.write(buf)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.file.flush()
    }
}

impl Seek for Pending {
    fn seek(&mut self, to: SeekFrom) -> std::io::Result<u64> {
        self.file.file.seek(to)
    }
}

/// `.NAME.obsdet-PID-K.tmp` beside `path`.
fn temporary(path: &Path) -> Result<PathBuf> {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let name = path.file_name().ok_or_else(|| {
        Error::io(path, std::io::Error::new(std::io::ErrorKind::InvalidInput, "an output path needs a file name"))
    })?;
    let k = COUNTER.fetch_add(1, Ordering::Relaxed);
    let temp = format!(".{}.obsdet-{}-{k}.tmp", name.to_string_lossy(), std::process::id());
    Ok(path.with_file_name(temp))
}

fn injected_limit() -> Option<u64> {
    static LIMIT: std::sync::OnceLock<Option<u64>> = std::sync::OnceLock::new();
    *LIMIT.get_or_init(|| std::env::var("OBSDET_FAULT_WRITE").ok().and_then(|v| v.trim().parse().ok()))
}

/// A file that fails with "no space left" once `left` bytes are written.
struct Limited {
    file: std::fs::File,
    left: Option<u64>,
}

impl Write for Limited {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = match self.left {
            Some(0) => return Err(std::io::Error::new(std::io::ErrorKind::StorageFull, "no space left (injected)")),
            Some(left) => buf.len().min(left as usize),
            None => buf.len(),
        };
        let written = self.file.write(&buf[..n])?;
        if let Some(left) = &mut self.left {
            *left -= written as u64;
        }
        Ok(written)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.file.flush()
    }
}
