//! The tabular algorithms as one choice: [`Algorithm`] (parsed from its name), its default
//! parameters ([`Params`], `None` = the default) and [`Algorithm::run`], which runs the chosen
//! algorithm on a [`Problem`]. This is what `ovi tabular run` offers; the match over
//! algorithms lives here, beside the algorithms, not in the command line.

use crate::algos::bc::behavior_cloning;
use crate::algos::dagger::{dagger, DaggerConfig};
use crate::algos::ovi::{ovi, OviConfig};
use crate::algos::q_ovi::{q_ovi, QOviConfig};
use crate::algos::raovi::{raovi, RaoviConfig};
use crate::algos::spoil::{spoil, SpoilConfig};
use crate::format::Problem;
use crate::{collect_demonstrations, ExpertOracle, Policy, Result, SimRng, StepSchedule, TabularError};
use crate::{FiniteClass, TieBreak, ValueClass};
use std::fmt;
use std::str::FromStr;

/// A tabular algorithm that runs on a [`Problem`] with an expert oracle.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Algorithm {
    /// OVI (alg:interactive_finite-H).
    Ovi,
    /// Q-OVI (alg:exp_weights_finite_H).
    QOvi,
    /// RAOVI (alg:adaptive).
    Raovi,
    /// SPOIL on expert demonstrations.
    Spoil,
    /// Behavior cloning on expert demonstrations.
    Bc,
    /// DAgger.
    Dagger,
}

/// Parameters of a run; `None` is the algorithm's default (see [`Algorithm::run`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Params {
    /// Iterations K per stage (dagger: rounds).
    pub k: Option<usize>,
    /// Step size η.
    pub eta: Option<f64>,
    /// τ_E: queries per stage (ovi, raovi), trajectories (spoil, bc, dagger), rounds (q-ovi).
    pub tau_e: Option<usize>,
    /// RAOVI's expert roll-in probability α.
    pub alpha: Option<f64>,
}

/// What a run gives back.
#[derive(Clone, Debug)]
pub struct Outcome {
    pub policy: Policy,
    pub expert_queries: u64,
    pub env_steps: u64,
}

/// τ_E when not given.
pub const DEFAULT_TAU_E: usize = 50;

impl Algorithm {
    pub const ALL: [Algorithm; 6] = [
        Algorithm::Ovi,
        Algorithm::QOvi,
        Algorithm::Raovi,
        Algorithm::Spoil,
        Algorithm::Bc,
        Algorithm::Dagger,
    ];

