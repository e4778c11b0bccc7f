//! What a sweep runs: every run of the specs' grids in a fixed order, the share of one
//! shard, and what is left once the runs already in `runs.jsonl` are skipped (resume).

use crate::sweep::record::{read_records, Key, Record};
use crate::sweep::spec::SweepSpec;
use crate::LabError;
use ovi_il::{Algo, IlConfig, RunSpec};
use std::collections::BTreeSet;
use std::path::Path;

/// One run of a sweep, with its place in the grid.
#[derive(Clone, Debug, PartialEq)]
pub struct PlannedRun {
    /// Canonical env id (LunarLander-v2 → v3).
    pub env: String,
    pub spec: RunSpec,
}

impl PlannedRun {
    /// The resume key, matching [`Record::key`].
    pub fn key(&self) -> Key {
        (
            self.env.clone(),
            self.spec.algo.name().to_string(),
            self.spec.width,
            self.spec.n_traj,
            self.spec.seed,
        )
    }
}

impl SweepSpec {
    /// Every run of the grid, in a fixed order (env, algo, width, N, seed).
    pub fn plan(&self) -> Vec<PlannedRun> {
        let mut algos: Vec<Algo> = Vec::new();
        for &a in &self.algos {
            if !algos.contains(&a) {
                algos.push(a);
            }
        }
        let mut runs = Vec::new();
        for env in self.env_ids() {
            for &algo in &algos {
                for &width in &self.widths {
                    for &n_traj in &self.n_traj {
                        for &seed in &self.seeds {
                            let spec = RunSpec {
                                algo,
                                width,
                                n_traj,
                                seed,
                            };
                            runs.push(PlannedRun {
                                env: env.clone(),
                                spec,
                            });
                        }
                    }
                }
            }
        }
        runs
    }
}

/// Every run of `specs` in order, each with its spec's config, keeping only shard `i` of
/// `n` (runs whose index in the whole plan is ≡ i mod n) when a shard is given.
pub fn plan(specs: &[SweepSpec], shard: Option<(usize, usize)>) -> Vec<(PlannedRun, IlConfig)> {
    let all = specs
        .iter()
        .flat_map(|s| s.plan().into_iter().map(|p| (p, s.config.clone())));
    match shard {
        Some((i, n)) => all
            .enumerate()
            .filter(|(k, _)| k % n == i)
            .map(|(_, p)| p)
            .collect(),
        None => all.collect(),
    }
}

/// The runs of `plan` not yet recorded in `records` (a torn last line is dropped there, so
/// that run is redone), and how many were skipped.
pub fn pending(
    plan: Vec<(PlannedRun, IlConfig)>,
    records: &Path,
) -> Result<(Vec<(PlannedRun, IlConfig)>, usize), LabError> {
    let done: BTreeSet<Key> = read_records(records)?.iter().map(Record::key).collect();
    let planned = plan.len();
    let pending: Vec<_> = plan
        .into_iter()
        .filter(|(p, _)| !done.contains(&p.key()))
        .collect();
    let skipped = planned - pending.len();
    Ok((pending, skipped))
}
