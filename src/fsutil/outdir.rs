//! An output folder written by one process at a time, which knows what in it this program
//! wrote.
//!
//! [`OutputDir::open`] takes an advisory lock on `.isolate.lock` (held until the value is
//! dropped; a second process is refused at once, told who holds it) and reads
//! `.isolate-output.json`, the list of the entries (top-level files and folders) this
//! program wrote there. Every entry is recorded there before it is created, so after a crash
//! the list still covers everything. `--force` ([`Policy::Replace`]) removes only the
//! listed entries; anything else in the folder is the user's and is never removed or
//! overwritten.

use std::collections::BTreeSet;
use std::fs::File;
use std::io::{Seek, Write};
use std::path::{Component, Path, PathBuf};
use std::sync::Mutex;

pub use super::error::OutputError;
use super::lock::{lock_folder, same_file, LockFailure};

/// The lock file in every output folder.
pub(crate) const LOCK_FILE: &str = ".isolate.lock";
/// The list of what this program wrote in an output folder.
pub(crate) const MANIFEST_FILE: &str = ".isolate-output.json";
/// The format of [`MANIFEST_FILE`].
const MANIFEST_FORMAT: &str = "isolate-output/1";
/// The most bytes [`MANIFEST_FILE`] may hold (it lists top-level names only: a dataset's is
/// under 1 kB).
const MANIFEST_LIMIT: super::read::Limit = super::read::Limit {
    what: "an output list",
    max_bytes: 16 << 20,
};
/// How many foreign names an error quotes.
const QUOTED_NAMES: usize = 5;

/// What to do with an earlier output of this program found in the folder.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Policy {
    /// Refuse, naming it (no `--force`).
    Refuse,
    /// Remove it, and nothing else, before writing (`--force`).
    Replace,
    /// Keep it, for a command that resumes its own earlier run (the same command only).
    Resume,
}

#[derive(serde::Serialize, serde::Deserialize)]
pub(super) struct Manifest {
    format: String,
    command: String,
    pub(super) entries: BTreeSet<String>,
}

pub(super) fn io(path: &Path) -> impl FnOnce(std::io::Error) -> OutputError + '_ {
    move |source| OutputError::Io {
        path: path.to_path_buf(),
        source,
    }
}

fn is_symlink(path: &Path) -> bool {
    std::fs::symlink_metadata(path).is_ok_and(|m| m.file_type().is_symlink())
}

/// An output folder, locked for this process, with the list of what this program wrote.
pub struct OutputDir {
    root: PathBuf,
    command: String,
    lock: Option<File>,
    /// Whether `open` made the folder (removed again if nothing was written into it).
    created: bool,
    state: Mutex<State>,
}

struct State {
    entries: BTreeSet<String>,
    foreign: BTreeSet<String>,
    /// Whether this process has written the list.
    saved: bool,
}

impl std::fmt::Debug for OutputDir {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("OutputDir")
            .field("root", &self.root)
            .field("command", &self.command)
            .finish()
    }
}

/// Says in the lock file who holds the folder (read by a process refused it).
fn write_holder(lock: &mut File, command: &str) -> std::io::Result<()> {
    let since_s = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let holder = format!(
        "pid {} running `isolate {command}`, since {since_s} s after the Unix epoch\n",
        std::process::id()
    );
    lock.set_len(0)?;
    lock.rewind()?;
    lock.write_all(holder.as_bytes())?;
    lock.sync_all()
}

/// The output list an earlier run left at `path`, `None` when there is none.
fn read_manifest(path: &Path) -> Result<Option<Manifest>, OutputError> {
    match super::read::read_own_file(path, MANIFEST_LIMIT) {
        Ok(bytes) => {
            let m: Manifest =
                serde_json::from_slice(&bytes).map_err(|e| OutputError::Manifest {
                    path: path.to_path_buf(),
                    message: format!("not an isolate output list ({e})"),
                })?;
            if m.format != MANIFEST_FORMAT {
                return Err(OutputError::Manifest {
                    path: path.to_path_buf(),
                    message: format!("format {:?}, expected {MANIFEST_FORMAT:?}", m.format),
                });
            }
            Ok(Some(m))
        }
        Err(e) if e.is_not_found() => Ok(None),
        Err(e) => Err(OutputError::Manifest {
            path: path.to_path_buf(),
            message: e.reason(),
        }),
    }
}

