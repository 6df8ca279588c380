//! The lock file of an output folder (`.isolate.lock`): opened without following a symlink
//! or blocking on a FIFO, held by one writer (or shared by readers), and what it says about
//! its holder.

use std::fs::File;
use std::io::Read;
use std::path::Path;

/// Opens the lock file without following a symlink planted under its name, without
/// blocking on a FIFO planted there, and refuses anything there but a regular file (a
/// device or a FIFO is never opened for locking, nor removed afterwards).
pub(super) fn open_lock_file(path: &Path) -> std::io::Result<File> {
    let not_a_lock = |what: &str| {
        std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            format!("{what}, not the lock file isolate writes (a regular file); remove it and run again (nothing was written)"),
        )
    };
    if let Ok(meta) = std::fs::symlink_metadata(path) {
        if !meta.is_file() && !meta.file_type().is_symlink() {
            return Err(not_a_lock(super::read::file_kind(&meta)));
        }
    }
    let mut options = std::fs::OpenOptions::new();
    options.read(true).write(true).create(true).truncate(false);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        options.custom_flags(libc::O_NOFOLLOW | libc::O_NONBLOCK);
    }
    let file = options.open(path)?;
    let meta = file.metadata()?;
    if !meta.is_file() {
        return Err(not_a_lock(super::read::file_kind(&meta)));
    }
    Ok(file)
}

/// What a held lock file says about its holder (at most 200 characters).
pub(super) fn holder_of(lock: &File) -> String {
    let mut bytes = Vec::new();
    let _ = lock.take(1024).read_to_end(&mut bytes);
    let holder = String::from_utf8_lossy(&bytes);
    let holder = holder.trim();
    if holder.is_empty() {
        "it has not said who it is yet".into()
    } else {
        with_age(holder).chars().take(200).collect()
    }
}

/// The holder's line with its start (written as seconds since the Unix epoch) given as how
/// long ago it was: "pid 7 running `isolate dataset`, started 42 s ago".
fn with_age(holder: &str) -> String {
    let parsed = holder.split_once(", since ").and_then(|(who, rest)| {
        let since_s: u64 = rest.strip_suffix(" s after the Unix epoch")?.parse().ok()?;
        Some((who, since_s))
    });
    let Some((who, since_s)) = parsed else {
        return holder.to_string();
    };
    let now_s = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    format!("{who}, started {} s ago", now_s.saturating_sub(since_s))
}

pub(super) enum LockFailure {
    Held(String),
    Io(std::io::Error),
}

/// Locks the lock file at `path`. The file is removed when a holder is done, so a lock taken
/// on a file that has since been unlinked (and replaced by another process's) is retried.
pub(super) fn lock_folder(path: &Path) -> Result<File, LockFailure> {
    for _ in 0..10 {
        let lock = open_lock_file(path).map_err(LockFailure::Io)?;
        match lock.try_lock() {
            Ok(()) => {}
            Err(std::fs::TryLockError::WouldBlock) => {
                return Err(LockFailure::Held(holder_of(&lock)))
            }
            Err(std::fs::TryLockError::Error(e)) => return Err(LockFailure::Io(e)),
        }
        if same_file(&lock, path) {
            return Ok(lock);
        }
    }
    Err(LockFailure::Held(
        "the lock file keeps being replaced".into(),
    ))
}

#[cfg(unix)]
pub(super) fn same_file(file: &File, path: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (file.metadata(), std::fs::symlink_metadata(path)) {
        (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
        _ => false,
    }
}

#[cfg(not(unix))]
pub(super) fn same_file(_file: &File, path: &Path) -> bool {
    path.exists()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lock_ages_are_given_in_seconds_ago() {
        let now_s = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .unwrap()
            .as_secs();
        let line = format!(
            "pid 7 running `isolate dataset`, since {} s after the Unix epoch",
            now_s - 42
        );
        let aged = with_age(&line);
        assert!(
            aged.starts_with("pid 7 running `isolate dataset`, started 4"),
            "{aged}"
        );
        assert!(aged.ends_with(" s ago"), "{aged}");
        assert_eq!(with_age("someone else"), "someone else");
    }
}
