//! `isolate dataset export DIR --format webdataset --out DIR2`: the dataset as WebDataset
//! tar shards, for streaming it at scale.
//!
//! One record per image (a state seen by a camera), keyed `NNNNNN-<state>-<camera>` (no
//! dots: WebDataset groups a record's files by the name before the first dot), holding
//! `.png` (colour), `.ids.png` (instance IDs), `.depth.png` (millimetres) and `.json` (the
//! image's COCO record with its annotations under `annotations`). Records follow sample,
//! state and camera order; a shard holds `shard_size` records, and with a split each split
//! has its own shards. Every sample is checked against its checksums first; headers carry
//! no time or owner, so the same dataset exports to the same bytes.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use super::sample_folder::{
    is_plain_name, read_arguments, sample_name, samples_folder, verify_sample, Found,
};
use super::{io, ArgumentError, DatasetError, NotADataset, SPLIT_NAMES};
use crate::fsutil::read::{read_own_file, read_own_text, DATASET_METADATA, SAMPLE_FILE};
use crate::fsutil::{AtomicFile, OutputDir, Policy, SourceLock};

/// The `format` of the export's `index.json`.
pub(crate) const EXPORT_FORMAT: &str = "isolate-webdataset/1";

/// How an export is written.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ExportOptions {
    /// Records (images) per shard, at least 1.
    pub shard_size: usize,
    /// Annotations of instances with fewer visible pixels (`area`) are left out; 0 keeps all.
    pub min_visible_px: u64,
}

/// What an export wrote.
#[derive(Clone, Debug, serde::Serialize)]
pub struct ExportSummary {
    /// Records (images) written.
    pub records: usize,
    /// Shard files, relative to the output folder.
    pub shards: Vec<String>,
    /// Annotations left out under `min_visible_px`.
    pub left_out: usize,
}

struct ShardWriter<'a> {
    dir: &'a OutputDir,
    prefix: String,
    shard_size: usize,
    current: Option<(PathBuf, tar::Builder<AtomicFile>, usize)>,
    written: Vec<(String, usize)>,
}

impl ShardWriter<'_> {
    fn append(&mut self, key: &str, files: &[(&str, &[u8])]) -> Result<(), DatasetError> {
        if self.current.is_none() {
            let rel = PathBuf::from(format!("{}{:06}.tar", self.prefix, self.written.len()));
            let (_, file) = self.dir.create(&rel)?;
            self.current = Some((rel, tar::Builder::new(file), 0));
        }
        let Some((rel, builder, n)) = self.current.as_mut() else {
            return Ok(());
        };
        let path = self.dir.path().join(&*rel);
        for (ext, bytes) in files {
            let mut header = tar::Header::new_ustar();
            header.set_size(bytes.len() as u64);
            header.set_mode(0o644);
            header.set_mtime(0);
            header.set_uid(0);
            header.set_gid(0);
            header.set_entry_type(tar::EntryType::Regular);
            builder
                .append_data(&mut header, format!("{key}.{ext}"), *bytes)
                .map_err(io(&path))?;
        }
        *n += 1;
        if *n >= self.shard_size {
            self.close()?;
        }
        Ok(())
    }

    fn close(&mut self) -> Result<(), DatasetError> {
        if let Some((rel, builder, n)) = self.current.take() {
            let path = self.dir.path().join(&rel);
            let file = builder.into_inner().map_err(io(&path))?;
            file.commit().map_err(io(&path))?;
            self.written.push((rel.to_string_lossy().into_owned(), n));
        }
        Ok(())
    }
}

