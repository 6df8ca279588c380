//! The settings of an environment, written once: `EnvSettings` is what both engines
//! (`Env`, `VecEnv`) are made from and what both gymnasium wrappers (`PushIsolateEnv`,
//! `VectorEnv`) keep, so a setting, its default and its check live here alone.

use isolate::episode::{EnvConfig, LostPolicy, RewardWeights};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::context::{adapter_choice, parse_scene};

/// The reward weights by name, as `reward={...}` gives them.
const REWARD_KEYS: [&str; 4] = [
    "per_noise_removed",
    "interest_moved",
    "interest_lost",
    "per_robot_second",
];

/// How an environment is made; every argument is a keyword, checked when it is made.
#[pyclass(name = "EnvSettings", module = "isolate._isolate", frozen)]
#[derive(Clone, Debug)]
pub(crate) struct EnvSettings {
    /// Side of the square views, pixels (32 to 1024).
    #[pyo3(get)]
    pub(crate) size: u32,
    /// Observe the three evaluation views too.
    #[pyo3(get)]
    pub(crate) eval_views: bool,
    /// Rows of the observation's region table.
    #[pyo3(get)]
    pub(crate) max_regions: usize,
    /// The scene every reset uses (JSON text), or None to draw one from the seed.
    #[pyo3(get)]
    pub(crate) scene: Option<String>,
    /// The GPU adapter ("auto", "gpu" or "software").
    #[pyo3(get)]
    pub(crate) adapter: String,
    /// What the observation holds: "pixels" (the views, the regions, the joints) or
    /// "vector" (the regions in the action's coordinates and the joints, no image: the
    /// views are then not rendered unless `render()` needs them).
    #[pyo3(get)]
    pub(crate) observation: String,
    /// A folder for rerun recordings, one per episode (`env<i>-episode<nnnnn>.rrd`,
    /// written when the episode ends or the next reset cuts it short), or None.
    #[pyo3(get)]
    pub(crate) record: Option<String>,
    /// The engine's settings: the push cap, the lost-object policy, the reward, and the
    /// traces kept for a recording (the views are the engine's to ask for).
    pub(crate) env: EnvConfig,
}

/// The observation kinds.
const OBSERVATIONS: [&str; 2] = ["pixels", "vector"];

/// The most rows a region table may have (a 1024-pixel view holds fewer regions).
const MAX_REGIONS: usize = 4096;

