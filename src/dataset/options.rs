//! The choices a dataset is made with beyond its size and seed: which states of an episode
//! are written, how masks are encoded, and how samples are split.

use std::fmt;
use std::str::FromStr;

/// Which states of each episode are written.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(into = "String", try_from = "String")]
pub struct States {
    /// The settled scene before the first push.
    pub initial: bool,
    /// Every later state before a push (the scene as the planner saw it each time).
    pub pushes: bool,
    /// The scene after the last push (often the object of interest alone).
    pub last: bool,
}

impl States {
    /// The default: the initial state and every state before a push. The final state,
    /// usually one green brick on an empty table, is left out unless asked for.
    pub const DEFAULT: States = States {
        initial: true,
        pushes: true,
        last: false,
    };
    /// Every state, the final one included (`--every-step`).
    pub const ALL: States = States {
        initial: true,
        pushes: true,
        last: true,
    };

    /// The states of an episode with `n_snapshots` snapshots (one before each push and one
    /// at the end) to write, as (snapshot index, name): `initial`, `step-NN` (after NN
    /// pushes, before the next), `final`. A snapshot is written once, under its first name.
    pub fn select(&self, n_snapshots: usize) -> Vec<(usize, String)> {
        let last = n_snapshots.saturating_sub(1);
        let mut out = Vec::new();
        for i in 0..n_snapshots {
            let (wanted, name) = if i == 0 {
                (
                    self.initial || (self.pushes && last > 0) || (self.last && last == 0),
                    "initial".to_string(),
                )
            } else if i == last {
                (self.last, "final".to_string())
            } else {
                (self.pushes, format!("step-{i:02}"))
            };
            if wanted {
                out.push((i, name));
            }
        }
        out
    }
}

impl Default for States {
    fn default() -> Self {
        States::DEFAULT
    }
}

impl fmt::Display for States {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let names: Vec<&str> = [
            (self.initial, "initial"),
            (self.pushes, "pushes"),
            (self.last, "final"),
        ]
        .iter()
        .filter(|(on, _)| *on)
        .map(|(_, n)| *n)
        .collect();
        write!(f, "{}", names.join(","))
    }
}

impl FromStr for States {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let mut states = States {
            initial: false,
            pushes: false,
            last: false,
        };
        for part in s.split(',') {
            match part.trim() {
                "initial" => states.initial = true,
                "pushes" => states.pushes = true,
                "final" => states.last = true,
                other => {
                    return Err(format!(
                        "--states {s:?}: {other:?} is not a state; use a comma-separated list of initial, pushes, final"
                    ))
                }
            }
        }
        Ok(states)
    }
}

impl From<States> for String {
    fn from(s: States) -> String {
        s.to_string()
    }
}

impl TryFrom<String> for States {
    type Error = String;
    fn try_from(s: String) -> Result<Self, Self::Error> {
        s.parse()
    }
}

/// How a mask's run-length encoding is written.
#[derive(
    Clone,
    Copy,
    Debug,
    Default,
    PartialEq,
    Eq,
    clap::ValueEnum,
    serde::Serialize,
    serde::Deserialize,
)]
#[serde(rename_all = "lowercase")]
pub enum RleFormat {
    /// `counts` as a list of numbers (what `pycocotools.mask.frPyObjects` takes).
    #[default]
    Uncompressed,
    /// `counts` as COCO's compressed string (what `pycocotools.mask.decode` and
    /// Detectron2's `bitmask` mask format take).
    Compressed,
}

/// Fractions of the samples in the train, validation and test splits.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Split {
    /// Share in `train`, 0-1.
    pub train: f64,
    /// Share in `val`.
    pub val: f64,
    /// Share in `test`.
    pub test: f64,
}

/// The names of the splits, in order.
pub const SPLIT_NAMES: [&str; 3] = ["train", "val", "test"];

impl Split {
    /// The split of sample `index` of a dataset with `seed`: drawn from the two alone, so it
    /// is the same whatever the number of samples, the sharding or the order of work.
    pub fn of(&self, seed: u64, index: usize) -> usize {
        // SplitMix64 of the seed and the index: a uniform draw in [0, 1).
        let mut z = seed
            .wrapping_add(0x5851_F42D_4C95_7F2D)
            .wrapping_add((index as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15));
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        let u = (z >> 11) as f64 / (1u64 << 53) as f64;
        if u < self.train {
            0
        } else if u < self.train + self.val {
            1
        } else {
            2
        }
    }
}

