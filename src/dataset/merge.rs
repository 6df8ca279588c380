//! Merging shard folders into one dataset equal to an unsharded run, every sample verified
//! first and copied with its checksums checked again.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use super::finish::finish;
use super::sample_folder::{
    read_arguments, sample_name, sha256_hex, verify_all, verify_sample, Checksums, Found,
    SampleFolder, DATASET_FILES,
};
use super::{io, ArgumentsFile, DatasetArgs, DatasetError, FORMAT};
use crate::fsutil::read::{read_own_file, read_own_text, DATASET_METADATA, SAMPLE_FILE};
use crate::fsutil::{OutputDir, Policy};

/// Why shard folders cannot be merged, each naming the folder or file at fault.
#[derive(Debug, thiserror::Error)]
pub enum MergeError {
    /// No folder was given.
    #[error("no shard folders given")]
    NoShards,
    /// A path given is not a folder.
    #[error("{} is not a folder", path.display())]
    NotAFolder {
        /// The path.
        path: PathBuf,
    },
    /// A folder holds no dataset.
    #[error("{} holds no arguments.json", path.display())]
    NoArguments {
        /// The folder.
        path: PathBuf,
    },
    /// A shard is not finished.
    #[error("{} is not finished (no manifest.json)", path.display())]
    NotFinished {
        /// The folder.
        path: PathBuf,
    },
    /// A shard's `arguments.json` names another dataset format.
    #[error("{}: format {found:?}, and this isolate merges {FORMAT:?} (shards must be made by the same version as the merge)", path.display())]
    OtherFormat {
        /// The file.
        path: PathBuf,
        /// The format it names.
        found: String,
    },
    /// A shard's `manifest.json` was written by another format or version of isolate.
    #[error("{}: format {format} and version {version}, and this is isolate {} merging \"{FORMAT}\": make every shard with the same version (or resume it with this one)", path.display(), env!("CARGO_PKG_VERSION"))]
    OtherVersion {
        /// The file.
        path: PathBuf,
        /// Its format, as written (at most 60 characters).
        format: String,
        /// Its version, as written (at most 60 characters).
        version: String,
    },
    /// A shard was made with other arguments than the first.
    #[error("{} was made with other arguments", path.display())]
    OtherArguments {
        /// The folder.
        path: PathBuf,
    },
    /// Two shards hold the same sample.
    #[error("sample {sample} is in {} and {}", first.display(), second.display())]
    DuplicateSample {
        /// The sample.
        sample: usize,
        /// Where it was found first (its folder).
        first: PathBuf,
        /// The second shard folder holding it.
        second: PathBuf,
    },
    /// Samples no shard holds.
    #[error("samples {samples:?} are in no shard")]
    MissingSamples {
        /// Their indices.
        samples: Vec<usize>,
    },
    /// A shard's sample fails its checksums.
    #[error("{} fails its checksums ({why}); run that shard again (it writes the sample again)", path.display())]
    Corrupt {
        /// The sample's folder.
        path: PathBuf,
        /// What fails.
        why: String,
    },
    /// A file changed between its check and its copy.
    #[error("{} changed while it was copied", path.display())]
    Changed {
        /// The file.
        path: PathBuf,
    },
}

/// What a merge did.
#[derive(Clone, Debug)]
pub struct MergeSummary {
    /// Samples in the merged dataset.
    pub samples: usize,
    /// Whether `out` already held this merge, complete and verified (nothing was written).
    pub already_merged: bool,
}

/// The samples of a finished dataset folder (`manifest.json` present), by index.
fn manifest_samples(dir: &Path) -> Result<Option<(ArgumentsFile, Vec<usize>)>, DatasetError> {
    let Some(arguments) = read_arguments(dir)? else {
        return Ok(None);
    };
    let path = dir.join("manifest.json");
    let text = match read_own_text(&path, DATASET_METADATA) {
        Ok(t) => t,
        Err(e) if e.is_not_found() => return Ok(None),
        Err(e) => return Err(e.into()),
    };
    let manifest: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| DatasetError::Parse {
            path: path.clone(),
            message: e.to_string(),
        })?;
    let indices = manifest["samples"]
        .as_array()
        .map(|a| {
            a.iter()
                .filter_map(|s| s["index"].as_u64().map(|k| k as usize))
                .collect()
        })
        .unwrap_or_default();
    Ok(Some((arguments, indices)))
}

/// Refuses a shard whose `manifest.json` is missing (not finished) or was written by another
/// format or version of this program.
fn check_manifest_version(d: &Path) -> Result<(), DatasetError> {
    let path = d.join("manifest.json");
    let text = match read_own_file(&path, DATASET_METADATA) {
        Ok(t) => t,
        Err(e) if e.is_not_found() => {
            return Err(MergeError::NotFinished {
                path: d.to_path_buf(),
            }
            .into())
        }
        Err(e) => return Err(e.into()),
    };
    #[derive(serde::Deserialize)]
    struct Head {
        format: Option<serde_json::Value>,
        version: Option<serde_json::Value>,
    }
    let head: Head = serde_json::from_slice(&text).map_err(|e| DatasetError::Parse {
        path: path.clone(),
        message: e.to_string(),
    })?;
    let ours = env!("CARGO_PKG_VERSION");
    let (format, version) = (
        head.format.as_ref().and_then(|f| f.as_str()),
        head.version.as_ref().and_then(|v| v.as_str()),
    );
    if format != Some(FORMAT) || version != Some(ours) {
        let show = |v: &Option<serde_json::Value>| {
            v.as_ref().map_or("missing".to_string(), |v| {
                v.to_string().chars().take(60).collect()
            })
        };
        return Err(MergeError::OtherVersion {
            path,
            format: show(&head.format),
            version: show(&head.version),
        }
        .into());
    }
    Ok(())
}

