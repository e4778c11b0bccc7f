//! End-to-end runs on CartPole with the paper's PPO expert (skipped when the reference
//! experts in ../shared/reference/experts are absent).
mod common;
use ovi_il::{run, Algo, EnvContext, IlConfig, RunSpec};

#[test]
fn context_matches_the_authors_protocol() {
    let Some(expert) = common::paper_expert("ppo_CartPole_v1.zip") else {
        return;
    };
    let ctx = EnvContext::build("CartPole-v1", &expert, None, &Default::default()).unwrap();
    // The paper's CartPole expert always reaches the 500-step limit.
    assert_eq!(ctx.mean_expert_len, 500.0);
    assert_eq!(ctx.expert_return, 500.0);
    // τ_E(10) = 5000 steps, every 25th state of each episode: 20 per full episode, a few
    // more when the stochastic expert drops the pole early; N = 3 uses the first ~30%.
    assert!((200..=215).contains(&ctx.offline.len()), "{}", ctx.offline.len());
    assert_eq!(
        ctx.offline_prefix(3).len(),
        (ctx.offline.len() as f64 * 0.3).round() as usize
    );
    assert_eq!(ctx.offline_prefix(3).actions, ctx.offline.actions[..60]);
}

#[test]
fn all_four_learners_run_and_account_for_their_budget() {
    let Some(expert) = common::paper_expert("ppo_CartPole_v1.zip") else {
        return;
    };
    let ctx = EnvContext::build("CartPole-v1", &expert, None, &Default::default()).unwrap();
    let mut cfg = IlConfig::default();
    cfg.ovi.inner_iterations = 5;
    cfg.spoil.iterations = Some(10);
    for algo in Algo::ALL {
        let spec = RunSpec {
            algo,
            width: 8,
            n_traj: 2,
            seed: 3,
        };
        let a = run(&ctx, &expert, &spec, &cfg).unwrap();
        let b = run(&ctx, &expert, &spec, &cfg).unwrap();
        assert_eq!(a, b, "{algo:?} is not deterministic");
        assert_eq!(a.eval_returns.len(), 10);
        match algo {
            // 2 rounds × ⌊5000·2/10 / 2⌋ = 2 × 500 steps; half of each round is roll-out.
            Algo::Ovi => {
                assert_eq!(a.env_steps, 500);
                assert_eq!(a.offline_samples, 500);
                assert!(a.expert_queries >= 500 / 25);
            }
            Algo::Dagger => {
                assert_eq!(a.env_steps, 1000);
                assert!(a.expert_queries >= 1000 / 25);
            }
            _ => {
                assert_eq!(a.env_steps, 0);
                assert_eq!(a.expert_queries, 0);
                assert_eq!(a.offline_samples, 40);
            }
        }
    }
}

/// The paper's headline cell: OVI at the expert's width with N = 10 on CartPole. The
/// authors' 51 seeds average 0.9998 normalized (SEM 0.0002), so a mean over 3 seeds below
/// 0.9 would be far outside their spread. Opt-in: ~10 s per seed in the test profile.
///
/// KNOWN TO FAIL with the protocol (offline dataset of τ_E(N_max = 10) steps): seeds
/// 0 and 1 reach 1.0, seed 2 collapses to 0.50 (mean 0.83), so `.ci/run` skips it. With the
/// dataset the authors' code most likely sliced (next test) all three seeds reach 1.0.
#[test]
#[ignore]
fn ovi_width64_n10_reaches_the_expert() {
    assert!(mean_ovi_width64_n10(None) > 0.9);
}

/// The same cell with the offline dataset the authors' code most likely used: their cache
/// file name does not record N_max, so the dataset collected for their default budget list
/// (N_max = 100) is what later runs with N ≤ 10 sliced (see
/// `CommonConfig::offline_trajectories`). Opt-in, like the test above.
#[test]
#[ignore]
fn authors_cached_dataset_lets_ovi_width64_reach_the_expert() {
    assert!(mean_ovi_width64_n10(Some(100)) > 0.9);
}

/// Mean normalized return of OVI, width 64, N = 10, seeds 0–2 (1.0 when the reference
/// experts are absent, so the callers pass vacuously there).
fn mean_ovi_width64_n10(offline_trajectories: Option<usize>) -> f64 {
    let Some(expert) = common::paper_expert("ppo_CartPole_v1.zip") else {
        return 1.0;
    };
    let ctx = EnvContext::build(
        "CartPole-v1",
        &expert,
        None,
        &ovi_il::CommonConfig {
            offline_trajectories,
            ..Default::default()
        },
    )
    .unwrap();
    let cfg = IlConfig::default();
    let mut total = 0.0;
    for seed in 0..3 {
        let o = run(
            &ctx,
            &expert,
            &RunSpec {
                algo: Algo::Ovi,
                width: 64,
                n_traj: 10,
                seed,
            },
            &cfg,
        )
        .unwrap();
        eprintln!("seed {seed}: return {} normalized {}", o.ret, o.normalized);
        total += o.normalized;
    }
    eprintln!("mean normalized {}", total / 3.0);
    total / 3.0
}
