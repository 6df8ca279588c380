//! File-system helpers: every file the program writes goes through here, so that nothing
//! is ever left half-written, nothing is written through a planted symlink, and one
//! process at a time writes an output folder ([`OutputDir`]).

mod error;
pub mod json;
mod lock;
mod outdir;
pub mod read;
mod source;

pub use json::JsonError;
pub use outdir::{OutputDir, OutputError, Policy};
pub use read::{read_file, ReadError};
pub use source::resolve;
pub(crate) use source::{refuse_overlap, SourceLock};

use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// The folder `path` is in (`.` for a bare file name).
fn parent_dir(path: &Path) -> &Path {
    match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    }
}

/// Syncs a folder, so that a rename inside it survives a power cut. Folders cannot be
/// opened for syncing on every platform; there the rename is as durable as the OS makes it.
pub(crate) fn sync_dir(dir: &Path) -> std::io::Result<()> {
    #[cfg(unix)]
    {
        std::fs::File::open(dir)?.sync_all()
    }
    #[cfg(not(unix))]
    {
        let _ = dir;
        Ok(())
    }
}

/// A file being written: a temporary file created exclusively (`O_EXCL`, so a planted
/// symlink is never followed) with an unpredictable name in the destination's folder,
/// renamed over the destination by [`AtomicFile::commit`]. Dropped without a commit, the
/// temporary file is removed and the destination is untouched.
pub struct AtomicFile {
    file: BufWriter<tempfile::NamedTempFile>,
    path: PathBuf,
}

/// Refuses a destination that is not a regular file: a device, a FIFO, a socket or a folder
/// at `path`, or at the end of a symlink there. Renaming over such a node would replace it
/// (`--urdf /dev/null`, run as root, would replace the system's `/dev/null`), so nothing
/// isolate writes replaces anything but a regular file; a missing path is free.
pub fn check_replaceable(path: &Path) -> std::io::Result<()> {
    let refuse = |what: &str| {
        std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            format!("{what}, not a regular file; isolate writes only regular files and never replaces anything else (nothing was written)"),
        )
    };
    let meta = match std::fs::symlink_metadata(path) {
        Ok(m) => m,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        Err(e) => return Err(e),
    };
    if meta.file_type().is_symlink() {
        return match std::fs::metadata(path) {
            Ok(target) if !target.is_file() => Err(refuse(&format!(
                "a symbolic link to {}",
                read::file_kind(&target)
            ))),
            // A dangling link, or one to a regular file: the rename replaces the link itself.
            _ => Ok(()),
        };
    }
    if !meta.is_file() {
        return Err(refuse(read::file_kind(&meta)));
    }
    Ok(())
}

impl AtomicFile {
    /// Starts writing `path`; refused where something other than a regular file is there
    /// ([`check_replaceable`]).
    pub fn create(path: &Path) -> std::io::Result<AtomicFile> {
        check_replaceable(path)?;
        let name = path.file_name().ok_or_else(|| {
            std::io::Error::new(std::io::ErrorKind::InvalidInput, "not a file path")
        })?;
        let prefix = format!(".{}.", name.to_string_lossy());
        let mut builder = tempfile::Builder::new();
        builder.prefix(&prefix).suffix(".tmp");
        // The mode a plain `File::create` gives (0666 less the umask), not tempfile's 0600.
        #[cfg(unix)]
        builder.permissions(std::os::unix::fs::PermissionsExt::from_mode(0o666));
        let tmp = builder.tempfile_in(parent_dir(path))?;
        Ok(AtomicFile {
            file: BufWriter::with_capacity(1 << 16, tmp),
            path: path.to_path_buf(),
        })
    }

    /// Flushes and syncs the file, renames it into place (replacing a file or a symlink
    /// there, never writing through one) and syncs the folder.
    pub fn commit(self) -> std::io::Result<()> {
        self.finish(true)
    }

    /// [`AtomicFile::commit`] for a file that must not exist: refused
    /// ([`std::io::ErrorKind::AlreadyExists`], the temporary file removed) when anything is
    /// at the destination, however it got there since [`AtomicFile::create`].
    pub(crate) fn commit_new(self) -> std::io::Result<()> {
        self.finish(false)
    }