#[pymethods]
impl EnvSettings {
    #[new]
    #[pyo3(signature = (*, size = 128, eval_views = false, max_regions = 32, scene = None, adapter = "auto", cap_per_noise = 3, lost_policy = "remove", reward = None, observation = "pixels", record = None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        size: u32,
        eval_views: bool,
        max_regions: usize,
        scene: Option<String>,
        adapter: &str,
        cap_per_noise: usize,
        lost_policy: &str,
        reward: Option<Bound<'_, PyDict>>,
        observation: &str,
        record: Option<std::path::PathBuf>,
    ) -> PyResult<Self> {
        if !OBSERVATIONS.contains(&observation) {
            return Err(PyValueError::new_err(format!(
                "observation {observation:?}: expected \"pixels\" or \"vector\""
            )));
        }
        if observation == "vector" && eval_views {
            return Err(PyValueError::new_err(
                "eval_views=True needs observation=\"pixels\" (a vector observation holds no image)",
            ));
        }
        if !isolate::scene::SIZE_RANGE_PX.contains(&size) {
            return Err(PyValueError::new_err(format!("size {size}: 32 to 1024")));
        }
        if !(1..=MAX_REGIONS).contains(&max_regions) {
            return Err(PyValueError::new_err(format!(
                "max_regions {max_regions}: 1 to {MAX_REGIONS}"
            )));
        }
        if !CAP_PER_NOISE_RANGE.contains(&cap_per_noise) {
            return Err(PyValueError::new_err(format!(
                "cap_per_noise {cap_per_noise}: {} to {} pushes per noise object",
                CAP_PER_NOISE_RANGE.start(),
                CAP_PER_NOISE_RANGE.end()
            )));
        }
        if let Some(text) = &scene {
            parse_scene(text)?;
        }
        adapter_choice(adapter)?;
        if let Some(dir) = &record {
            if dir.as_os_str().is_empty() {
                return Err(PyValueError::new_err(
                    "record=\"\": an empty path; give the folder to write recordings into (record=\".\" for the current one)",
                ));
            }
            if !isolate::record::RrdWriter::available() {
                return Err(PyRuntimeError::new_err(format!(
                    "record={}: {}",
                    dir.display(),
                    isolate::record::RecordError::NotBuilt
                )));
            }
            if dir.exists() && !dir.is_dir() {
                return Err(PyValueError::new_err(format!(
                    "record={}: not a folder (recordings are written into a folder, one per episode)",
                    dir.display()
                )));
            }
        }
        Ok(EnvSettings {
            size,
            eval_views,
            max_regions,
            scene,
            adapter: adapter.to_string(),
            observation: observation.to_string(),
            env: EnvConfig {
                lost_policy: super::lost_policy(lost_policy)?,
                cap_per_noise,
                record_trace: record.is_some(),
                reward: reward_weights(reward.as_ref())?,
                ..EnvConfig::default()
            },
            record: record.map(|d| d.to_string_lossy().into_owned()),
        })
    }

    /// The push cap is this times the noise bricks at the start.
    #[getter]
    fn cap_per_noise(&self) -> usize {
        self.env.cap_per_noise
    }

    /// `"remove"` or `"keep"`.
    #[getter]
    fn lost_policy(&self) -> &'static str {
        match self.env.lost_policy {
            LostPolicy::Remove => "remove",
            LostPolicy::Keep => "keep",
        }
    }

    /// Every reward weight by name.
    #[getter]
    fn reward<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (k, v) in REWARD_KEYS.iter().zip(weights_of(&self.env.reward)) {
            d.set_item(k, v)?;
        }
        Ok(d)
    }

    fn __repr__(&self) -> String {
        let reward = REWARD_KEYS
            .iter()
            .zip(weights_of(&self.env.reward))
            .map(|(k, v)| format!("'{k}': {v}"))
            .collect::<Vec<_>>()
            .join(", ");
        format!(
            "EnvSettings(size={}, eval_views={}, max_regions={}, scene={}, adapter={:?}, cap_per_noise={}, lost_policy={:?}, reward={{{reward}}}, observation={:?}, record={})",
            self.size,
            if self.eval_views { "True" } else { "False" },
            self.max_regions,
            if self.scene.is_some() { "<scene>" } else { "None" },
            self.adapter,
            self.env.cap_per_noise,
            self.lost_policy(),
            self.observation,
            match &self.record {
                Some(d) => format!("{d:?}"),
                None => "None".into(),
            },
        )
    }
}

/// The pushes per noise object an episode may take before it is cut (`cap_per_noise`).
const CAP_PER_NOISE_RANGE: std::ops::RangeInclusive<usize> = 1..=1000;
/// The largest reward weight, in either sign: a step's reward is at most a few hundred
/// weights (noise objects removed, robot seconds), so it stays finite.
const MAX_REWARD_WEIGHT: f64 = 1e6;

/// The weights in [`REWARD_KEYS`]' order.
fn weights_of(w: &RewardWeights) -> [f64; 4] {
    [
        w.per_noise_removed,
        w.interest_moved,
        w.interest_lost,
        w.per_robot_second,
    ]
}

/// The reward weights: the defaults, each named one replaced.
fn reward_weights(reward: Option<&Bound<'_, PyDict>>) -> PyResult<RewardWeights> {
    let mut weights = RewardWeights::default();
    let Some(r) = reward else {
        return Ok(weights);
    };
    for (k, v) in r.iter() {
        let k: String = k.extract()?;
        let v: f64 = v.extract()?;
        if !v.is_finite() || v.abs() > MAX_REWARD_WEIGHT {
            return Err(PyValueError::new_err(format!(
                "reward weight {k} = {v:e}: a finite number from -{MAX_REWARD_WEIGHT:e} to {MAX_REWARD_WEIGHT:e} (a step's reward sums weights times counts and seconds, which must stay finite)"
            )));
        }
        let slot = match k.as_str() {
            "per_noise_removed" => &mut weights.per_noise_removed,
            "interest_moved" => &mut weights.interest_moved,
            "interest_lost" => &mut weights.interest_lost,
            "per_robot_second" => &mut weights.per_robot_second,
            other => {
                return Err(PyValueError::new_err(format!(
                    "reward weight {other:?}: expected {}",
                    REWARD_KEYS.join(", ")
                )))
            }
        };
        *slot = v;
    }
    Ok(weights)
}