/// The top-level entries of `root` but the lock and the output list, once the temporary
/// files of `listed` entries are removed: each left by a process killed while writing it
/// (the caller holds the lock, so no other is writing it now). The output list's own
/// temporary files are this program's whatever it lists.
fn present_entries(
    root: &Path,
    listed: &BTreeSet<String>,
) -> Result<BTreeSet<String>, OutputError> {
    let mut present = BTreeSet::new();
    for entry in std::fs::read_dir(root).map_err(io(root))? {
        let name = entry.map_err(io(root))?.file_name();
        let name = name.to_string_lossy().into_owned();
        if name == LOCK_FILE || name == MANIFEST_FILE {
            continue;
        }
        if temporary_of(&name).is_some_and(|of| of == MANIFEST_FILE || listed.contains(of)) {
            let p = root.join(&name);
            if std::fs::symlink_metadata(&p).is_ok_and(|m| m.is_file()) {
                std::fs::remove_file(&p).map_err(io(&p))?;
                continue;
            }
        }
        present.insert(name);
    }
    Ok(present)
}

impl OutputDir {
    /// Opens (creating it if missing) `root` for `command` (as in `isolate <command>`).
    ///
    /// Refused: a folder another process holds, a symlink without `force`, a folder holding
    /// entries this program did not write without `force`, and an earlier output of this
    /// program as `policy` says. Nothing is written when it is refused, except the lock
    /// file and a folder that did not exist.
    pub fn open(
        root: &Path,
        command: &str,
        policy: Policy,
        force: bool,
    ) -> Result<OutputDir, OutputError> {
        Self::open_for(root, command, policy, force, &[] as &[&str])
    }

    /// [`OutputDir::open`] for a command that writes the top-level `names`: one of them
    /// taken by a user's file is refused first (with or without `force`, which would not
    /// help), naming it, before the refusal of a folder that holds other files.
    pub fn open_for<S: AsRef<str>>(
        root: &Path,
        command: &str,
        policy: Policy,
        force: bool,
        names: &[S],
    ) -> Result<OutputDir, OutputError> {
        if is_symlink(root) && !force {
            return Err(OutputError::Symlink {
                path: root.to_path_buf(),
                target: std::fs::read_link(root).unwrap_or_default(),
            });
        }
        if root.exists() && !root.is_dir() {
            return Err(OutputError::NotAFolder {
                path: root.to_path_buf(),
            });
        }
        let created = !root.exists();
        std::fs::create_dir_all(root).map_err(io(root))?;
        let lock_path = root.join(LOCK_FILE);
        let mut lock = match lock_folder(&lock_path) {
            Ok(lock) => lock,
            Err(e) => {
                if created {
                    let _ = std::fs::remove_dir(root);
                }
                return Err(match e {
                    LockFailure::Held(holder) => OutputError::Locked {
                        path: root.to_path_buf(),
                        holder,
                    },
                    LockFailure::Io(e) => io(&lock_path)(e),
                });
            }
        };
        let dir = OutputDir {
            root: root.to_path_buf(),
            command: command.to_string(),
            lock: None,
            created,
            state: Mutex::new(State {
                entries: BTreeSet::new(),
                foreign: BTreeSet::new(),
                saved: false,
            }),
        };
        let written = write_holder(&mut lock, command);
        let mut dir = dir;
        dir.lock = Some(lock);
        written.map_err(io(&lock_path))?;

        let earlier = read_manifest(&root.join(MANIFEST_FILE))?;
        let listed = earlier
            .as_ref()
            .map(|m| m.entries.clone())
            .unwrap_or_default();
        let present = present_entries(root, &listed)?;
        let own: BTreeSet<String> = present.intersection(&listed).cloned().collect();
        let foreign: BTreeSet<String> = present.difference(&listed).cloned().collect();
        let taken: Vec<String> = names
            .iter()
            .map(|n| n.as_ref().to_string())
            .filter(|n| foreign.contains(n))
            .collect();
        if !taken.is_empty() {
            return Err(OutputError::Taken {
                path: root.to_path_buf(),
                count: taken.len(),
                names: taken.into_iter().take(QUOTED_NAMES).collect(),
            });
        }
        if !foreign.is_empty() && !force {
            return Err(OutputError::Foreign {
                path: root.to_path_buf(),
                names: foreign.iter().take(QUOTED_NAMES).cloned().collect(),
                count: foreign.len(),
            });
        }
        let earlier_command = earlier.map(|m| m.command).unwrap_or_default();
        *dir.lock_state() = State {
            entries: own.clone(),
            foreign,
            saved: false,
        };
        let resumable = policy == Policy::Resume && earlier_command == command;
        match policy {
            _ if own.is_empty() => {}
            Policy::Replace => dir.remove_own()?,
            Policy::Resume if resumable => {}
            Policy::Refuse | Policy::Resume => {
                return Err(OutputError::Earlier {
                    path: root.to_path_buf(),
                    command: earlier_command,
                    names: own.iter().take(QUOTED_NAMES).cloned().collect(),
                    count: own.len(),
                })
            }
        }
        Ok(dir)
    }

