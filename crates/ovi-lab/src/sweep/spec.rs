//! Sweep specifications (TOML) for the imitation-learning grid, and the paper's presets.
//!
//! ```toml
//! name = "my-sweep"
//! envs = ["CartPole-v1", "Acrobot-v1"]
//! algos = ["ovi", "spoil", "bc", "dagger"]
//! widths = [2, 64]
//! n_traj = [10]
//! seeds = [0, 1, 2]
//! [ovi]                      # any ovi_il::OviConfig field
//! inner_iterations = 50
//! [experts]                  # optional: env id → expert file (ovi expert or SB3 zip)
//! "CartPole-v1" = "ppo_CartPole_v1.zip"
//! ```
//! Unknown keys are refused; [`SweepSpec::validate`] checks everything before any run.

use crate::LabError;
use ovi_il::{
    env_defaults, Algo, BcConfig, CommonConfig, DaggerConfig, IlConfig, OviConfig, RunSpec, SpoilConfig,
};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// A sweep: the grid (lists) and per-algorithm hyperparameter overrides.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepSpec {
    pub name: String,
    pub envs: Vec<String>,
    pub algos: Vec<String>,
    pub widths: Vec<usize>,
    pub n_traj: Vec<usize>,
    pub seeds: Vec<u64>,
    #[serde(default)]
    pub common: CommonConfig,
    #[serde(default)]
    pub ovi: OviConfig,
    #[serde(default)]
    pub spoil: SpoilConfig,
    #[serde(default)]
    pub bc: BcConfig,
    #[serde(default)]
    pub dagger: DaggerConfig,
    /// Env id → expert file; envs not listed use the default expert.
    #[serde(default)]
    pub experts: BTreeMap<String, PathBuf>,
}

/// One run of a sweep, with its place in the grid.
#[derive(Clone, Debug, PartialEq)]
pub struct PlannedRun {
    /// Canonical env id (LunarLander-v2 → v3).
    pub env: String,
    pub spec: RunSpec,
}

impl PlannedRun {
    /// The resume key, matching [`crate::il_sweep::Record::key`].
    pub fn key(&self) -> (String, String, usize, usize, u64) {
        (
            self.env.clone(),
            self.spec.algo.name().to_string(),
            self.spec.width,
            self.spec.n_traj,
            self.spec.seed,
        )
    }
}

fn bad(field: &str, msg: impl std::fmt::Display) -> LabError {
    LabError::Invalid(format!("sweep spec: field `{field}`: {msg}"))
}

impl SweepSpec {
    /// Parses TOML; errors name the file and the offending key.
    pub fn from_toml(text: &str, origin: &str) -> Result<SweepSpec, LabError> {
        let spec: SweepSpec =
            toml::from_str(text).map_err(|e| LabError::Invalid(format!("{origin}: {e}")))?;
        spec.validate()?;
        Ok(spec)
    }

    pub fn load(path: &Path) -> Result<SweepSpec, LabError> {
        let text = crate::io::read_text(path)?;
        let mut s = Self::from_toml(&text, &path.display().to_string())?;
        // Expert paths are relative to the spec file.
        let base = path.parent().unwrap_or(Path::new("."));
        for p in s.experts.values_mut() {
            if p.is_relative() {
                *p = base.join(&*p);
            }
        }
        Ok(s)
    }

    pub fn to_toml(&self) -> String {
        toml::to_string(self).unwrap_or_default()
    }

