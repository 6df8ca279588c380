//! Reading user files: every file the program reads goes through here, so that a FIFO never
//! blocks it, a device (`/dev/zero`) never fills the memory, and a file larger than its kind
//! may be is refused before it is read.
//!
//! A file is opened non-blocking and checked on the open handle (so nothing can be swapped
//! in between the check and the read): only regular files are read, at most their kind's
//! [`Limit`]. [`read_file`] follows a symlink and names its target in errors; files inside
//! a folder this program wrote (a dataset's samples) are read with `read_own_file`, which
//! refuses symlinks, since the program never writes one.

use std::fs::{File, Metadata};
use std::io::Read;
use std::path::{Path, PathBuf};

/// A kind of file and the most bytes one may hold.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Limit {
    /// What the file is, for messages ("a scene file").
    pub what: &'static str,
    /// The most bytes it may hold.
    pub(crate) max_bytes: u64,
}

/// A scene file: a scene of 500 bricks takes about 40 kB.
pub const SCENE_FILE: Limit = Limit {
    what: "a scene file",
    max_bytes: 1 << 20,
};
/// A `run --json` result read by `isolate compare`: the paper's ten take about 200 kB.
pub(crate) const RESULT_FILE: Limit = Limit {
    what: "a run result",
    max_bytes: 64 << 20,
};
/// A dataset's own JSON files (`arguments.json`, `manifest.json`, a sample's records).
pub(crate) const DATASET_METADATA: Limit = Limit {
    what: "a dataset metadata file",
    max_bytes: 64 << 20,
};
/// A dataset's COCO annotation file (`annotations.json`), read whole by the Python loader:
/// a million images take about 2 GB.
pub const COCO_FILE: Limit = Limit {
    what: "a COCO annotation file",
    max_bytes: 8 << 30,
};
/// One file of a dataset sample (a 128 x 128 PNG takes under 100 kB).
pub const SAMPLE_FILE: Limit = Limit {
    what: "a dataset sample file",
    max_bytes: 16 << 20,
};

/// Why a file could not be read.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    /// The file could not be opened or read.
    #[error("{}", path.display())]
    Io {
        /// The path.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// The path is not a regular file.
    #[error("{}: not a regular file ({what}{})", path.display(), via(target))]
    NotAFile {
        /// The path.
        path: PathBuf,
        /// What it is ("a FIFO").
        what: &'static str,
        /// Where it points, when the path is a symlink.
        target: Option<PathBuf>,
    },
    /// The file is larger than its kind may be.
    #[error("{}: {bytes} bytes, more than {what} may hold ({max} bytes){}", path.display(), via(target))]
    TooLarge {
        /// The path.
        path: PathBuf,
        /// What the file is.
        what: &'static str,
        /// Its size (at least).
        bytes: u64,
        /// The limit.
        max: u64,
        /// Where it points, when the path is a symlink.
        target: Option<PathBuf>,
    },
    /// A file inside a folder this program wrote is a symlink (the program never writes one).
    #[error("{}: a symbolic link (to {}), which isolate never writes; remove it and rewrite the file", path.display(), target.display())]
    Symlink {
        /// The path.
        path: PathBuf,
        /// Where it points.
        target: PathBuf,
    },
}

impl ReadError {
    /// What is wrong, without the path (for a message that names the file itself).
    pub(crate) fn reason(&self) -> String {
        match self {
            ReadError::Io { source, .. } => source.to_string(),
            ReadError::NotAFile { what, target, .. } => {
                format!("not a regular file ({what}{})", via(target))
            }
            ReadError::TooLarge {
                what,
                bytes,
                max,
                target,
                ..
            } => format!(
                "{bytes} bytes, more than {what} may hold ({max} bytes){}",
                via(target)
            ),
            ReadError::Symlink { target, .. } => format!(
                "a symbolic link (to {}), which isolate never writes",
                target.display()
            ),
        }
    }

    /// Whether the file does not exist.
    pub(crate) fn is_not_found(&self) -> bool {
        matches!(self, ReadError::Io { source, .. } if source.kind() == std::io::ErrorKind::NotFound)
    }
}

