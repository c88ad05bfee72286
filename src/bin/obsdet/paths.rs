//! No output may overwrite an input or another output of the same run.
//! Checked before any work: every output path (after `{stem}`) against
//! every input (frames, camera and orientation files, the RGB picture) by
//! file identity (device and inode, so symlinks and hard links count) and
//! by normalized path, and outputs against each other. Output folders are
//! created and tried for writing first.
use obsdet::{Error, Result};
use std::path::{Component, Path, PathBuf};

/// Where a path points: the file's identity when it exists, and its
/// absolute, normalized path (symlinked folders resolved where they exist).
#[derive(Clone, Debug)]
struct Place {
    id: Option<(u64, u64)>,
    path: PathBuf,
}

fn place(path: &Path) -> Place {
    let id = identity(path);
    let abs =
        if path.is_absolute() { path.to_path_buf() } else { std::env::current_dir().unwrap_or_default().join(path) };
    // The deepest existing ancestor is canonicalized, the rest normalized.
    let mut path = PathBuf::new();
    for c in abs.components() {
        match c {
            Component::ParentDir => {
                path.pop();
            }
            Component::CurDir => {}
            c => path.push(c),
        }
    }
    let canonical = std::fs::canonicalize(&path).ok().or_else(|| {
        let parent = path.parent()?;
        Some(std::fs::canonicalize(parent).ok()?.join(path.file_name()?))
    });
    Place { id, path: canonical.unwrap_or(path) }
}

#[cfg(unix)]
fn identity(path: &Path) -> Option<(u64, u64)> {
    use std::os::unix::fs::MetadataExt;
    std::fs::metadata(path).ok().map(|m| (m.dev(), m.ino()))
}

#[cfg(not(unix))]
fn identity(_: &Path) -> Option<(u64, u64)> {
    None
}

fn same(a: &Place, b: &Place) -> bool {
    a.path == b.path || (a.id.is_some() && a.id == b.id)
}

/// The files of one run: what it reads and what it will write.
#[derive(Default)]
pub struct Run {
    inputs: Vec<(PathBuf, Place)>,
    outputs: Vec<(String, PathBuf, Place)>,
}

impl Run {
    pub fn input(&mut self, path: &Path) {
        self.inputs.push((path.to_path_buf(), place(path)));
    }

    /// An input that may be a folder (a bag): it and every file in it.
    pub fn input_tree(&mut self, path: &Path) {
        self.input(path);
        if let Ok(entries) = std::fs::read_dir(path) {
            for e in entries.flatten() {
                self.input(&e.path());
            }
        }
    }

    /// An output, named by its flag for messages.
    pub fn output(&mut self, flag: &str, path: &Path) {
        self.outputs.push((flag.to_string(), path.to_path_buf(), place(path)));
    }

    /// Refuses any output that is an input or another output; then makes
    /// the output folders and checks that they take a file.
    pub fn check(&self) -> Result<()> {
        for (flag, out, o) in &self.outputs {
            if let Some((input, _)) = self.inputs.iter().find(|(_, i)| same(i, o)) {
                return Err(Error::param(
                    "outputs",
                    format!("{flag} {} would overwrite the input {}", out.display(), input.display()),
                ));
            }
        }
        for (k, (flag, out, o)) in self.outputs.iter().enumerate() {
            if let Some((other, path, _)) = self.outputs[..k].iter().find(|(_, _, p)| same(p, o)) {
                return Err(Error::param(
                    "outputs",
                    format!(
                        "{flag} {} and {other} {} are the same file: one would overwrite the other{}",
                        out.display(),
                        path.display(),
                        if flag == other { " (two frames with one {stem}?)" } else { "" }
                    ),
                ));
            }
        }
        let mut dirs: Vec<&Path> = self.outputs.iter().filter_map(|(_, p, _)| p.parent()).collect();
        dirs.dedup();
        for dir in dirs {
            let dir = if dir.as_os_str().is_empty() { Path::new(".") } else { dir };
            std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
            let probe = dir.join(format!(".obsdet-probe-{}", std::process::id()));
            std::fs::write(&probe, b"").map_err(|e| Error::io(dir, e))?;
            let _ = std::fs::remove_file(&probe);
        }
        Ok(())
    }
}
