//! A dataset's sample folders: written under a temporary name and renamed into place whole,
//! each with its checksum record, and verified against it (resume, merge and export read
//! only samples that pass).

use std::collections::BTreeMap;
use std::io::Write;
use std::path::Path;

use sha2::{Digest, Sha256};

use super::{io, ArgumentsFile, DatasetError};
use crate::fsutil::read::{
    read_own_file, read_own_text, sha256_own_file, DATASET_METADATA, SAMPLE_FILE,
};

/// The checksum record in every sample folder, in `sha256sum` format (`sha256sum -c
/// files.sha256` inside the folder checks it), written last before the folder is renamed.
pub(crate) const SAMPLE_RECORD: &str = "files.sha256";

/// The top-level entries of a dataset folder.
pub(super) const DATASET_FILES: [&str; 6] = [
    "arguments.json",
    "samples",
    "annotations.json",
    "annotations",
    "manifest.json",
    "README.md",
];

/// File name -> SHA-256 (hex) of one sample's files.
pub(crate) type Checksums = BTreeMap<String, String>;

pub(super) fn sha256_hex(bytes: &[u8]) -> String {
    crate::fsutil::read::hex(&Sha256::digest(bytes))
}

pub(super) fn sample_name(k: usize) -> String {
    format!("{k:06}")
}

/// A sample folder being written: a fresh folder with an unpredictable name inside
/// `samples/`, renamed to `samples/NNNNNN` by [`SampleFolder::commit`].
pub(super) struct SampleFolder {
    tmp: tempfile::TempDir,
    checksums: Checksums,
}

impl SampleFolder {
    pub(super) fn new(samples_dir: &Path, k: usize) -> Result<SampleFolder, DatasetError> {
        let prefix = format!(".{}.", sample_name(k));
        let mut builder = tempfile::Builder::new();
        builder.prefix(&prefix).suffix(".tmp");
        #[cfg(unix)]
        builder.permissions(std::os::unix::fs::PermissionsExt::from_mode(0o777));
        let tmp = builder.tempdir_in(samples_dir).map_err(io(samples_dir))?;
        Ok(SampleFolder {
            tmp,
            checksums: Checksums::new(),
        })
    }

    pub(super) fn put(&mut self, name: &str, bytes: &[u8]) -> Result<(), DatasetError> {
        let path = self.tmp.path().join(name);
        (|| {
            let mut f = std::fs::File::create_new(&path)?;
            f.write_all(bytes)?;
            f.sync_all()
        })()
        .map_err(io(&path))?;
        self.checksums.insert(name.to_string(), sha256_hex(bytes));
        Ok(())
    }

    /// Writes the checksum record, syncs, and renames the folder to `final_dir` (replacing
    /// a folder that failed its checksums).
    pub(super) fn commit(mut self, final_dir: &Path) -> Result<Checksums, DatasetError> {
        let record = record_text(&self.checksums);
        let checksums = std::mem::take(&mut self.checksums);
        self.put(SAMPLE_RECORD, record.as_bytes())?;
        let tmp_path = self.tmp.path().to_path_buf();
        crate::fsutil::sync_dir(&tmp_path).map_err(io(&tmp_path))?;
        if std::fs::symlink_metadata(final_dir).is_ok() {
            remove_entry(final_dir)?;
        }
        std::fs::rename(&tmp_path, final_dir).map_err(io(final_dir))?;
        let _ = self.tmp.keep();
        if let Some(parent) = final_dir.parent() {
            crate::fsutil::sync_dir(parent).map_err(io(parent))?;
        }
        Ok(checksums)
    }
}

pub(super) fn remove_entry(path: &Path) -> Result<(), DatasetError> {
    let meta = std::fs::symlink_metadata(path).map_err(io(path))?;
    if meta.is_dir() {
        std::fs::remove_dir_all(path).map_err(io(path))
    } else {
        std::fs::remove_file(path).map_err(io(path))
    }
}

fn record_text(checksums: &Checksums) -> String {
    checksums
        .iter()
        .map(|(name, hex)| format!("{hex}  {name}\n"))
        .collect()
}

/// What a sample folder on disk is.
#[derive(Debug)]
pub(super) enum Found {
    /// Complete: every file its record lists, with that checksum, and nothing else.
    Complete(Checksums),
    /// No folder.
    Missing,
    /// A folder that fails its record, and why.
    Corrupt(String),
}

