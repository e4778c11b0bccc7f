//! The paper authors' SB3 1.7 experts (shared trunk, gym 0.21), read from
//! `../shared/reference/experts/` beside the workspace (never copied into the repo),
//! imported and evaluated on our environments. Skipped with a note when absent.

use ovi_expert::Expert;

#[path = "../../ovi-sb3/tests/support/reference.rs"]
mod support;
use support::reference_expert as reference;

#[test]
fn paper_cartpole_expert_scores_500() {
    let Some(p) = reference("ppo_CartPole_v1.zip") else {
        return;
    };
    let e = Expert::from_sb3(&ovi_sb3::load_sb3_zip(&p).unwrap(), "CartPole-v1", None).unwrap();
    let r = e.evaluate(100, false, 0).unwrap();
    eprintln!(
        "paper CartPole expert: {:.2} ± {:.2}",
        r.mean_return, r.std_return
    );
    assert_eq!(r.mean_return, 500.0);
}

#[test]
fn paper_acrobot_expert_scores_about_minus_77() {
    let Some(p) = reference("ppo_Acrobot_v1.zip") else {
        return;
    };
    let e = Expert::from_sb3(&ovi_sb3::load_sb3_zip(&p).unwrap(), "Acrobot-v1", None).unwrap();
    let r = e.evaluate(100, false, 0).unwrap();
    eprintln!(
        "paper Acrobot expert: {:.2} ± {:.2} (s.e. {:.2})",
        r.mean_return,
        r.std_return,
        r.std_error()
    );
    // Paper: −77.1. Allow three standard errors of our 100-episode estimate.
    assert!(
        (r.mean_return - (-77.1)).abs() <= 3.0 * r.std_error() + 0.5,
        "{r:?}"
    );
}
