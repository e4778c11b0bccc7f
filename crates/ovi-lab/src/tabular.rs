//! `ovi tabular run | evaluate | instance` on the user's own MDP files: reading the files,
//! checking the flags' values, and the JSON results. The algorithms and their defaults are
//! [`ovi_tabular::Algorithm`]'s.

use crate::out::io::read_text;
use crate::LabError;
use ovi_tabular::format::{instance_to_json, parse_policy, parse_problem, policy_nested, Problem};
use ovi_tabular::instances::{self, Theta};
use ovi_tabular::{expected_return, Algorithm, AlgorithmParams, SimRng, TabularError};
use serde_json::json;
use std::path::Path;

/// Flags of `ovi tabular run`; `None` means "the algorithm's default".
#[derive(Clone, Debug, Default)]
pub struct RunFlags {
    pub k: Option<usize>,
    pub eta: Option<f64>,
    pub tau_e: Option<usize>,
    pub alpha: Option<f64>,
    pub seed: u64,
}

impl RunFlags {
    /// The flags' values, checked, as the algorithm's parameters.
    fn params(&self, algo: Algorithm) -> Result<AlgorithmParams, LabError> {
        if self.tau_e == Some(0) {
            return Err(LabError::Invalid("--tau-e must be at least 1".into()));
        }
        if let Some(k) = self.k.filter(|&k| k == 0) {
            return Err(LabError::Invalid(format!("--k must be at least 1, got {k}")));
        }
        if let Some(e) = self.eta.filter(|e| !(e.is_finite() && *e >= 0.0)) {
            return Err(LabError::Invalid(format!(
                "--eta must be finite and ≥ 0, got {e}"
            )));
        }
        if self.eta.is_some() && !algo.takes_eta() {
            return Err(LabError::Invalid(
                "raovi uses the FTRL schedule η_k = sqrt(log A/(k Q_max²)); --eta does not apply".into(),
            ));
        }
        Ok(AlgorithmParams {
            k: self.k,
            eta: self.eta,
            tau_e: self.tau_e,
            alpha: self.alpha,
        })
    }
}

fn load(path: &Path) -> Result<Problem, LabError> {
    parse_problem(&read_text(path)?).map_err(|e| LabError::Tabular {
        path: path.display().to_string(),
        source: e,
    })
}

/// Runs `algo` on the MDP file (defaults: [`Algorithm::run`]) and returns the result record:
/// `{"algo","j_expert","j_out","gap","expert_queries","env_steps","policy"}`.
pub fn run(mdp_path: &Path, algo: Algorithm, f: &RunFlags) -> Result<serde_json::Value, LabError> {
    let p = load(mdp_path)?;
    let mut rng = SimRng::derive(f.seed, &[0x0074_6162]);
    let params = f.params(algo)?;
    let path = mdp_path.display().to_string();
    let o = algo.run(&p, &params, &mut rng).map_err(|e| match e {
        TabularError::NeedsClass { .. } => LabError::Invalid(format!("{path}: {e}")),
        e => LabError::Tabular { path, source: e },
    })?;
    let j_expert = expected_return(&p.mdp, &p.expert);
    let j_out = expected_return(&p.mdp, &o.policy);
    Ok(json!({
        "algo": algo.name(),
        "j_expert": j_expert,
        "j_out": j_out,
        "gap": j_expert - j_out,
        "expert_queries": o.expert_queries,
        "env_steps": o.env_steps,
        "policy": policy_nested(&o.policy),
    }))
}

/// `{"j": J^π}` for a policy file on an MDP file.
pub fn evaluate(mdp_path: &Path, policy_path: &Path) -> Result<serde_json::Value, LabError> {
    let p = load(mdp_path)?;
    let pi = parse_policy(
        &read_text(policy_path)?,
        p.mdp.horizon(),
        p.mdp.n_states(),
        p.mdp.n_actions(),
    )
    .map_err(|e| LabError::Tabular {
        path: policy_path.display().to_string(),
        source: e,
    })?;
    Ok(json!({ "j": expected_return(&p.mdp, &pi) }))
}

/// Parameters of `ovi tabular instance`; each instance reads the ones it needs.
#[derive(Clone, Debug, Default)]
pub struct InstanceParams {
    pub variant: Option<usize>,
    pub x: Option<usize>,
    pub epsilon: Option<f64>,
    pub n: Option<usize>,
    pub horizon: Option<usize>,
    pub states: Option<usize>,
    pub actions: Option<usize>,
    pub class_size: Option<usize>,
    pub seed: u64,
}

/// The built-in instances and what they take.
pub const INSTANCES: [(&str, &str); 6] = [
    ("lower-bound", "thm:lower, --variant 1|2 (M_1 or M_2)"),
    (
        "lower-bound-any-algo",
        "thm:lower_any_algo, --x X --epsilon ε (≤ 1/8); modes and Θ drawn from --seed",
    ),
    (
        "reward-realizability",
        "thm:reward-realizability-lb, --x X --epsilon ε (≤ 1/4); b drawn from --seed",
    ),
    (
        "exbmdp",
        "Exogenous Block MDP, --n bits; decoder drawn from --seed (its class is linear: not written)",
    ),
    (
        "suboptimal-expert",
        "thm:suboptimalrelaxed, --horizon H --variant 1|2",
    ),
    (
        "random",
        "random MDP, --horizon --states --actions --class-size (realizable class)",
    ),
];

/// Builds a built-in instance in the MDP file format.
pub fn instance(name: &str, q: &InstanceParams) -> Result<serde_json::Value, LabError> {
    let mut rng = SimRng::derive(q.seed, &[0x696e_7374]);
    let theta = |v: Option<usize>| match v.unwrap_or(1) {
        1 => Ok(Theta::Theta1),
        2 => Ok(Theta::Theta2),
        v => Err(LabError::Invalid(format!("--variant must be 1 or 2, got {v}"))),
    };
    let bad = |e: ovi_tabular::TabularError| LabError::Invalid(format!("instance {name}: {e}"));
    let inst = match name {
        "lower-bound" => instances::lower_bound(theta(q.variant)?),
        "lower-bound-any-algo" => instances::lower_bound_any_algo_random(
            q.x.unwrap_or(10),
            q.epsilon.unwrap_or(1.0 / 16.0),
            &mut rng,
        )
        .map_err(bad)?,
        "reward-realizability" => {
            let x = q.x.unwrap_or(4);
            let bits: Vec<usize> = (0..x).map(|_| rng.below(2)).collect();
            instances::reward_realizability(x, q.epsilon.unwrap_or(0.25), &bits).map_err(bad)?
        }
        "exbmdp" => {
            let n = q.n.unwrap_or(3);
            if n == 0 || n > 16 {
                return Err(LabError::Invalid("--n must be in 1..=16".into()));
            }
            let b = instances::random_balanced_decoder(n, &mut rng);
            instances::exbmdp(n, &b).map_err(bad)?
        }
        "suboptimal-expert" => {
            instances::suboptimal_expert(q.horizon.unwrap_or(5), theta(q.variant)?.good()).map_err(bad)?
        }
        "random" => instances::random(
            q.horizon.unwrap_or(3),
            q.states.unwrap_or(5),
            q.actions.unwrap_or(2),
            q.class_size.unwrap_or(4),
            &mut rng,
        )
        .map_err(bad)?,
        other => {
            let names: Vec<&str> = INSTANCES.iter().map(|(n, _)| *n).collect();
            return Err(LabError::Invalid(format!(
                "unknown instance {other:?}; choose one of {}",
                names.join(", ")
            )));
        }
    };
    Ok(instance_to_json(&inst))
}