/// A finished dataset opened for export: every sample checked, the source locked until
/// the export is written, the samples by split.
pub(super) struct Source {
    _lock: SourceLock,
    pub args: super::ArgumentsFile,
    pub(crate) samples_dir: PathBuf,
    /// `(split name, sample indices)`: one group, `None`, without a split.
    pub groups: Vec<(Option<&'static str>, Vec<usize>)>,
    pub(crate) sample_count: usize,
}

impl Source {
    /// Opens the finished dataset in `from` (not overlapping `out`) and checks every sample
    /// against its checksums before anything is written.
    pub(crate) fn open(from: &Path, out: &Path) -> Result<Source, DatasetError> {
        crate::fsutil::refuse_overlap(from, out, "the dataset being exported")?;
        if !from.is_dir() {
            return Err(DatasetError::NotADataset {
                path: from.to_path_buf(),
                why: NotADataset::NotAFolder,
            });
        }
        // Held until the export is written: a process extending the dataset meanwhile is
        // refused, and one extending it now refuses the export, naming its pid.
        let lock = SourceLock::acquire(from)?;
        let args = read_arguments(from)?.ok_or_else(|| DatasetError::NotADataset {
            path: from.to_path_buf(),
            why: NotADataset::NoArguments,
        })?;
        if !from.join("manifest.json").exists() {
            return Err(DatasetError::NotADataset {
                path: from.to_path_buf(),
                why: NotADataset::Unfinished,
            });
        }
        let a = &args.arguments;
        let mine: Vec<usize> = (0..a.scenes)
            .filter(|k| args.shard.is_none_or(|s| s.contains(*k)))
            .collect();
        let samples_dir = samples_folder(from)?;
        for &k in &mine {
            let dir = samples_dir.join(sample_name(k));
            match verify_sample(&dir) {
                Found::Complete(_) => {}
                Found::Missing => return Err(DatasetError::SampleMissing { path: dir }),
                Found::Corrupt(why) => return Err(DatasetError::SampleCorrupt { path: dir, why }),
            }
        }
        let sample_count = mine.len();
        let groups = match a.split {
            None => vec![(None, mine)],
            Some(split) => {
                let assigned = split.assign(a.scenes);
                SPLIT_NAMES
                    .iter()
                    .enumerate()
                    .map(|(i, name)| {
                        let ks = mine
                            .iter()
                            .copied()
                            .filter(|&k| assigned.get(k) == Some(&i))
                            .collect();
                        (Some(*name), ks)
                    })
                    .collect()
            }
        };
        Ok(Source {
            _lock: lock,
            args,
            samples_dir,
            groups,
            sample_count,
        })
    }
}

/// The export's folder `out`, claiming `names` in it (`force`: replacing an earlier export).
pub(super) fn open_export<S: AsRef<str>>(
    out: &Path,
    force: bool,
    names: &[S],
) -> Result<OutputDir, DatasetError> {
    let policy = if force {
        Policy::Replace
    } else {
        Policy::Refuse
    };
    Ok(OutputDir::open_for(
        out,
        "dataset export",
        policy,
        force,
        names,
    )?)
}

/// Exports the dataset in `from` as WebDataset shards of `shard_size` records into `out`.
pub fn export_webdataset(
    from: &Path,
    out: &Path,
    options: &ExportOptions,
    force: bool,
) -> Result<ExportSummary, DatasetError> {
    let shard_size = options.shard_size;
    if shard_size == 0 {
        return Err(ArgumentError::ShardSize.into());
    }
    let source = Source::open(from, out)?;
    let (a, samples_dir, sample_count) = (
        &source.args.arguments,
        &source.samples_dir,
        source.sample_count,
    );
    let groups = source.groups.clone();
    // The shards' own names are claimed as they are written.
    let names: &[&str] = match a.split {
        None => &["index.json"],
        Some(_) => &["train", "val", "test", "index.json"],
    };
    let dir = open_export(out, force, names)?;
    let mut shards = Vec::new();
    let mut index = BTreeMap::new();
    let mut records = 0;
    let mut left_out = 0;
    for (split, ks) in groups {
        let prefix = match split {
            None => "shard-".to_string(),
            Some(s) => {
                dir.create_dir(Path::new(s))?;
                format!("{s}/shard-")
            }
        };
        let mut w = ShardWriter {
            dir: &dir,
            prefix,
            shard_size,
            current: None,
            written: Vec::new(),
        };
        for k in ks {
            let (n, dropped) = export_sample(
                &samples_dir.join(sample_name(k)),
                k,
                options.min_visible_px,
                &mut w,
            )?;
            records += n;
            left_out += dropped;
        }
        w.close()?;
        index.insert(
            split.unwrap_or("all").to_string(),
            w.written
                .iter()
                .map(|(f, n)| serde_json::json!({"file": f, "records": n}))
                .collect::<Vec<_>>(),
        );
        shards.extend(w.written.into_iter().map(|(f, _)| f));
    }
    let index = serde_json::json!({
        "format": EXPORT_FORMAT,
        "dataset": super::FORMAT,
        "seed": a.seed,
        // A shard of a sharded run holds only its own samples (those with index % count ==
        // index); null for a whole dataset.
        "dataset_shard": source.args.shard,
        "samples": sample_count,
        "shard_size": shard_size,
        "records": records,
        "min_visible_px": options.min_visible_px,
        "annotations_left_out": left_out,
        "record_files": ["png", "ids.png", "depth.png", "json"],
        "shards": index,
    });
    dir.write(
        Path::new("index.json"),
        &crate::fsutil::json::pretty("the export's index.json", &index)?,
    )?;
    Ok(ExportSummary {
        records,
        shards,
        left_out,
    })
}

/// A sample fragment's annotations by image id, leaving out those of instances with fewer
/// visible pixels (`area`) than `min_visible_px` (0: none), and how many were left out.
/// Only visible instances have an `area`; an amodal-only annotation is kept.
pub(super) fn annotations_by_image(
    frag: &serde_json::Value,
    min_visible_px: u64,
) -> (BTreeMap<u64, Vec<&serde_json::Value>>, usize) {
    let mut by_image: BTreeMap<u64, Vec<&serde_json::Value>> = BTreeMap::new();
    let mut left_out = 0;
    for ann in frag["annotations"].as_array().into_iter().flatten() {
        if ann["area"]
            .as_f64()
            .is_some_and(|a| a < min_visible_px as f64)
        {
            left_out += 1;
            continue;
        }
        if let Some(id) = ann["image_id"].as_u64() {
            by_image.entry(id).or_default().push(ann);
        }
    }
    (by_image, left_out)
}

/// Appends the records of one sample; returns how many, and how many annotations were
/// left out under `min_visible_px`.
fn export_sample(
    sample_dir: &Path,
    k: usize,
    min_visible_px: u64,
    w: &mut ShardWriter<'_>,
) -> Result<(usize, usize), DatasetError> {
    let frag_path = sample_dir.join("annotations.json");
    let text = read_own_text(&frag_path, DATASET_METADATA)?;
    let frag: serde_json::Value = serde_json::from_str(&text).map_err(|e| DatasetError::Parse {
        path: frag_path.clone(),
        message: e.to_string(),
    })?;
    let empty = Vec::new();
    let (mut by_image, left_out) = annotations_by_image(&frag, min_visible_px);
    let mut n = 0;
    for image in frag["images"].as_array().unwrap_or(&empty) {
        let (Some(state), Some(camera), Some(id)) = (
            image["state"].as_str(),
            image["camera"].as_str(),
            image["id"].as_u64(),
        ) else {
            return Err(DatasetError::Parse {
                path: frag_path.clone(),
                message: "an image without state, camera or id".into(),
            });
        };
        if !is_plain_name(state) || !is_plain_name(camera) {
            return Err(DatasetError::Parse {
                path: frag_path.clone(),
                message: format!(
                    "image {id}: state {state:?} and camera {camera:?} must be plain names (letters, digits, _ and -): a sample's files are read only from its own folder"
                ),
            });
        }
        let read = |suffix: &str| -> Result<Vec<u8>, DatasetError> {
            let p = sample_dir.join(format!("{state}-{camera}{suffix}"));
            Ok(read_own_file(&p, SAMPLE_FILE)?)
        };
        let colour = read(".png")?;
        let ids = read("-ids.png")?;
        let depth = read("-depth.png")?;
        let mut record = image.clone();
        if let Some(o) = record.as_object_mut() {
            o.insert(
                "annotations".into(),
                serde_json::Value::Array(
                    by_image
                        .remove(&id)
                        .unwrap_or_default()
                        .into_iter()
                        .cloned()
                        .collect(),
                ),
            );
        }
        let json = crate::fsutil::json::compact("a WebDataset record's json", &record)?;
        let key = format!("{}-{state}-{camera}", sample_name(k));
        w.append(
            &key,
            &[
                ("png", &colour),
                ("ids.png", &ids),
                ("depth.png", &depth),
                ("json", &json),
            ],
        )?;
        n += 1;
    }
    Ok((n, left_out))
}