    /// The name `FromStr` accepts (in any case) and results carry.
    pub fn name(self) -> &'static str {
        match self {
            Algorithm::Ovi => "ovi",
            Algorithm::QOvi => "q-ovi",
            Algorithm::Raovi => "raovi",
            Algorithm::Spoil => "spoil",
            Algorithm::Bc => "bc",
            Algorithm::Dagger => "dagger",
        }
    }

    /// Whether the algorithm needs the problem's value class `q_class`.
    pub fn needs_class(self) -> bool {
        !matches!(self, Algorithm::Bc | Algorithm::Dagger)
    }

    /// Whether `--eta`/[`Params::eta`] applies (RAOVI uses the FTRL schedule instead).
    pub fn takes_eta(self) -> bool {
        self != Algorithm::Raovi
    }

    /// Runs the algorithm on `problem`, drawing from `rng`.
    ///
    /// Defaults: τ_E = 50 (queries per stage for ovi/raovi, trajectories for spoil/bc/dagger,
    /// rounds per stage for q-ovi: K = τ_E there); ovi K = 500, η = 2 (fig:exp1's settings);
    /// spoil K = 50, η = 0.5; q-ovi η = sqrt(log|Q|/(K Q_max²)) (thm:Q_first_main's form);
    /// raovi α = 0.5 with the FTRL schedule; dagger 10 rounds of pure learner roll-outs.
    pub fn run(self, problem: &Problem, params: &Params, rng: &mut SimRng) -> Result<Outcome> {
        let p = problem;
        let tau = params.tau_e.unwrap_or(DEFAULT_TAU_E);
        let mut expert = ExpertOracle::new(p.expert.clone());
        let outcome = |policy, expert_queries, env_steps| Outcome {
            policy,
            expert_queries,
            env_steps,
        };
        match self {
            Algorithm::Ovi => {
                let cfg = OviConfig {
                    k: params.k.unwrap_or(500),
                    eta: params.eta.unwrap_or(2.0),
                    tau_e: tau,
                    tie_break: TieBreak::First,
                };
                let r = ovi(&p.mdp, &mut expert, &self.class(p)?, &cfg, rng)?;
                Ok(outcome(r.policy, r.expert_queries, r.env_steps))
            }
            Algorithm::Raovi => {
                if params.eta.is_some() {
                    return Err(TabularError::param("eta", "raovi uses the FTRL schedule"));
                }
                let class = self.class(p)?;
                let cfg = RaoviConfig {
                    k: params.k.unwrap_or(500),
                    tau_e: tau,
                    alpha: params.alpha.unwrap_or(0.5),
                    q_max: class.q_max().max(f64::MIN_POSITIVE),
                    tie_break: TieBreak::First,
                };
                let r = raovi(&p.mdp, &mut expert, &class, &cfg, rng)?;
                Ok(outcome(r.policy, r.expert_queries, r.env_steps))
            }
            Algorithm::QOvi => {
                let class = self.finite_class(p)?;
                let k = params.k.unwrap_or(tau);
                let qm = class.q_max().max(f64::MIN_POSITIVE);
                let cfg = QOviConfig {
                    k,
                    eta: params
                        .eta
                        .unwrap_or(((class.len() as f64).ln() / (k as f64 * qm * qm)).sqrt()),
                    tie_break: TieBreak::Uniform,
                };
                let r = q_ovi(&p.mdp, &mut expert, &class, &cfg, rng)?;
                Ok(outcome(r.policy, r.expert_queries, r.env_steps))
            }
            Algorithm::Spoil | Algorithm::Bc => {
                let demos = collect_demonstrations(&p.mdp, &mut expert, tau, rng);
                let q = expert.queries();
                let (hz, ns, na) = (p.mdp.horizon(), p.mdp.n_states(), p.mdp.n_actions());
                if self == Algorithm::Bc {
                    return Ok(outcome(behavior_cloning(&demos, hz, ns, na)?, q, 0));
                }
                let cfg = SpoilConfig {
                    k: params.k.unwrap_or(50),
                    schedule: StepSchedule::Constant {
                        eta: params.eta.unwrap_or(0.5),
                    },
                    tie_break: TieBreak::First,
                };
                Ok(outcome(spoil(&demos, &self.class(p)?, &cfg, rng)?.policy, q, 0))
            }
            Algorithm::Dagger => {
                let cfg = DaggerConfig {
                    n_trajectories: tau,
                    rounds: params.k.unwrap_or(10),
                    ..DaggerConfig::default()
                };
                let r = dagger(&p.mdp, &mut expert, &cfg, rng)?;
                Ok(outcome(r.policy, r.expert_queries, r.env_steps))
            }
        }
    }

    fn finite_class(self, p: &Problem) -> Result<FiniteClass> {
        p.q_class.clone().ok_or(TabularError::NeedsClass {
            algorithm: self.name(),
        })
    }

    fn class(self, p: &Problem) -> Result<ValueClass> {
        self.finite_class(p).map(ValueClass::Finite)
    }
}

impl fmt::Display for Algorithm {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// An algorithm name that is not one of [`Algorithm::ALL`].
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("unknown algorithm {name:?}; choose one of {choices}", name = self.0, choices = choices())]
pub struct UnknownAlgorithm(pub String);

fn choices() -> String {
    Algorithm::ALL.map(Algorithm::name).join(", ")
}

impl FromStr for Algorithm {
    type Err = UnknownAlgorithm;
    /// Case-insensitive: `OVI`, `Q-OVI` and `DAgger` are accepted.
    fn from_str(s: &str) -> std::result::Result<Self, Self::Err> {
        Algorithm::ALL
            .into_iter()
            .find(|a| a.name().eq_ignore_ascii_case(s))
            .ok_or_else(|| UnknownAlgorithm(s.to_string()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_in_any_case() {
        for a in Algorithm::ALL {
            assert_eq!(a.name().parse::<Algorithm>(), Ok(a));
            assert_eq!(a.name().to_uppercase().parse::<Algorithm>(), Ok(a));
        }
        assert_eq!("DAgger".parse::<Algorithm>(), Ok(Algorithm::Dagger));
        let e = "gail".parse::<Algorithm>().unwrap_err().to_string();
        assert!(e.contains("\"gail\"") && e.contains("q-ovi, raovi"), "{e}");
    }
}