fn via(target: &Option<PathBuf>) -> String {
    match target {
        Some(t) => format!(", through a symbolic link to {}", t.display()),
        None => String::new(),
    }
}

/// What a file-system entry is, for messages.
pub(crate) fn file_kind(meta: &Metadata) -> &'static str {
    let t = meta.file_type();
    if t.is_dir() {
        return "a folder";
    }
    if t.is_symlink() {
        return "a symbolic link";
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if t.is_fifo() {
            return "a FIFO";
        }
        if t.is_char_device() {
            return "a character device";
        }
        if t.is_block_device() {
            return "a block device";
        }
        if t.is_socket() {
            return "a socket";
        }
    }
    if t.is_file() {
        "a regular file"
    } else {
        "not a regular file"
    }
}

fn symlink_target(path: &Path) -> Option<PathBuf> {
    let meta = std::fs::symlink_metadata(path).ok()?;
    if !meta.file_type().is_symlink() {
        return None;
    }
    Some(
        std::fs::canonicalize(path)
            .unwrap_or_else(|_| std::fs::read_link(path).unwrap_or_default()),
    )
}

/// Opens `path` for reading without blocking on a FIFO; the handle and its metadata, checked
/// to be a regular file of at most `limit`.
fn open_regular(path: &Path, limit: Limit, follow: bool) -> Result<(File, u64), ReadError> {
    let io = |source| ReadError::Io {
        path: path.to_path_buf(),
        source,
    };
    let mut options = std::fs::OpenOptions::new();
    options.read(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        let nofollow = if follow { 0 } else { libc::O_NOFOLLOW };
        options.custom_flags(libc::O_NONBLOCK | nofollow);
    }
    let file = match options.open(path) {
        Ok(f) => f,
        Err(e) if !follow && std::fs::symlink_metadata(path).is_ok_and(|m| m.is_symlink()) => {
            let _ = e;
            return Err(ReadError::Symlink {
                path: path.to_path_buf(),
                target: std::fs::read_link(path).unwrap_or_default(),
            });
        }
        Err(e) => return Err(io(e)),
    };
    let meta = file.metadata().map_err(io)?;
    if !meta.is_file() {
        return Err(ReadError::NotAFile {
            path: path.to_path_buf(),
            what: file_kind(&meta),
            target: symlink_target(path),
        });
    }
    if meta.len() > limit.max_bytes {
        return Err(too_large(path, limit, meta.len()));
    }
    Ok((file, meta.len()))
}

fn too_large(path: &Path, limit: Limit, bytes: u64) -> ReadError {
    ReadError::TooLarge {
        path: path.to_path_buf(),
        what: limit.what,
        bytes,
        max: limit.max_bytes,
        target: symlink_target(path),
    }
}

fn read_open(path: &Path, limit: Limit, follow: bool) -> Result<Vec<u8>, ReadError> {
    let (file, len) = open_regular(path, limit, follow)?;
    let mut bytes = Vec::with_capacity(len as usize);
    file.take(limit.max_bytes + 1)
        .read_to_end(&mut bytes)
        .map_err(|source| ReadError::Io {
            path: path.to_path_buf(),
            source,
        })?;
    // A file that grew while it was read.
    if bytes.len() as u64 > limit.max_bytes {
        return Err(too_large(path, limit, bytes.len() as u64));
    }
    Ok(bytes)
}

/// Reads a file a user named: a regular file (a symlink to one is followed) of at most
/// `limit`.
pub fn read_file(path: &Path, limit: Limit) -> Result<Vec<u8>, ReadError> {
    read_open(path, limit, true)
}

/// Reads a file inside a folder this program wrote: a regular file, not a symlink, of at
/// most `limit`.
pub(crate) fn read_own_file(path: &Path, limit: Limit) -> Result<Vec<u8>, ReadError> {
    read_open(path, limit, false)
}

