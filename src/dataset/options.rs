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
    pub(crate) const DEFAULT: States = States {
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
    pub(crate) fn select(&self, n_snapshots: usize) -> Vec<(usize, String)> {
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
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RleFormat {
    /// `counts` as a list of numbers (what `pycocotools.mask.frPyObjects` takes).
    #[default]
    Uncompressed,
    /// `counts` as COCO's compressed string (what `pycocotools.mask.decode` and
    /// Detectron2's `bitmask` mask format take).
    Compressed,
}

/// How the samples look.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum AppearanceMode {
    /// Lambert shading under one white light, and images as the renderer draws them
    /// (light direction, intensity, table, background, brick hues and cameras still drawn
    /// per sample).
    #[default]
    Plain,
    /// Also plastic highlights, coloured key, ambient and fill lights, and each camera's
    /// response (exposure, white balance, noise, blur) and JPEG re-encoding, drawn per
    /// sample (the ranges are listed in each dataset's card, `README.md`).
    Randomised,
}

impl AppearanceMode {
    /// Whether this is the plain look (for serde's `skip_serializing_if`: a plain dataset's
    /// `arguments.json` stays as it was before appearances existed).
    pub(crate) fn is_plain(&self) -> bool {
        *self == AppearanceMode::Plain
    }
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
pub(crate) const SPLIT_NAMES: [&str; 3] = ["train", "val", "test"];

impl Split {
    /// The split of each of the first `n` samples: sample `k` goes to the split furthest
    /// below its share of the first `k + 1` samples (the first in train, val, test order on
    /// a tie). So every split holds its share of any number of samples rounded down or up
    /// (exactly, when the share is a whole number: 0.8,0.1,0.1 of 120 is 96/12/12), a
    /// sample's split depends on its index alone (the same whatever the sharding, and kept
    /// when a dataset is extended), and the splits interleave along the indices (the scenes
    /// are drawn independently, so no split is a block of one kind).
    pub(crate) fn assign(&self, n: usize) -> Vec<usize> {
        let shares = [self.train, self.val, self.test];
        let mut counts = [0usize; 3];
        (0..n)
            .map(|k| {
                let deficit = |i: usize| (k + 1) as f64 * shares[i] - counts[i] as f64;
                let mut best = 0;
                for i in 1..3 {
                    if deficit(i) > deficit(best) + 1e-9 {
                        best = i;
                    }
                }
                counts[best] += 1;
                best
            })
            .collect()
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
    fn splits_parse_and_give_every_split_its_share_rounded() {
        let split: Split = "0.8,0.1,0.1".parse().unwrap();
        assert!("0.8,0.1".parse::<Split>().is_err());
        assert!("0.8,0.3,0.1".parse::<Split>().is_err());
        assert!("0.8,-0.1,0.3".parse::<Split>().is_err());
        let count = |a: &[usize]| {
            a.iter().fold([0usize; 3], |mut c, &s| {
                c[s] += 1;
                c
            })
        };
        assert_eq!(count(&split.assign(120)), [96, 12, 12]);
        assert_eq!(count(&split.assign(10)), [8, 1, 1]);
        // A prefix keeps its splits: extending a dataset moves no sample.
        assert_eq!(split.assign(1000)[..120], split.assign(120)[..]);
        for shares in [
            "0.7,0.2,0.1",
            "0.5,0.25,0.25",
            "0.333,0.333,0.334",
            "0.9,0.05,0.05",
            "1,0,0",
            "0.15,0.6,0.25",
        ] {
            let split: Split = shares.parse().unwrap();
            let all = split.assign(2000);
            let s = [split.train, split.val, split.test];
            for n in 1..=all.len() {
                let c = count(&all[..n]);
                for i in 0..3 {
                    let q = n as f64 * s[i];
                    assert!(
                        c[i] as f64 >= q.floor() - 1e-9 && c[i] as f64 <= q.ceil() + 1e-9,
                        "{shares} of {n}: {c:?}"
                    );
                }
            }
        }
    }
}
