//! The experts compiled in from `assets/experts/`.
//!
//! Fast: every shipped file loads and carries its metadata. Slow (`#[ignore]`, run with
//! `cargo test --release -p ovi-expert --test shipped -- --ignored`): 100 deterministic
//! episodes each reach the paper's expert returns (CartPole 500, Acrobot −77.1,
//! LunarLander 270, Pendulum-11 −176.6), within one standard error where exact equality
//! is impossible.

use ovi_expert::{shipped_ids, Expert, ExpertKind};

#[test]
fn shipped_experts_load_with_metadata() {
    assert!(!shipped_ids().is_empty());
    for id in shipped_ids() {
        let e = Expert::shipped(id).unwrap();
        assert_eq!(e.env_id, id);
        for k in [
            "format",
            "kind",
            "env_id",
            "activation",
            "command",
            "training_config",
            "eval_mean_return",
            "eval_std_return",
            "eval_episodes",
            "source",
        ] {
            assert!(e.metadata.contains_key(k), "{id}: no `{k}`");
        }
        assert!(e.metadata["command"].starts_with("ovi expert train"), "{id}");
        assert_eq!(e.policy.sizes()[1..e.policy.sizes().len() - 1], [64, 64], "{id}");
        assert_eq!(e.kind == ExpertKind::Dqn, id == "Pendulum-v1", "{id}");
    }
    // CartPole: a few deterministic episodes already show the expert balances.
    let r = Expert::shipped("CartPole-v1")
        .unwrap()
        .evaluate(3, false, 123)
        .unwrap();
    assert_eq!(r.mean_return, 500.0);
    // The label-noise statistic is a probability between uniform (1/2) and deterministic;
    // this PPO expert is stochastic (0.77 measured), so strictly inside.
    assert!(
        r.mean_top_prob > 0.5 && r.mean_top_prob < 1.0,
        "{}",
        r.mean_top_prob
    );
}

#[test]
#[ignore]
fn shipped_experts_reach_paper_returns() {
    let targets = [
        ("CartPole-v1", 500.0),
        ("Acrobot-v1", -77.1),
        ("LunarLander-v3", 270.0),
        ("Pendulum-v1", -176.6),
    ];
    let mut failures = vec![];
    for (id, target) in targets {
        let e = match Expert::shipped(id) {
            Ok(e) => e,
            Err(err) => {
                failures.push(format!("{id}: {err}"));
                continue;
            }
        };
        let r = e.evaluate(100, false, 0).unwrap();
        eprintln!(
            "{id}: {:.2} ± {:.2} (s.e. {:.2}) over {} episodes; target {target}",
            r.mean_return,
            r.std_return,
            r.std_error(),
            r.episodes
        );
        if r.mean_return < target - r.std_error() {
            failures.push(format!(
                "{id}: {:.2} < {target} − s.e. {:.2}",
                r.mean_return,
                r.std_error()
            ));
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}