    /// The folder.
    pub fn path(&self) -> &Path {
        &self.root
    }

    /// Whether this program wrote `name` (a top-level entry) in an earlier run being resumed.
    pub(crate) fn holds(&self, name: &str) -> bool {
        self.lock_state().entries.contains(name)
    }

    fn lock_state(&self) -> std::sync::MutexGuard<'_, State> {
        self.state
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
    }

    fn save_manifest(&self) -> Result<(), OutputError> {
        let manifest = {
            let mut state = self.lock_state();
            state.saved = true;
            Manifest {
                format: MANIFEST_FORMAT.into(),
                command: self.command.clone(),
                entries: state.entries.clone(),
            }
        };
        let bytes = super::json::pretty("the output folder's manifest", &manifest)?;
        let path = self.root.join(MANIFEST_FILE);
        super::write_atomic(&path, &bytes).map_err(io(&path))
    }

    /// Removes every entry this program wrote (a folder with what it holds; a symlink
    /// found under an entry's name is removed, never followed).
    pub(crate) fn remove_own(&self) -> Result<(), OutputError> {
        let entries = std::mem::take(&mut self.lock_state().entries);
        for name in &entries {
            let p = self.root.join(name);
            let meta = match std::fs::symlink_metadata(&p) {
                Ok(m) => m,
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => continue,
                Err(e) => return Err(io(&p)(e)),
            };
            if meta.is_dir() {
                std::fs::remove_dir_all(&p).map_err(io(&p))?;
            } else {
                std::fs::remove_file(&p).map_err(io(&p))?;
            }
        }
        self.save_manifest()
    }

    /// Refuses, before any work, the top-level `names` a command will write when one is
    /// taken by an entry this program did not write.
    pub fn check_free<S: AsRef<str>>(&self, names: &[S]) -> Result<(), OutputError> {
        Self::free(&self.lock_state(), &self.root, names)
    }

    fn free<S: AsRef<str>>(state: &State, root: &Path, names: &[S]) -> Result<(), OutputError> {
        let taken: Vec<String> = names
            .iter()
            .map(|n| n.as_ref().to_string())
            .filter(|n| state.foreign.contains(n))
            .collect();
        if taken.is_empty() {
            Ok(())
        } else {
            Err(OutputError::Taken {
                path: root.to_path_buf(),
                count: taken.len(),
                names: taken.into_iter().take(QUOTED_NAMES).collect(),
            })
        }
    }

    /// Records the top-level `names` as this program's before they are written: refused,
    /// all of them, when one is taken by an entry this program did not write.
    pub(crate) fn claim<S: AsRef<str>>(&self, names: &[S]) -> Result<(), OutputError> {
        let changed = {
            let mut state = self.lock_state();
            Self::free(&state, &self.root, names)?;
            let before = state.entries.len();
            state
                .entries
                .extend(names.iter().map(|n| n.as_ref().to_string()));
            state.entries.len() != before
        };
        if changed {
            self.save_manifest()?;
        }
        Ok(())
    }

    /// The full path of `rel` (a relative path of plain names) after claiming its first
    /// name and creating its folders, none of which may be a symlink.
    pub(crate) fn prepare(&self, rel: &Path) -> Result<PathBuf, OutputError> {
        let mut parts = Vec::new();
        for c in rel.components() {
            match c {
                Component::Normal(s) => parts.push(s.to_string_lossy().into_owned()),
                _ => {
                    return Err(OutputError::Outside {
                        path: rel.to_path_buf(),
                    })
                }
            }
        }
        let Some(first) = parts.first() else {
            return Err(OutputError::Outside {
                path: rel.to_path_buf(),
            });
        };
        self.claim(std::slice::from_ref(first))?;
        let mut dir = self.root.clone();
        for part in &parts[..parts.len() - 1] {
            dir.push(part);
            if is_symlink(&dir) {
                return Err(OutputError::Outside { path: dir });
            }
            match std::fs::create_dir(&dir) {
                Ok(()) => {}
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists && dir.is_dir() => {}
                Err(e) => return Err(io(&dir)(e)),
            }
        }
        Ok(self.root.join(rel))
    }

    /// Creates the folder `rel` (and those above it) in the output folder.
    pub(crate) fn create_dir(&self, rel: &Path) -> Result<PathBuf, OutputError> {
        let path = self.prepare(&rel.join("_"))?;
        let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        Ok(dir)
    }

    /// Writes `bytes` to `rel` atomically.
    pub fn write(&self, rel: &Path, bytes: &[u8]) -> Result<PathBuf, OutputError> {
        let path = self.prepare(rel)?;
        super::write_atomic(&path, bytes).map_err(io(&path))?;
        Ok(path)
    }

    /// Starts writing `rel` atomically (see [`super::AtomicFile`]).
    pub fn create(&self, rel: &Path) -> Result<(PathBuf, super::AtomicFile), OutputError> {
        let path = self.prepare(rel)?;
        let file = super::AtomicFile::create(&path).map_err(io(&path))?;
        Ok((path, file))
    }
}

