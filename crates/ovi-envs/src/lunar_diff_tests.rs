//! Differential test of LunarLander's two physics backends: the Rust port in
//! `physics/` against the vendored Box2D 2.3.1 C++, stepped on the same actions, with
//! every body's position, angle, velocities and awake flag compared bit for bit after
//! every step (and the observations, rewards and termination).

use crate::lunar_lander::{heuristic, Backend, LunarLander};
use crate::physics::BodyState;
use crate::seeding::NpRandom;
use crate::{Action, Env};

fn state_bits(s: &[BodyState]) -> Vec<[u32; 7]> {
    s.iter()
        .map(|b| {
            [
                b.x.to_bits(),
                b.y.to_bits(),
                b.angle.to_bits(),
                b.vx.to_bits(),
                b.vy.to_bits(),
                b.omega.to_bits(),
                b.awake as u32,
            ]
        })
        .collect()
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Policy {
    Random,
    Heuristic,
    /// The heuristic, with a uniformly random action 30% of the time: long flights with
    /// many ground contacts, bounces and leg events.
    Noisy,
}

/// Runs one episode (up to 1000 steps) on both backends; `None` if identical, else the
/// first differing step (0 = the reset).
fn first_divergence(seed: u64, policy: Policy) -> Option<usize> {
    let mut cpp = LunarLander::with_backend(Backend::Cpp);
    let mut rust = LunarLander::with_backend(Backend::Rust);
    let mut actions = NpRandom::from_seed(seed.wrapping_add(1_000_003));
    let mut obs = cpp.reset(Some(seed));
    if rust.reset(Some(seed)) != obs || state_bits(&cpp.body_states()) != state_bits(&rust.body_states()) {
        return Some(0);
    }
    for t in 1..=1000 {
        let a = match policy {
            Policy::Random => (actions.uniform(0.0, 4.0) as usize).min(3),
            Policy::Heuristic => heuristic(&obs).unwrap(),
            Policy::Noisy => {
                let r = actions.uniform(0.0, 1.0);
                let a = (actions.uniform(0.0, 4.0) as usize).min(3);
                if r < 0.3 {
                    a
                } else {
                    heuristic(&obs).unwrap()
                }
            }
        };
        let sc = cpp.step(&Action::Discrete(a)).unwrap();
        let sr = rust.step(&Action::Discrete(a)).unwrap();
        let same_obs = sc
            .obs
            .iter()
            .map(|x| x.to_bits())
            .eq(sr.obs.iter().map(|x| x.to_bits()));
        if !same_obs
            || sc.reward.to_bits() != sr.reward.to_bits()
            || sc.terminated != sr.terminated
            || state_bits(&cpp.body_states()) != state_bits(&rust.body_states())
        {
            return Some(t);
        }
        if sc.terminated {
            return None;
        }
        obs = sc.obs;
    }
    None
}

#[test]
fn rust_physics_matches_cpp_bit_for_bit() {
    let mut mismatches = Vec::new();
    let n = 150;
    let policies = [Policy::Random, Policy::Heuristic, Policy::Noisy];
    for seed in 0..n {
        for policy in policies {
            if let Some(t) = first_divergence(seed, policy) {
                mismatches.push((seed, policy, t));
            }
        }
    }
    let total = policies.len() * n as usize;
    assert!(
        mismatches.is_empty(),
        "{} of {total} episodes diverge (seed, policy, first step): {mismatches:?}",
        mismatches.len()
    );
}