/// [`read_own_file`] as UTF-8 text.
pub(crate) fn read_own_text(path: &Path, limit: Limit) -> Result<String, ReadError> {
    let bytes = read_own_file(path, limit)?;
    String::from_utf8(bytes).map_err(|e| ReadError::Io {
        path: path.to_path_buf(),
        source: std::io::Error::new(std::io::ErrorKind::InvalidData, e.utf8_error()),
    })
}

/// The SHA-256 (lowercase hex) of a file inside a folder this program wrote, read in pieces
/// (never whole in memory), with the same checks as `read_own_file`.
pub(crate) fn sha256_own_file(path: &Path, limit: Limit) -> Result<String, ReadError> {
    use sha2::Digest;
    let (file, _) = open_regular(path, limit, false)?;
    let mut hasher = sha2::Sha256::new();
    let mut reader = file.take(limit.max_bytes + 1);
    let mut buf = vec![0u8; 1 << 16];
    let mut total = 0u64;
    loop {
        let n = reader.read(&mut buf).map_err(|source| ReadError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        if n == 0 {
            break;
        }
        total += n as u64;
        hasher.update(&buf[..n]);
    }
    if total > limit.max_bytes {
        return Err(too_large(path, limit, total));
    }
    Ok(hex(&hasher.finalize()))
}

/// Lowercase hex of `bytes`.
pub(crate) fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    const SMALL: Limit = Limit {
        what: "a test file",
        max_bytes: 16,
    };

    #[test]
    fn reads_a_regular_file_and_refuses_one_too_large() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a");
        std::fs::write(&p, b"0123456789abcdef").unwrap();
        assert_eq!(read_file(&p, SMALL).unwrap(), b"0123456789abcdef");
        std::fs::write(&p, b"0123456789abcdefg").unwrap();
        let e = read_file(&p, SMALL).unwrap_err();
        assert!(matches!(e, ReadError::TooLarge { bytes: 17, .. }), "{e}");
        assert!(e.to_string().contains("a test file"), "{e}");
    }

    #[cfg(unix)]
    #[test]
    fn devices_fifos_and_folders_are_refused_at_once() {
        let dir = tempfile::tempdir().unwrap();
        let fifo = dir.path().join("fifo");
        let c = std::ffi::CString::new(fifo.to_str().unwrap()).unwrap();
        assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
        let e = read_file(&fifo, SMALL).unwrap_err();
        assert!(e.to_string().contains("a FIFO"), "{e}");
        let e = read_file(Path::new("/dev/zero"), SMALL).unwrap_err();
        assert!(e.to_string().contains("a character device"), "{e}");
        let e = read_file(dir.path(), SMALL).unwrap_err();
        assert!(e.to_string().contains("a folder"), "{e}");
        // Through a symlink the target is named.
        let link = dir.path().join("zero");
        std::os::unix::fs::symlink("/dev/zero", &link).unwrap();
        let e = read_file(&link, SMALL).unwrap_err();
        assert!(e.to_string().contains("symbolic link to /dev/zero"), "{e}");
        assert!(sha256_own_file(&fifo, SMALL).is_err());
    }

    #[cfg(unix)]
    #[test]
    fn own_files_are_never_read_through_a_symlink() {
        let dir = tempfile::tempdir().unwrap();
        let real = dir.path().join("real");
        std::fs::write(&real, b"x").unwrap();
        let link = dir.path().join("link");
        std::os::unix::fs::symlink(&real, &link).unwrap();
        assert_eq!(read_file(&link, SMALL).unwrap(), b"x");
        let e = read_own_file(&link, SMALL).unwrap_err();
        assert!(matches!(e, ReadError::Symlink { .. }), "{e}");
        assert!(sha256_own_file(&link, SMALL).is_err());
        assert_eq!(
            sha256_own_file(&real, SMALL).unwrap(),
            "2d711642b726b04401627ca9fbac32f5c8530fb1903cc4db02258717921a4881"
        );
        assert!(read_file(&dir.path().join("none"), SMALL)
            .unwrap_err()
            .is_not_found());
    }
}
