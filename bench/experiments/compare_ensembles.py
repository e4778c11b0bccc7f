"""Are two ensembles of experts drawn from the same distribution (issue 26: does ovi's PPO make
Stable-Baselines3's experts)? Compares them property by property (the tables of
`expert_properties.py`) and learner cell by learner cell (sweeps over each ensemble, whose
records name each run's expert by content hash; each expert's mean over the learner seeds both
sweeps ran), each by a two-sided permutation test of the
difference of the ensembles' means over experts (20,000 relabellings of the pooled experts).

Usage:
    python bench/experiments/compare_ensembles.py --labels ovi sb3 \
        --props ovi.csv sb3.csv --runs OVI_SWEEP_DIR SB3_SWEEP_DIR [--env CartPole-v1] \
        [--n-traj 10] [--out DIR]
Prints two markdown tables (properties; learner cells by algo and width) with each ensemble's
mean and range, the difference and its p; writes them as properties.csv and cells.csv in --out.
With k tests at the 5% level about 0.05 k are expected below it by chance alone: the summary
line prints both counts.
"""

import argparse
import os

import numpy as np
import pandas as pd

PROPERTIES = [
    "greedy_return", "sampled_return", "top_prob", "entropy", "bc_loss", "bc_label_acc",
    "c_inf_lb_spoil", "c_inf_lb_bc", "uncovered_spoil", "uncovered_bc", "agree_authors",
    "spoil_return", "bc_return",
]
SHUFFLES = 20000


def permutation_p(a, b, rng):
    """Two-sided p of |mean(a) - mean(b)| under random relabelling of the pooled values."""
    pooled = np.concatenate([a, b])
    observed = abs(a.mean() - b.mean())
    hits = 0
    for _ in range(SHUFFLES):
        p = rng.permutation(pooled)
        hits += abs(p[: len(a)].mean() - p[len(a):].mean()) >= observed - 1e-12
    return hits / SHUFFLES


def read_runs(runs_dir, env, n_traj):
    import ovi  # the records as `ovi report` reads them (shards deduplicated, torn lines noted)

    runs = ovi.read_runs(runs_dir)
    if runs.empty:
        raise SystemExit(f"{runs_dir}: no run records under it")
    if "expert" not in runs:
        raise SystemExit(f"{runs_dir}: its records name no expert (a sweep over one expert?)")
    runs = runs[(runs["env"] == env) & (runs["n_traj"] == n_traj)]
    if runs.empty:
        raise SystemExit(f"{runs_dir}: no {env} runs at N = {n_traj}")
    return runs


def per_expert_means(runs, seeds):
    """Each expert's mean over the learner seeds both sweeps ran (same seeds, same draws)."""
    runs = runs[runs["seed"].isin(seeds)]
    return runs.groupby(["algo", "width", "expert"])["normalized"].mean()


def row(name, a, b, labels, rng):
    p = permutation_p(a, b, rng)
    out = {"quantity": name}
    for lab, x in zip(labels, (a, b)):
        out[f"{lab}_mean"], out[f"{lab}_min"], out[f"{lab}_max"] = x.mean(), x.min(), x.max()
    out["difference"] = a.mean() - b.mean()
    out["p_perm"] = p
    out[f"{labels[1]}_inside_{labels[0]}_range"] = int(((b >= a.min()) & (b <= a.max())).sum())
    out[f"{labels[1]}_experts"] = len(b)
    return out


def markdown(df, labels):
    head = f"| quantity | {labels[0]} mean [min, max] | {labels[1]} mean [min, max] | difference | p |"
    lines = [head, "|---|---|---|---|---|"]
    for _, r in df.iterrows():
        cells = [f"{r[f'{lab}_mean']:.3f} [{r[f'{lab}_min']:.3f}, {r[f'{lab}_max']:.3f}]" for lab in labels]
        lines.append(f"| {r['quantity']} | {cells[0]} | {cells[1]} | {r['difference']:+.3f} | {r['p_perm']:.3f} |")
    return "\n".join(lines)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--labels", nargs=2, required=True)
    ap.add_argument("--props", nargs=2, required=True)
    ap.add_argument("--runs", nargs=2, required=True)
    ap.add_argument("--env", default="CartPole-v1")
    ap.add_argument("--n-traj", type=int, default=10)
    ap.add_argument("--out")
    a = ap.parse_args()
    rng = np.random.default_rng(0)
    runs = [read_runs(d, a.env, a.n_traj) for d in a.runs]
    seeds = sorted(set(runs[0]["seed"]) & set(runs[1]["seed"]))
    if not seeds:
        raise SystemExit("the two sweeps share no learner seed")
    means = [per_expert_means(r, seeds) for r in runs]
    # An ensemble is the experts its sweep ran: a properties row of another expert (e.g. the
    # authors', measured beside ours) is not one of its members.
    props = []
    for path, m in zip(a.props, means):
        p = pd.read_csv(path)
        members = set(m.index.get_level_values("expert"))
        p = p[(p["temperature"] == 1.0) & p["sha256"].isin(members)]
        if len(p) != len(members):
            raise SystemExit(f"{path}: {len(p)} of the sweep's {len(members)} experts have properties")
        props.append(p)
    spread = [c for c in props[0].columns if c.startswith("spread_")]
    prop_rows = []
    for c in PROPERTIES + spread:
        if all(c in p and p[c].notna().all() for p in props):
            prop_rows.append(row(c, props[0][c].to_numpy(), props[1][c].to_numpy(), a.labels, rng))
    cell_rows = []
    for algo, width in sorted(set(means[0].index.droplevel(2)) & set(means[1].index.droplevel(2))):
        x, y = (m.loc[(algo, width)].to_numpy() for m in means)
        cell_rows.append(row(f"{algo} w{width}", x, y, a.labels, rng))
    props_df, cells_df = pd.DataFrame(prop_rows), pd.DataFrame(cell_rows)
    n0, n1 = len(props[0]), len(props[1])
    print(f"## {a.env}: {a.labels[0]} ({n0} experts) against {a.labels[1]} ({n1} experts)\n")
    print("### Properties (expert_properties.py)\n")
    print(markdown(props_df, a.labels), "\n")
    print(f"### Learner cells (N = {a.n_traj}; per-expert means over the seeds both ran: {seeds})\n")
    print(markdown(cells_df, a.labels), "\n")
    for name, df in (("properties", props_df), ("learner cells", cells_df)):
        inside = df[f"{a.labels[1]}_inside_{a.labels[0]}_range"].sum()
        total = df[f"{a.labels[1]}_experts"].sum()
        print(
            f"{name}: {int((df['p_perm'] < 0.05).sum())} of {len(df)} differ at p < 0.05 "
            f"({0.05 * len(df):.1f} expected by chance); {inside} of {total} "
            f"{a.labels[1]} values inside {a.labels[0]}'s range"
        )
    if a.out:
        os.makedirs(a.out, exist_ok=True)
        props_df.to_csv(os.path.join(a.out, "properties.csv"), index=False)
        cells_df.to_csv(os.path.join(a.out, "cells.csv"), index=False)


if __name__ == "__main__":
    main()