/// Every shard sample verified (in parallel), with its checksums; the first corrupt or
/// missing one refused, naming it.
fn verified_sources(
    seen: &BTreeMap<usize, PathBuf>,
) -> Result<Vec<(usize, PathBuf, Checksums)>, DatasetError> {
    use rayon::prelude::*;
    let found: Vec<(usize, PathBuf, Found)> = seen
        .par_iter()
        .map(|(k, p)| (*k, p.clone(), verify_sample(p)))
        .collect();
    let mut sources = Vec::new();
    for (k, from, f) in found {
        let why = match f {
            Found::Complete(files) => {
                sources.push((k, from, files));
                continue;
            }
            Found::Missing => "missing".to_string(),
            Found::Corrupt(why) => why,
        };
        return Err(MergeError::Corrupt { path: from, why }.into());
    }
    Ok(sources)
}

/// Merges shard outputs into one dataset equal to an unsharded run. Run again on its own
/// complete output, it verifies it and writes nothing.
pub fn merge(dirs: &[PathBuf], out: &Path, force: bool) -> Result<MergeSummary, DatasetError> {
    let mut base: Option<DatasetArgs> = None;
    let mut extended_from: Option<Vec<usize>> = None;
    let mut seen: BTreeMap<usize, PathBuf> = BTreeMap::new();
    let mut holds = Vec::new();
    for d in dirs {
        crate::fsutil::refuse_overlap(d, out, "a shard being merged")?;
        if !d.is_dir() {
            return Err(MergeError::NotAFolder { path: d.clone() }.into());
        }
        // Held until the merge is written: no shard changes while it is read.
        holds.push(crate::fsutil::SourceLock::acquire(d)?);
        let found = read_arguments(d)?
            .ok_or_else(|| DatasetError::from(MergeError::NoArguments { path: d.clone() }))?;
        if found.format != FORMAT {
            return Err(MergeError::OtherFormat {
                path: d.join("arguments.json"),
                found: found.format,
            }
            .into());
        }
        check_manifest_version(d)?;
        // The history of the first shard (shards extended alike share it).
        extended_from.get_or_insert_with(|| found.extended_from.clone());
        match &base {
            None => base = Some(found.arguments.clone()),
            Some(b) if *b != found.arguments => {
                return Err(MergeError::OtherArguments { path: d.clone() }.into())
            }
            _ => {}
        }
        let samples = super::sample_folder::samples_folder(d)?;
        for entry in std::fs::read_dir(&samples).map_err(io(&samples))? {
            let entry = entry.map_err(io(&samples))?;
            let name = entry.file_name().to_string_lossy().into_owned();
            if let Ok(k) = name.parse::<usize>() {
                if let Some(prev) = seen.insert(k, entry.path()) {
                    return Err(MergeError::DuplicateSample {
                        sample: k,
                        first: prev,
                        second: d.clone(),
                    }
                    .into());
                }
            }
        }
    }
    let args = base.ok_or(MergeError::NoShards)?;
    let missing: Vec<usize> = (0..args.scenes).filter(|k| !seen.contains_key(k)).collect();
    if !missing.is_empty() {
        return Err(MergeError::MissingSamples { samples: missing }.into());
    }
    // Every shard sample is checked before anything is written.
    let sources = verified_sources(&seen)?;
    let wanted = ArgumentsFile {
        format: FORMAT.into(),
        arguments: args.clone(),
        shard: None,
        extended_from: extended_from.unwrap_or_default(),
    };
    let all: Vec<usize> = seen.keys().copied().collect();
    let dir = OutputDir::open_for(out, "dataset merge", Policy::Resume, force, &DATASET_FILES)?;
    if dir.holds("manifest.json") && !force {
        if let Some((found, indices)) = manifest_samples(out)? {
            let samples_dir = out.join("samples");
            let intact = found == wanted
                && indices == all
                && verify_all(&samples_dir, &all)
                    .iter()
                    .all(|(_, f)| matches!(f, Found::Complete(_)));
            if intact {
                return Ok(MergeSummary {
                    samples: all.len(),
                    already_merged: true,
                });
            }
        }
    }
    dir.remove_own()?;
    let samples_dir = dir.create_dir(Path::new("samples"))?;
    dir.write(
        Path::new("arguments.json"),
        &crate::fsutil::json::pretty("arguments.json", &wanted)?,
    )?;
    let mut checksums = BTreeMap::new();
    for (k, from, files) in &sources {
        let mut folder = SampleFolder::new(&samples_dir, *k)?;
        for (name, hex) in files {
            let p = from.join(name);
            let bytes = read_own_file(&p, SAMPLE_FILE)?;
            if sha256_hex(&bytes) != *hex {
                return Err(MergeError::Changed { path: p }.into());
            }
            folder.put(name, &bytes)?;
        }
        checksums.insert(*k, folder.commit(&samples_dir.join(sample_name(*k)))?);
    }
    finish(&dir, &wanted, &checksums)?;
    Ok(MergeSummary {
        samples: all.len(),
        already_merged: false,
    })
}
