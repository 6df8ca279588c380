//! Why an output folder cannot be written, each refusal saying what to do.

use std::path::PathBuf;

/// Why an output folder cannot be written.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// What was to be written could not be serialised.
    #[error(transparent)]
    Json(#[from] super::json::JsonError),
    /// A file-system call failed.
    #[error("{}", path.display())]
    Io {
        /// The path.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// Another process holds the folder.
    #[error("{} is being written by another isolate process ({holder}); wait for it to finish or use another folder (nothing was written)", path.display())]
    Locked {
        /// The folder.
        path: PathBuf,
        /// What the lock file says about its holder.
        holder: String,
    },
    /// The folder is a symlink.
    #[error("{} is a symbolic link (to {}); pass --force to write where it points, or give the real folder (nothing was written)", path.display(), target.display())]
    Symlink {
        /// The folder.
        path: PathBuf,
        /// Where it points.
        target: PathBuf,
    },
    /// Something other than a folder is in the way.
    #[error("{} exists and is not a folder (nothing was written)", path.display())]
    NotAFolder {
        /// The path.
        path: PathBuf,
    },
    /// The folder holds files this program did not write.
    #[error("{} holds {} this program did not write ({}); use an empty folder, or pass --force to write beside them (they are kept) (nothing was written)", path.display(), count_files(*count), quote(names, *count))]
    Foreign {
        /// The folder.
        path: PathBuf,
        /// The first few names.
        names: Vec<String>,
        /// How many there are.
        count: usize,
    },
    /// A name this command writes is taken by a file this program did not write.
    #[error("{} holds {}, which this program did not write and would have to overwrite; move {} away (--force never replaces a user's files; nothing was written)", path.display(), quote(names, *count), if *count == 1 { "it" } else { "them" })]
    Taken {
        /// The folder.
        path: PathBuf,
        /// The names.
        names: Vec<String>,
        /// How many there are.
        count: usize,
    },
    /// The folder holds an earlier output.
    #[error("{} already holds the output of `isolate {command}` ({}); pass --force to replace it (only what isolate wrote is removed; nothing was written)", path.display(), quote(names, *count))]
    Earlier {
        /// The folder.
        path: PathBuf,
        /// The command that wrote it.
        command: String,
        /// The first few of its entries.
        names: Vec<String>,
        /// How many there are.
        count: usize,
    },
    /// The list of what this program wrote is unreadable.
    #[error("{}: {message}; it lists what isolate wrote in the folder: remove the folder by hand if it holds nothing of yours (nothing was written)", path.display())]
    Manifest {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// The output folder is (or is inside) the folder the command reads.
    #[error("{}: {message} (nothing was removed or written)", path.display())]
    Overlap {
        /// The output folder.
        path: PathBuf,
        /// How it overlaps.
        message: String,
    },
    /// A path given to write is not a plain relative path inside the folder.
    #[error("{}: not a path inside the output folder", path.display())]
    Outside {
        /// The path.
        path: PathBuf,
    },
}

fn count_files(n: usize) -> String {
    if n == 1 {
        "1 entry".into()
    } else {
        format!("{n} entries")
    }
}

fn quote(names: &[String], count: usize) -> String {
    let mut s = names.join(", ");
    if count > names.len() {
        s.push_str(&format!(" and {} more", count - names.len()));
    }
    s
}