/// Checks a sample folder against its checksum record.
pub(super) fn verify_sample(dir: &Path) -> Found {
    let Ok(meta) = std::fs::symlink_metadata(dir) else {
        return Found::Missing;
    };
    if !meta.is_dir() {
        return Found::Corrupt("not a folder".into());
    }
    let record = match read_own_text(&dir.join(SAMPLE_RECORD), DATASET_METADATA) {
        Ok(r) => r,
        Err(e) if e.is_not_found() => return Found::Corrupt(format!("no {SAMPLE_RECORD}")),
        Err(e) => return Found::Corrupt(crate::error::chain_text(&e)),
    };
    let mut checksums = Checksums::new();
    for line in record.lines() {
        let Some((hex, name)) = line.split_once("  ") else {
            return Found::Corrupt(format!("{SAMPLE_RECORD}: malformed line {line:?}"));
        };
        checksums.insert(name.to_string(), hex.to_string());
    }
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Found::Corrupt("unreadable".into());
    };
    let mut present: Vec<String> = entries
        .filter_map(|e| e.ok().map(|e| e.file_name().to_string_lossy().into_owned()))
        .filter(|n| n != SAMPLE_RECORD)
        .collect();
    present.sort();
    let listed: Vec<&String> = checksums.keys().collect();
    if present.iter().collect::<Vec<_>>() != listed {
        let missing = listed.iter().filter(|n| !present.contains(n)).count();
        let extra = present.len() + missing - listed.len();
        return Found::Corrupt(format!(
            "{missing} of its {} files missing, {extra} not in {SAMPLE_RECORD}",
            listed.len()
        ));
    }
    for (name, hex) in &checksums {
        match sha256_own_file(&dir.join(name), SAMPLE_FILE) {
            Ok(found) if found == *hex => {}
            Ok(_) => return Found::Corrupt(format!("{name}: checksum differs")),
            Err(e) => return Found::Corrupt(crate::error::chain_text(&e)),
        }
    }
    Found::Complete(checksums)
}

/// Verifies the samples `wanted` found in `samples_dir`, in parallel.
/// The `samples` folder of the dataset `dir`, refused where it is a symbolic link (or not a
/// folder): a reader of the dataset (export, merge) reads only what lies inside it.
pub(super) fn samples_folder(dir: &Path) -> Result<std::path::PathBuf, DatasetError> {
    let samples = dir.join("samples");
    match std::fs::symlink_metadata(&samples) {
        Ok(m) if m.is_dir() => Ok(samples),
        Ok(_) => Err(DatasetError::NotADataset {
            path: dir.to_path_buf(),
            why: super::NotADataset::SamplesNotAFolder,
        }),
        Err(e) => Err(io(&samples)(e)),
    }
}

/// Whether `name` (a sample's image `state` or `camera`, read from its own annotations)
/// can be part of a file name inside the sample's folder: letters, digits, `_` and `-`
/// only, so that no path (`/etc/passwd`, `../x`) reaches outside it.
pub(super) fn is_plain_name(name: &str) -> bool {
    !name.is_empty()
        && name.len() <= 64
        && name
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || b == b'_' || b == b'-')
}

pub(super) fn verify_all(samples_dir: &Path, wanted: &[usize]) -> Vec<(usize, Found)> {
    use rayon::prelude::*;
    wanted
        .par_iter()
        .map(|&k| (k, verify_sample(&samples_dir.join(sample_name(k)))))
        .collect()
}

pub(super) fn read_arguments(dir: &Path) -> Result<Option<ArgumentsFile>, DatasetError> {
    let path = dir.join("arguments.json");
    let text = match read_own_file(&path, DATASET_METADATA) {
        Ok(t) => t,
        Err(e) if e.is_not_found() => return Ok(None),
        Err(e) => return Err(e.into()),
    };
    serde_json::from_slice(&text)
        .map(Some)
        .map_err(|e| DatasetError::Parse {
            path,
            message: e.to_string(),
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn folder_with(files: &[(&str, &[u8])]) -> (tempfile::TempDir, std::path::PathBuf) {
        let tmp = tempfile::tempdir().unwrap();
        let mut f = SampleFolder::new(tmp.path(), 3).unwrap();
        for (name, bytes) in files {
            f.put(name, bytes).unwrap();
        }
        let dir = tmp.path().join("000003");
        f.commit(&dir).unwrap();
        (tmp, dir)
    }

    #[test]
    fn a_committed_sample_verifies_and_any_change_is_found() {
        let (_tmp, dir) = folder_with(&[("a.png", b"aaa"), ("b.json", b"{}")]);
        assert!(matches!(verify_sample(&dir), Found::Complete(c) if c.len() == 2));
        std::fs::write(dir.join("a.png"), b"aab").unwrap();
        assert!(
            matches!(verify_sample(&dir), Found::Corrupt(ref w) if w.contains("a.png")),
            "{:?}",
            verify_sample(&dir)
        );
        std::fs::write(dir.join("a.png"), b"aaa").unwrap();
        std::fs::remove_file(dir.join("b.json")).unwrap();
        assert!(
            matches!(verify_sample(&dir), Found::Corrupt(ref w) if w.contains("1 of its 2 files missing"))
        );
        std::fs::write(dir.join("b.json"), b"{}").unwrap();
        std::fs::write(dir.join("extra"), b"").unwrap();
        assert!(matches!(verify_sample(&dir), Found::Corrupt(_)));
        std::fs::remove_file(dir.join(SAMPLE_RECORD)).unwrap();
        assert!(matches!(verify_sample(&dir), Found::Corrupt(ref w) if w.contains(SAMPLE_RECORD)));
    }

    #[test]
    fn the_record_is_in_sha256sum_format() {
        let (_tmp, dir) = folder_with(&[("a.png", b"abc")]);
        let record = std::fs::read_to_string(dir.join(SAMPLE_RECORD)).unwrap();
        assert_eq!(
            record,
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad  a.png\n"
        );
    }
}