    /// Checks every field, naming the first bad one.
    pub fn validate(&self) -> Result<(), LabError> {
        if self.name.trim().is_empty() {
            return Err(bad("name", "must not be empty"));
        }
        for (field, empty) in [
            ("envs", self.envs.is_empty()),
            ("algos", self.algos.is_empty()),
            ("widths", self.widths.is_empty()),
            ("n_traj", self.n_traj.is_empty()),
            ("seeds", self.seeds.is_empty()),
        ] {
            if empty {
                return Err(bad(field, "must list at least one value"));
            }
        }
        for e in self.envs.iter().chain(self.experts.keys()) {
            if env_defaults(e).is_none() {
                return Err(bad(
                    "envs",
                    format!(
                        "unknown environment {e:?} (known: {})",
                        ovi_il::PAPER_ENVS.join(", ")
                    ),
                ));
            }
        }
        for a in &self.algos {
            if Algo::parse(a).is_none() {
                return Err(bad(
                    "algos",
                    format!("unknown algorithm {a:?} (known: ovi, spoil, bc, dagger)"),
                ));
            }
        }
        if let Some(w) = self.widths.iter().find(|&&w| w == 0) {
            return Err(bad("widths", format!("width {w} must be ≥ 1")));
        }
        if self.n_traj.contains(&0) {
            return Err(bad("n_traj", "N = 0 is not a budget (must be ≥ 1)"));
        }
        let c = &self.common;
        if c.eval_episodes == 0 {
            return Err(bad("common.eval_episodes", "must be ≥ 1"));
        }
        if c.hidden_layers == 0 {
            return Err(bad("common.hidden_layers", "must be ≥ 1"));
        }
        if c.subsample == Some(0) {
            return Err(bad("common.subsample", "must be ≥ 1"));
        }
        if c.offline_trajectories == Some(0) {
            return Err(bad("common.offline_trajectories", "must be ≥ 1"));
        }
        let lr = |f: &str, v: f64| {
            if v > 0.0 && v.is_finite() {
                Ok(())
            } else {
                Err(bad(f, format!("learning rate {v} must be > 0")))
            }
        };
        let eta = |f: &str, v: f32| {
            if v.is_finite() {
                Ok(())
            } else {
                Err(bad(f, "must be finite"))
            }
        };
        lr("ovi.q_lr", self.ovi.q_lr)?;
        lr("ovi.policy_lr", self.ovi.policy_lr)?;
        lr("spoil.q_lr", self.spoil.q_lr)?;
        lr("spoil.policy_lr", self.spoil.policy_lr)?;
        lr("bc.lr", self.bc.lr)?;
        lr("dagger.lr", self.dagger.lr)?;
        eta("ovi.eta", self.ovi.eta)?;
        eta("spoil.eta", self.spoil.eta)?;
        if !(0.0..=1.0).contains(&self.ovi.learner_fraction) {
            return Err(bad("ovi.learner_fraction", "must be in [0, 1]"));
        }
        if !(0.0..=1.0).contains(&self.dagger.alpha) {
            return Err(bad("dagger.alpha", "must be in [0, 1]"));
        }
        Ok(())
    }

    pub fn config(&self) -> IlConfig {
        IlConfig {
            common: self.common.clone(),
            ovi: self.ovi.clone(),
            spoil: self.spoil.clone(),
            bc: self.bc.clone(),
            dagger: self.dagger.clone(),
        }
    }

    /// Canonical env ids, deduplicated, in spec order.
    pub fn env_ids(&self) -> Vec<String> {
        let mut out: Vec<String> = Vec::new();
        for e in &self.envs {
            let id = env_defaults(e)
                .map(|d| d.id.to_string())
                .unwrap_or_else(|| e.clone());
            if !out.contains(&id) {
                out.push(id);
            }
        }
        out
    }

    /// Every run of the grid, in a fixed order (env, algo, width, N, seed).
    pub fn plan(&self) -> Vec<PlannedRun> {
        let mut algos: Vec<Algo> = Vec::new();
        for a in &self.algos {
            if let Some(a) = Algo::parse(a) {
                if !algos.contains(&a) {
                    algos.push(a);
                }
            }
        }
        let mut runs = Vec::new();
        for env in self.env_ids() {
            for &algo in &algos {
                for &width in &self.widths {
                    for &n_traj in &self.n_traj {
                        for &seed in &self.seeds {
                            runs.push(PlannedRun {
                                env: env.clone(),
                                spec: RunSpec {
                                    algo,
                                    width,
                                    n_traj,
                                    seed,
                                },
                            });
                        }
                    }
                }
            }
        }
        runs
    }
}

/// Presets for the paper's figures.
pub const PRESETS: [&str; 2] = ["size-scaling", "gym-grid"];