impl FromStr for Split {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let parts: Vec<&str> = s.split(',').map(str::trim).collect();
        let bad =
            |why: &str| format!("--split {s:?}: {why}; give three shares such as 0.8,0.1,0.1");
        if parts.len() != 3 {
            return Err(bad("not three numbers"));
        }
        let mut v = [0.0; 3];
        for (slot, p) in v.iter_mut().zip(&parts) {
            *slot = p
                .parse::<f64>()
                .map_err(|_| bad(&format!("{p:?} is not a number")))?;
            if !(slot.is_finite() && *slot >= 0.0) {
                return Err(bad(&format!("{p} is not a share between 0 and 1")));
            }
        }
        let sum: f64 = v.iter().sum();
        if (sum - 1.0).abs() > 1e-6 {
            return Err(bad(&format!("the shares add up to {sum}, not 1")));
        }
        Ok(Split {
            train: v[0],
            val: v[1],
            test: v[2],
        })
    }
}

/// COCO's compressed RLE string of uncompressed counts (as pycocotools' `rleToString`):
/// each count, less the count two before it from the third on, in 5-bit groups, low first,
/// each group + 48 with bit 0x20 set while more follow.
pub fn rle_string(counts: &[u32]) -> String {
    let mut s = String::new();
    for (i, &c) in counts.iter().enumerate() {
        let mut x = i64::from(c);
        if i > 2 {
            x -= i64::from(counts[i - 2]);
        }
        loop {
            let mut group = (x & 0x1f) as u8;
            x >>= 5;
            let more = if group & 0x10 != 0 { x != -1 } else { x != 0 };
            if more {
                group |= 0x20;
            }
            s.push(char::from(group + 48));
            if !more {
                break;
            }
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn states_parse_print_and_select() {
        let s: States = "initial,final".parse().unwrap();
        assert_eq!(s.to_string(), "initial,final");
        assert!("initial,bogus".parse::<States>().is_err());
        // Three pushes: four snapshots.
        let names =
            |s: States| -> Vec<String> { s.select(4).into_iter().map(|(_, n)| n).collect() };
        assert_eq!(names(States::DEFAULT), ["initial", "step-01", "step-02"]);
        assert_eq!(
            names(States::ALL),
            ["initial", "step-01", "step-02", "final"]
        );
        assert_eq!(names(s), ["initial", "final"]);
        // No push: the one snapshot is written once.
        assert_eq!(States::ALL.select(1), [(0, "initial".to_string())]);
        assert_eq!(States::DEFAULT.select(1), [(0, "initial".to_string())]);
    }

    #[test]
    fn splits_parse_and_assign_by_seed_and_index_alone() {
        let split: Split = "0.8,0.1,0.1".parse().unwrap();
        assert!("0.8,0.1".parse::<Split>().is_err());
        assert!("0.8,0.3,0.1".parse::<Split>().is_err());
        assert!("0.8,-0.1,0.3".parse::<Split>().is_err());
        let counts = (0..10_000).fold([0usize; 3], |mut c, k| {
            c[split.of(7, k)] += 1;
            c
        });
        assert!((7700..8300).contains(&counts[0]), "{counts:?}");
        assert!((800..1200).contains(&counts[1]) && (800..1200).contains(&counts[2]));
        assert_eq!(split.of(7, 123), split.of(7, 123));
        let other: usize = (0..100)
            .filter(|&k| split.of(7, k) != split.of(8, k))
            .count();
        assert!(other > 10, "the seed changes the split");
    }

    #[test]
    fn compressed_rle_matches_pycocotools() {
        // Strings from pycocotools 2 (`mask.frPyObjects` / `mask.encode`) for these counts.
        assert_eq!(rle_string(&[1, 2, 3, 10]), "1238");
        assert_eq!(rle_string(&[0, 16]), "0`0");
        assert_eq!(rle_string(&[100]), "T3");
        assert_eq!(rle_string(&[0, 1000, 3, 70000]), "0Xo03X\\S2");
        let counts = [
            2, 2, 1, 2, 1, 1, 1, 2, 1, 1, 1, 1, 2, 1, 4, 1, 2, 10, 1, 4, 1, 1, 6, 2, 1, 2, 1, 1, 1,
            1, 1, 2, 1, 1,
        ];
        assert_eq!(rle_string(&counts), "22100O010O001020N9OJ0M51K00O00010O");
    }
}
