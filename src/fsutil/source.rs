//! Commands that read a folder and write another: a shared hold on what they read
//! ([`SourceLock`]) and the refusal of an output folder that would overwrite it
//! ([`refuse_overlap`]).

use std::fs::File;
use std::path::{Path, PathBuf};

use super::lock::{holder_of, open_lock_file, same_file};
use super::outdir::{io, Manifest, OutputError, LOCK_FILE, MANIFEST_FILE};

/// A shared hold on a folder an [`OutputDir`](super::OutputDir) writes, for a command that reads it (an
/// export, a merge): readers share it, and while one holds it a writer is refused; while a
/// writer holds the folder the reader is refused, told who writes it. A folder that cannot
/// be written (a read-only copy) is read without a hold, since no writer can change it.
pub(crate) struct SourceLock {
    lock: Option<(File, PathBuf)>,
}

impl Drop for SourceLock {
    /// The last reader removes the lock file (it holds the lock alone when it can make it
    /// exclusive; a process that opened the file meanwhile finds it unlinked and retries).
    fn drop(&mut self) {
        if let Some((lock, path)) = self.lock.take() {
            if lock.try_lock().is_ok() && same_file(&lock, &path) {
                let _ = std::fs::remove_file(&path);
            }
        }
    }
}

impl SourceLock {
    /// Takes the hold on `root`, a folder that exists.
    pub(crate) fn acquire(root: &Path) -> Result<SourceLock, OutputError> {
        let path = root.join(LOCK_FILE);
        for _ in 0..10 {
            let lock = match open_lock_file(&path) {
                Ok(f) => f,
                Err(e)
                    if matches!(
                        e.kind(),
                        std::io::ErrorKind::PermissionDenied
                            | std::io::ErrorKind::ReadOnlyFilesystem
                    ) =>
                {
                    return Ok(SourceLock { lock: None })
                }
                Err(e) => return Err(io(&path)(e)),
            };
            match lock.try_lock_shared() {
                Ok(()) => {}
                Err(std::fs::TryLockError::WouldBlock) => {
                    return Err(OutputError::Locked {
                        path: root.to_path_buf(),
                        holder: holder_of(&lock),
                    });
                }
                Err(std::fs::TryLockError::Error(e)) => return Err(io(&path)(e)),
            }
            if same_file(&lock, &path) {
                return Ok(SourceLock {
                    lock: Some((lock, path)),
                });
            }
        }
        Err(OutputError::Locked {
            path: root.to_path_buf(),
            holder: "the lock file keeps being replaced".into(),
        })
    }
}

/// `path` made absolute with every symlink resolved, for a path that may not exist yet: its
/// longest existing ancestor is resolved and the rest appended (`..` taken lexically there).
pub fn resolve(path: &Path) -> std::io::Result<PathBuf> {
    let absolute = if path.is_absolute() {
        path.to_path_buf()
    } else {
        std::env::current_dir()?.join(path)
    };
    let mut rest = Vec::new();
    let mut existing = absolute.as_path();
    let base = loop {
        match std::fs::canonicalize(existing) {
            Ok(p) => break p,
            Err(_) => match (existing.parent(), existing.file_name()) {
                (Some(parent), Some(name)) => {
                    rest.push(name.to_os_string());
                    existing = parent;
                }
                // `..` or the root: taken lexically below.
                (Some(parent), None) => {
                    rest.push("..".into());
                    existing = parent;
                }
                (None, _) => break PathBuf::from("/"),
            },
        }
    };
    let mut out = base;
    for part in rest.iter().rev() {
        if part == ".." {
            out.pop();
        } else {
            out.push(part);
        }
    }
    Ok(out)
}

/// Refuses, before anything is removed or written, an output folder `out` that is the
/// folder a command reads (`source`), lies inside it, or holds it under a name that
/// `out`'s earlier output lists (which `--force` would remove). `what` names the source
/// in the message ("the dataset being exported").
pub(crate) fn refuse_overlap(source: &Path, out: &Path, what: &str) -> Result<(), OutputError> {
    let src = resolve(source).map_err(io(source))?;
    let dst = resolve(out).map_err(io(out))?;
    let refuse = |how: &str| {
        Err(OutputError::Overlap {
            path: out.to_path_buf(),
            message: format!(
                "{how} {what}, {} (resolved, {}); give another folder",
                source.display(),
                src.display()
            ),
        })
    };
    if dst == src {
        return refuse("is");
    }
    if dst.starts_with(&src) {
        return refuse("is inside");
    }
    if let Ok(inner) = src.strip_prefix(&dst) {
        let first = inner
            .components()
            .next()
            .map(|c| c.as_os_str().to_string_lossy().into_owned())
            .unwrap_or_default();
        let manifest = dst.join(MANIFEST_FILE);
        let listed = super::read::read_file(&manifest, super::read::DATASET_METADATA)
            .ok()
            .and_then(|b| serde_json::from_slice::<Manifest>(&b).ok())
            .is_some_and(|m| m.entries.contains(&first));
        if listed {
            return refuse("holds, as an earlier output it would replace,");
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fsutil::{OutputDir, Policy};

    #[test]
    fn readers_share_a_folder_and_exclude_its_writer() {
        let tmp = tempfile::tempdir().unwrap();
        let writer = OutputDir::open(tmp.path(), "dataset", Policy::Refuse, false).unwrap();
        writer.write(Path::new("a.json"), b"{}").unwrap();
        let e = SourceLock::acquire(tmp.path()).err().unwrap();
        assert!(
            e.to_string().contains(&format!(
                "pid {} running `isolate dataset`",
                std::process::id()
            )),
            "{e}"
        );
        drop(writer);
        let first = SourceLock::acquire(tmp.path()).unwrap();
        let second = SourceLock::acquire(tmp.path()).unwrap();
        let e = OutputDir::open(tmp.path(), "dataset", Policy::Resume, false).unwrap_err();
        assert!(matches!(e, OutputError::Locked { .. }), "{e}");
        drop((first, second));
        assert!(
            !tmp.path().join(LOCK_FILE).exists(),
            "the last reader removes it"
        );
        OutputDir::open(tmp.path(), "dataset", Policy::Resume, false).unwrap();
    }

    #[cfg(unix)]
    #[test]
    fn an_output_folder_that_is_or_is_inside_the_source_is_refused() {
        let tmp = tempfile::tempdir().unwrap();
        let src = tmp.path().join("ds");
        std::fs::create_dir(&src).unwrap();
        std::os::unix::fs::symlink(&src, tmp.path().join("link")).unwrap();
        for out in [
            src.clone(),
            tmp.path().join("link"),
            src.join("../ds"),
            src.join("."),
            src.join("new/deeper"),
            tmp.path().join("link/new"),
        ] {
            let e = refuse_overlap(&src, &out, "the dataset being exported").unwrap_err();
            assert!(e.to_string().contains("the dataset being exported"), "{e}");
        }
        refuse_overlap(&src, &tmp.path().join("other"), "x").unwrap();
        refuse_overlap(&src, &tmp.path().join("ds2"), "x").unwrap();
        // The folder holding the source is fine unless its earlier output lists the source.
        refuse_overlap(&src, tmp.path(), "x").unwrap();
        let earlier = tempfile::tempdir().unwrap();
        let out = OutputDir::open(earlier.path(), "t", Policy::Refuse, false).unwrap();
        let train = out.create_dir(Path::new("train")).unwrap();
        drop(out);
        refuse_overlap(&train, earlier.path(), "x").unwrap_err();
    }
}