/// `size-scaling` (fig:size_scaling: N = 10, widths 2..64, four envs, four algorithms) or
/// `gym-grid` (fig:gym: every paper budget N per env). `full` = the paper's 50 seeds;
/// otherwise `seeds` seeds (default 8 for size-scaling, measured 223 s on 2 cores, and 5 for
/// gym-grid, whose 460 runs per seed took 69 s).
pub fn preset(name: &str, seeds: Option<usize>, full: bool) -> Result<Vec<SweepSpec>, LabError> {
    let k = seeds.unwrap_or(if full {
        50
    } else if name == "gym-grid" {
        5
    } else {
        8
    });
    let base = |name: &str, envs: &[&str], n_traj: Vec<usize>| SweepSpec {
        name: name.to_string(),
        envs: envs.iter().map(|s| s.to_string()).collect(),
        algos: ["ovi", "spoil", "bc", "dagger"]
            .iter()
            .map(|s| s.to_string())
            .collect(),
        widths: vec![2, 4, 8, 16, 64],
        n_traj,
        seeds: (0..k as u64).collect(),
        common: CommonConfig::default(),
        ovi: OviConfig::default(),
        spoil: SpoilConfig::default(),
        bc: BcConfig::default(),
        dagger: DaggerConfig::default(),
        experts: BTreeMap::new(),
    };
    match name {
        "size-scaling" => Ok(vec![base("size-scaling", &ovi_il::PAPER_ENVS, vec![10])]),
        "gym-grid" => Ok(ovi_il::PAPER_ENVS
            .iter()
            .map(|e| {
                base(
                    "gym-grid",
                    &[e],
                    env_defaults(e).map(|d| d.budgets.to_vec()).unwrap_or_default(),
                )
            })
            .collect()),
        _ => Err(LabError::Invalid(format!(
            "unknown preset {name:?} (known: {})",
            PRESETS.join(", ")
        ))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const BASE: &str = "name = \"t\"\nenvs = [\"CartPole-v1\"]\nalgos = [\"ovi\", \"bc\"]\nwidths = [4]\nn_traj = [1, 2]\nseeds = [0, 1]\n";

    #[test]
    fn parses_overrides_and_plans_the_grid() {
        let s = SweepSpec::from_toml(
            &format!("{BASE}[ovi]\ninner_iterations = 7\npolicy_step = \"mirror-ascent\"\n"),
            "t",
        )
        .unwrap();
        assert_eq!(s.ovi.inner_iterations, 7);
        assert_eq!(s.ovi.policy_step, ovi_il::PolicyStep::MirrorAscent);
        assert_eq!(s.ovi.q_steps, 10);
        assert_eq!(s.plan().len(), 2 * 2 * 2);
    }

    #[test]
    fn refuses_bad_fields_naming_them() {
        for (text, field) in [
            (BASE.replace("CartPole-v1", "Nope-v0"), "envs"),
            (BASE.replace("\"bc\"", "\"gail\""), "algos"),
            (BASE.replace("[4]", "[0]"), "widths"),
            (BASE.replace("[1, 2]", "[0]"), "n_traj"),
            (BASE.replace("seeds = [0, 1]", "seeds = []"), "seeds"),
            (format!("{BASE}[bc]\nstep = 3\n"), "step"),
            (format!("{BASE}extra = true\n"), "extra"),
            (format!("{BASE}[ovi]\nq_lr = -1.0\n"), "ovi.q_lr"),
        ] {
            let e = SweepSpec::from_toml(&text, "t").unwrap_err().to_string();
            assert!(e.contains(field), "{field}: {e}");
        }
    }

    #[test]
    fn presets_cover_the_paper() {
        let s = preset("size-scaling", None, true).unwrap();
        assert_eq!(s[0].plan().len(), 4 * 4 * 5 * 50);
        let g = preset("gym-grid", Some(50), false).unwrap();
        let total: usize = g.iter().map(|s| s.plan().len()).sum();
        assert_eq!(total, 4 * 5 * 50 * (6 + 6 + 5 + 6));
        assert!(preset("nope", None, false).is_err());
    }
}
