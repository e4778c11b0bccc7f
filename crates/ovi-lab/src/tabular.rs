//! `ovi tabular run | evaluate | instance`: the tabular algorithms on the user's own MDP files.

use crate::io::read_text;
use crate::LabError;
use ovi_tabular::algos::bc::behavior_cloning;
use ovi_tabular::algos::dagger::{dagger, DaggerConfig};
use ovi_tabular::algos::ovi::{ovi, OviConfig};
use ovi_tabular::algos::q_ovi::{q_ovi, QOviConfig};
use ovi_tabular::algos::raovi::{raovi, RaoviConfig};
use ovi_tabular::algos::spoil::{spoil, SpoilConfig};
use ovi_tabular::format::{instance_to_json, parse_policy, parse_problem, policy_nested, Problem};
use ovi_tabular::instances::{self, Theta};
use ovi_tabular::{
    collect_demonstrations, expected_return, ExpertOracle, Policy, SimRng, StepSchedule, TieBreak, ValueClass,
};
use serde_json::json;
use std::path::Path;

/// The tabular algorithms `ovi tabular run` offers.
pub const ALGOS: [&str; 6] = ["ovi", "q-ovi", "raovi", "spoil", "bc", "dagger"];

/// Flags of `ovi tabular run`; `None` means "the algorithm's default".
#[derive(Clone, Debug, Default)]
pub struct RunFlags {
    pub k: Option<usize>,
    pub eta: Option<f64>,
    pub tau_e: Option<usize>,
    pub alpha: Option<f64>,
    pub seed: u64,
}

fn load(path: &Path) -> Result<Problem, LabError> {
    parse_problem(&read_text(path)?).map_err(|e| LabError::Tabular {
        path: path.display().to_string(),
        source: e,
    })
}

/// Runs `algo` on the MDP file and returns the result record:
/// `{"algo","j_expert","j_out","gap","expert_queries","env_steps","policy"}`.
///
/// Defaults: τ_E = 50 (queries per stage for ovi/raovi, trajectories for spoil/bc/dagger,
/// rounds per stage for q-ovi: K = τ_E there); ovi K = 500, η = 2 (fig:exp1's settings);
/// spoil K = 50, η = 0.5; q-ovi η = sqrt(log|Q|/(K Q_max²)) (thm:Q_first_main's form);
/// raovi α = 0.5 with the FTRL schedule; dagger 10 rounds of pure learner roll-outs.
pub fn run(mdp_path: &Path, algo: &str, f: &RunFlags) -> Result<serde_json::Value, LabError> {
    let p = load(mdp_path)?;
    let mut rng = SimRng::derive(f.seed, &[0x0074_6162]);
    let tau = f.tau_e.unwrap_or(50);
    if tau == 0 {
        return Err(LabError::Invalid("--tau-e must be at least 1".into()));
    }
    if let Some(k) = f.k.filter(|&k| k == 0) {
        return Err(LabError::Invalid(format!("--k must be at least 1, got {k}")));
    }
    if let Some(e) = f.eta.filter(|e| !(e.is_finite() && *e >= 0.0)) {
        return Err(LabError::Invalid(format!(
            "--eta must be finite and ≥ 0, got {e}"
        )));
    }
    let need_class = || {
        p.q_class.clone().map(ValueClass::Finite).ok_or_else(|| {
            LabError::Invalid(format!(
                "{}: algorithm {algo} needs a \"q_class\" in the MDP file",
                mdp_path.display()
            ))
        })
    };
    let tab = |e: ovi_tabular::TabularError| LabError::Tabular {
        path: mdp_path.display().to_string(),
        source: e,
    };
    let mut expert = ExpertOracle::new(p.expert.clone());
    let (hz, ns, na) = (p.mdp.horizon(), p.mdp.n_states(), p.mdp.n_actions());
    let (policy, queries, steps): (Policy, u64, u64) = match algo {
        "ovi" => {
            let cfg = OviConfig {
                k: f.k.unwrap_or(500),
                eta: f.eta.unwrap_or(2.0),
                tau_e: tau,
                tie_break: TieBreak::First,
            };
            let r = ovi(&p.mdp, &mut expert, &need_class()?, &cfg, &mut rng).map_err(tab)?;
            (r.policy, r.expert_queries, r.env_steps)
        }
        "raovi" => {
            if f.eta.is_some() {
                return Err(LabError::Invalid(
                    "raovi uses the FTRL schedule η_k = sqrt(log A/(k Q_max²)); --eta does not apply".into(),
                ));
            }
            let class = need_class()?;
            let cfg = RaoviConfig {
                k: f.k.unwrap_or(500),
                tau_e: tau,
                alpha: f.alpha.unwrap_or(0.5),
                q_max: class.q_max().max(f64::MIN_POSITIVE),
                tie_break: TieBreak::First,
            };
            let r = raovi(&p.mdp, &mut expert, &class, &cfg, &mut rng).map_err(tab)?;
            (r.policy, r.expert_queries, r.env_steps)
        }
        "q-ovi" => {
            let class = p.q_class.clone().ok_or_else(|| {
                LabError::Invalid(format!(
                    "{}: q-ovi needs a \"q_class\" in the MDP file",
                    mdp_path.display()
                ))
            })?;
            let k = f.k.unwrap_or(tau);
            let qm = class.q_max().max(f64::MIN_POSITIVE);
            let cfg = QOviConfig {
                k,
                eta: f
                    .eta
                    .unwrap_or(((class.len() as f64).ln() / (k as f64 * qm * qm)).sqrt()),
                tie_break: TieBreak::Uniform,
            };
            let r = q_ovi(&p.mdp, &mut expert, &class, &cfg, &mut rng).map_err(tab)?;
            (r.policy, r.expert_queries, r.env_steps)
        }
        "spoil" | "bc" => {
            let demos = collect_demonstrations(&p.mdp, &mut expert, tau, &mut rng);
            let q = expert.queries();
            if algo == "bc" {
                (behavior_cloning(&demos, hz, ns, na).map_err(tab)?, q, 0)
            } else {
                let cfg = SpoilConfig {
                    k: f.k.unwrap_or(50),
                    schedule: StepSchedule::Constant {
                        eta: f.eta.unwrap_or(0.5),
                    },
                    tie_break: TieBreak::First,
                };
                (
                    spoil(&demos, &need_class()?, &cfg, &mut rng).map_err(tab)?.policy,
                    q,
                    0,
                )
            }
        }
        "dagger" => {
            let cfg = DaggerConfig {
                n_trajectories: tau,
                rounds: f.k.unwrap_or(10),
                ..DaggerConfig::default()
            };
            let r = dagger(&p.mdp, &mut expert, &cfg, &mut rng).map_err(tab)?;
            (r.policy, r.expert_queries, r.env_steps)
        }
        other => {
            return Err(LabError::Invalid(format!(
                "unknown algorithm {other:?}; choose one of {}",
                ALGOS.join(", ")
            )))
        }
    };
    let j_expert = expected_return(&p.mdp, &p.expert);
    let j_out = expected_return(&p.mdp, &policy);
    Ok(json!({
        "algo": algo,
        "j_expert": j_expert,
        "j_out": j_out,
        "gap": j_expert - j_out,
        "expert_queries": queries,
        "env_steps": steps,
        "policy": policy_nested(&policy),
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