impl Drop for OutputDir {
    /// Gives the folder back: the lock file is removed (the lock goes with it), and so are
    /// an empty list of entries and a folder `open` made that nothing was written into.
    fn drop(&mut self) {
        let (nothing_written, saved) = {
            let state = self.lock_state();
            (state.entries.is_empty(), state.saved)
        };
        if nothing_written && saved {
            let _ = std::fs::remove_file(self.root.join(MANIFEST_FILE));
        }
        let lock_path = self.root.join(LOCK_FILE);
        if let Some(lock) = self.lock.take() {
            // Only the file this process locked: never a node put in its place since.
            if same_file(&lock, &lock_path) {
                let _ = std::fs::remove_file(&lock_path);
            }
        }
        if nothing_written && self.created {
            let _ = std::fs::remove_dir(&self.root);
        }
    }
}

/// The entry a temporary file name of [`super::AtomicFile`] (`.NAME.XXXXXX.tmp`) is for.
fn temporary_of(name: &str) -> Option<&str> {
    let inner = name.strip_prefix('.')?.strip_suffix(".tmp")?;
    let (of, random) = inner.rsplit_once('.')?;
    (!of.is_empty() && random.len() >= 6 && random.chars().all(|c| c.is_ascii_alphanumeric()))
        .then_some(of)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(dir: &Path) -> BTreeSet<String> {
        std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect()
    }

    #[test]
    fn a_killed_writers_temporaries_of_listed_entries_are_removed_on_the_next_open() {
        let tmp = tempfile::tempdir().unwrap();
        let out = OutputDir::open(tmp.path(), "dataset export", Policy::Refuse, false).unwrap();
        let (_, file) = out.create(Path::new("shard-000000.tar")).unwrap();
        // Killed here: the temporary file stays (as after kill -9).
        std::mem::forget(file);
        drop(out);
        std::fs::write(tmp.path().join(".mine.abcdef.tmp"), b"user").unwrap();
        let left: Vec<String> = names(tmp.path())
            .into_iter()
            .filter(|n| n.starts_with(".shard-000000.tar."))
            .collect();
        assert_eq!(left.len(), 1, "{left:?}");
        let out = OutputDir::open(tmp.path(), "dataset export", Policy::Replace, true).unwrap();
        drop(out);
        let now = names(tmp.path());
        assert!(!now.iter().any(|n| n.starts_with(".shard-")), "{now:?}");
        assert!(
            now.contains(".mine.abcdef.tmp"),
            "the user's file is kept: {now:?}"
        );
    }

    #[test]
    fn a_killed_writers_temporary_output_list_is_removed_on_the_next_open() {
        let tmp = tempfile::tempdir().unwrap();
        let out = OutputDir::open(tmp.path(), "dataset", Policy::Resume, false).unwrap();
        out.write(Path::new("arguments.json"), b"{}").unwrap();
        drop(out);
        // Killed while the output list was being written again.
        let stray = format!(".{MANIFEST_FILE}.Qw3rTy.tmp");
        std::fs::write(tmp.path().join(&stray), b"{\"format\"").unwrap();
        for force in [false, true] {
            let out = OutputDir::open(tmp.path(), "dataset", Policy::Resume, force).unwrap();
            assert!(out.holds("arguments.json"));
            drop(out);
            assert!(!names(tmp.path()).contains(&stray));
        }
    }

    #[cfg(unix)]
    #[test]
    fn a_fifo_or_device_planted_as_the_lock_or_the_list_is_refused_and_kept() {
        use std::os::unix::fs::FileTypeExt;
        let tmp = tempfile::tempdir().unwrap();
        let c = |p: &Path| std::ffi::CString::new(p.as_os_str().as_encoded_bytes()).unwrap();
        for (name, says) in [
            (LOCK_FILE, "a FIFO, not the lock file"),
            (MANIFEST_FILE, "not a regular file (a FIFO)"),
        ] {
            let dir = tmp.path().join(name.trim_start_matches('.'));
            std::fs::create_dir(&dir).unwrap();
            let node = dir.join(name);
            assert_eq!(unsafe { libc::mkfifo(c(&node).as_ptr(), 0o600) }, 0);
            let e = OutputDir::open(&dir, "run", Policy::Refuse, true).unwrap_err();
            let text = crate::error::chain_text(&e);
            assert!(text.contains(says), "{name}: {text}");
            assert!(std::fs::symlink_metadata(&node)
                .unwrap()
                .file_type()
                .is_fifo());
        }
        let dir = tmp.path().join("zero");
        std::fs::create_dir(&dir).unwrap();
        std::os::unix::fs::symlink("/dev/zero", dir.join(MANIFEST_FILE)).unwrap();
        let e = OutputDir::open(&dir, "run", Policy::Refuse, true).unwrap_err();
        assert!(e.to_string().contains("symbolic link"), "{e}");
    }

    #[test]
    fn a_second_open_is_refused_naming_the_holder() {
        let tmp = tempfile::tempdir().unwrap();
        let first = OutputDir::open(tmp.path(), "render", Policy::Refuse, false).unwrap();
        let e = OutputDir::open(tmp.path(), "render", Policy::Refuse, false).unwrap_err();
        let text = e.to_string();
        assert!(matches!(e, OutputError::Locked { .. }), "{text}");
        assert!(
            text.contains(&format!("pid {}", std::process::id())),
            "{text}"
        );
        drop(first);
        OutputDir::open(tmp.path(), "render", Policy::Refuse, false).unwrap();
    }

    #[test]
    fn a_folder_nothing_was_written_into_is_left_as_it_was() {
        let tmp = tempfile::tempdir().unwrap();
        let new = tmp.path().join("new");
        drop(OutputDir::open(&new, "render", Policy::Refuse, false).unwrap());
        assert!(!new.exists());
        let out = OutputDir::open(&new, "render", Policy::Refuse, false).unwrap();
        out.write(Path::new("a.png"), b"png").unwrap();
        drop(out);
        assert_eq!(
            names(&new),
            BTreeSet::from(["a.png".to_string(), MANIFEST_FILE.to_string()])
        );
    }

    #[test]
    fn force_removes_only_what_this_program_wrote() {
        let tmp = tempfile::tempdir().unwrap();
        std::fs::write(tmp.path().join("mine.txt"), b"user").unwrap();
        assert!(matches!(
            OutputDir::open(tmp.path(), "run", Policy::Refuse, false),
            Err(OutputError::Foreign { count: 1, .. })
        ));
        {
            let out = OutputDir::open(tmp.path(), "run", Policy::Refuse, true).unwrap();
            out.write(Path::new("results.json"), b"{}").unwrap();
            out.write(Path::new("episodes/a.gif"), b"gif").unwrap();
            assert!(matches!(
                out.write(Path::new("mine.txt"), b"x"),
                Err(OutputError::Taken { .. })
            ));
        }
        let e = OutputDir::open(tmp.path(), "run", Policy::Refuse, false).unwrap_err();
        assert!(matches!(e, OutputError::Foreign { .. }), "{e}");
        let out = OutputDir::open(tmp.path(), "run", Policy::Replace, true).unwrap();
        drop(out);
        let left = names(tmp.path());
        assert!(left.contains("mine.txt"), "{left:?}");
        assert!(!left.contains("results.json") && !left.contains("episodes"));
        assert_eq!(std::fs::read(tmp.path().join("mine.txt")).unwrap(), b"user");
    }

    #[test]
    fn earlier_output_is_refused_resumed_or_replaced() {
        let tmp = tempfile::tempdir().unwrap();
        let out = OutputDir::open(tmp.path(), "dataset", Policy::Resume, false).unwrap();
        out.write(Path::new("arguments.json"), b"{}").unwrap();
        drop(out);
        let e = OutputDir::open(tmp.path(), "render", Policy::Refuse, false).unwrap_err();
        assert!(e.to_string().contains("`isolate dataset`"), "{e}");
        let e = OutputDir::open(tmp.path(), "run", Policy::Resume, false).unwrap_err();
        assert!(matches!(e, OutputError::Earlier { .. }), "{e}");
        let out = OutputDir::open(tmp.path(), "dataset", Policy::Resume, false).unwrap();
        assert!(out.holds("arguments.json"));
    }

    #[cfg(unix)]
    #[test]
    fn symlinks_are_refused_or_never_followed() {
        let tmp = tempfile::tempdir().unwrap();
        let real = tmp.path().join("real");
        std::fs::create_dir(&real).unwrap();
        let link = tmp.path().join("link");
        std::os::unix::fs::symlink(&real, &link).unwrap();
        let e = OutputDir::open(&link, "render", Policy::Refuse, false).unwrap_err();
        assert!(matches!(e, OutputError::Symlink { .. }), "{e}");
        assert!(names(&real).is_empty());
        // A symlinked sub-folder inside a forced folder is not written through.
        let out_dir = tmp.path().join("out");
        std::fs::create_dir(&out_dir).unwrap();
        std::os::unix::fs::symlink(&real, out_dir.join("episodes")).unwrap();
        let out = OutputDir::open(&out_dir, "run", Policy::Refuse, true).unwrap();
        assert!(out.write(Path::new("episodes/a.gif"), b"x").is_err());
        assert!(out.write(Path::new("../escape.txt"), b"x").is_err());
        assert!(names(&real).is_empty());
        assert!(!tmp.path().join("escape.txt").exists());
    }

    #[cfg(unix)]
    #[test]
    fn a_symlink_planted_as_the_lock_file_is_not_followed() {
        let tmp = tempfile::tempdir().unwrap();
        let victim = tmp.path().join("victim.txt");
        std::fs::write(&victim, b"keep").unwrap();
        let out_dir = tmp.path().join("out");
        std::fs::create_dir(&out_dir).unwrap();
        std::os::unix::fs::symlink(&victim, out_dir.join(LOCK_FILE)).unwrap();
        assert!(OutputDir::open(&out_dir, "run", Policy::Refuse, true).is_err());
        assert_eq!(std::fs::read(&victim).unwrap(), b"keep");
    }
}