    /// Flushes, syncs and renames into place, replacing a regular file there or not.
    fn finish(self, replace: bool) -> std::io::Result<()> {
        let tmp = self.file.into_inner().map_err(|e| e.into_error())?;
        tmp.as_file().sync_all()?;
        if replace {
            // Checked again: a node may have been put there while the file was written.
            check_replaceable(&self.path)?;
            tmp.persist(&self.path).map_err(|e| e.error)?;
        } else {
            tmp.persist_noclobber(&self.path).map_err(|e| e.error)?;
        }
        sync_dir(parent_dir(&self.path))
    }
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.file.write(buf)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.file.flush()
    }
}

/// Writes `bytes` to a new file `path` through an [`AtomicFile`], never replacing anything:
/// [`std::io::ErrorKind::AlreadyExists`] when something is there.
pub fn write_new(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let mut f = AtomicFile::create(path)?;
    f.write_all(bytes)?;
    f.commit_new()
}

/// Writes `bytes` to `path` through an [`AtomicFile`]: a reader sees either the old content
/// (or no file) or the new one, never a part.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let mut f = AtomicFile::create(path)?;
    f.write_all(bytes)?;
    f.commit()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_and_replaces() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.txt");
        write_atomic(&p, b"one").unwrap();
        write_atomic(&p, b"two").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"two");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let plain = dir.path().join("plain.txt");
            std::fs::write(&plain, b"x").unwrap();
            let mode = |p: &Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
            assert_eq!(mode(&p), mode(&plain));
        }
    }

    #[test]
    fn a_new_file_never_replaces_one() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.rrd");
        write_new(&p, b"one").unwrap();
        let e = write_new(&p, b"two").unwrap_err();
        assert_eq!(e.kind(), std::io::ErrorKind::AlreadyExists);
        assert_eq!(std::fs::read(&p).unwrap(), b"one");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn missing_folder_is_an_error_and_leaves_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("no/such/a.txt");
        assert!(write_atomic(&p, b"x").is_err());
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    }

    #[test]
    fn an_uncommitted_file_leaves_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.txt");
        {
            let mut f = AtomicFile::create(&p).unwrap();
            f.write_all(b"partial").unwrap();
        }
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    }

    #[cfg(unix)]
    #[test]
    fn devices_fifos_folders_and_links_to_them_are_never_replaced() {
        use std::os::unix::fs::FileTypeExt;
        let dir = tempfile::tempdir().unwrap();
        let fifo = dir.path().join("fifo");
        let c = std::ffi::CString::new(fifo.as_os_str().as_encoded_bytes()).unwrap();
        assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o644) }, 0);
        let folder = dir.path().join("folder");
        std::fs::create_dir(&folder).unwrap();
        let to_null = dir.path().join("to-null");
        std::os::unix::fs::symlink("/dev/null", &to_null).unwrap();
        for (path, what) in [
            (Path::new("/dev/null"), "a character device"),
            (fifo.as_path(), "a FIFO"),
            (folder.as_path(), "a folder"),
            (to_null.as_path(), "a symbolic link to a character device"),
        ] {
            let e = write_atomic(path, b"x").err().unwrap();
            assert!(e.to_string().starts_with(what), "{}: {e}", path.display());
        }
        assert!(std::fs::symlink_metadata(&fifo)
            .unwrap()
            .file_type()
            .is_fifo());
        assert!(std::fs::symlink_metadata(&to_null).unwrap().is_symlink());
        assert_eq!(std::fs::read_dir(&folder).unwrap().count(), 0);
        // Nothing but the four nodes is left (no temporary file).
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 3);
    }

    #[cfg(unix)]
    #[test]
    fn symlinks_planted_at_the_old_temporary_names_and_the_destination_are_not_followed() {
        let dir = tempfile::tempdir().unwrap();
        let victim = dir.path().join("victim.txt");
        std::fs::write(&victim, b"keep").unwrap();
        let out = dir.path().join("out");
        std::fs::create_dir(&out).unwrap();
        // The names the program used before (predictable) and the destination itself.
        for name in [
            format!(".a.txt.tmp-{}", std::process::id()),
            ".a.txt.tmp".to_string(),
            "a.txt".to_string(),
        ] {
            std::os::unix::fs::symlink(&victim, out.join(name)).unwrap();
        }
        write_atomic(&out.join("a.txt"), b"new").unwrap();
        assert_eq!(std::fs::read(&victim).unwrap(), b"keep");
        assert_eq!(std::fs::read(out.join("a.txt")).unwrap(), b"new");
        assert!(!std::fs::symlink_metadata(out.join("a.txt"))
            .unwrap()
            .file_type()
            .is_symlink());
    }
}
