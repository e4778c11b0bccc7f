"""Which expert property predicts the offline baselines' returns (issue 26)?

Joins the per-expert table of `expert_properties.py` with a sweep over the same experts (its
records name each run's expert by content hash) and correlates every property with each
expert's mean normalized return per learner, over the experts of the table (Pearson and
Spearman, and a permutation p-value for Spearman's rho: the share of 20,000 shuffles of the
returns with |rho| at least as large).

Usage:
    python bench/experiments/which_expert.py --props props.csv --runs DIR [--width 64] \
        [--algos spoil bc ovi dagger] [--out corr.csv]
Prints a markdown table per learner (properties by |Spearman rho|), and the per-expert means.
"""

import argparse

import numpy as np
import pandas as pd

PROPERTIES = [
    "sampled_return", "top_prob", "entropy", "agree_others", "agree_authors", "bc_loss",
    "bc_label_acc", "c_inf_lb_spoil", "c_inf_lb_bc", "uncovered_spoil", "uncovered_bc",
]


def ranks(x):
    return pd.Series(x).rank().to_numpy()


def spearman(x, y):
    return float(np.corrcoef(ranks(x), ranks(y))[0, 1])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--props", required=True)
    ap.add_argument("--runs", required=True, help="a sweep's results directory")
    ap.add_argument("--width", type=int, default=64)
    ap.add_argument("--n-traj", type=int, default=10)
    ap.add_argument("--algos", nargs="+", default=["spoil", "bc", "ovi", "dagger"])
    ap.add_argument("--temperature", type=float, default=1.0)
    ap.add_argument("--out")
    a = ap.parse_args()
    props = pd.read_csv(a.props)
    props = props[props["temperature"] == a.temperature].copy()
    import ovi  # the records as `ovi report` reads them (shards deduplicated, torn lines noted)

    runs = ovi.read_runs(a.runs)
    runs = runs[(runs["width"] == a.width) & (runs["n_traj"] == a.n_traj)]
    means = runs.groupby(["expert", "algo"])["normalized"].mean().unstack()
    joined = props.set_index("sha256").join(means, how="inner")
    print(f"{len(joined)} experts with both properties and runs (width {a.width}, N {a.n_traj})\n")
    spread = [c for c in joined.columns if c.startswith("spread_")]
    cols = [c for c in PROPERTIES + spread if c in joined and joined[c].notna().all() and joined[c].std() > 0]
    rng = np.random.default_rng(0)
    out = []
    for algo in a.algos:
        if algo not in joined:
            continue
        y = joined[algo].to_numpy()
        print(f"### {algo}: mean {y.mean():.3f}, range {y.min():.3f}–{y.max():.3f} over experts\n")
        print("| property | Pearson r | Spearman ρ | permutation p |\n|---|---|---|---|")
        res = []
        for c in cols:
            x = joined[c].to_numpy()
            rho = spearman(x, y)
            perm = np.array([spearman(x, rng.permutation(y)) for _ in range(20000)])
            p = float((np.abs(perm) >= abs(rho) - 1e-12).mean())
            r = float(np.corrcoef(x, y)[0, 1])
            res.append((c, r, rho, p))
            out.append({"algo": algo, "property": c, "pearson": r, "spearman": rho, "p_perm": p, "experts": len(y)})
        for c, r, rho, p in sorted(res, key=lambda t: -abs(t[2])):
            print(f"| {c} | {r:+.2f} | {rho:+.2f} | {p:.3f} |")
        print()
    if a.out:
        pd.DataFrame(out).to_csv(a.out, index=False)
    show = ["expert"] + [c for c in ["top_prob", "entropy", "bc_loss", "spread_0", "c_inf_lb_spoil"] if c in joined] + [x for x in a.algos if x in joined]
    try:
        print(joined[show].round(3).to_markdown())
    except ImportError:  # pandas' markdown needs the optional `tabulate`
        print(joined[show].round(3).to_string())


if __name__ == "__main__":
    main()
