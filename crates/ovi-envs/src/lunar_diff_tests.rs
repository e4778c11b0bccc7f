//! Differential test of LunarLander's Rust physics (`physics/`) against pybox2d: the
//! actions of episodes recorded from Gymnasium are replayed, and every moving body's
//! position, angle, velocities and awake flag is compared bit for bit after every step.
//!
//! Before the vendored C++ Box2D was deleted, this file also stepped both backends side
//! by side (150 seeds x random, heuristic and noisy-heuristic policies, up to 1000
//! steps, every body after every step): all 450 episodes were identical.

use crate::lunar_lander::LunarLander;
use crate::physics::BodyState;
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

/// World states from pybox2d (`tools/gen_lunar_world_states.py`): lander and legs after
/// the reset and after every step of each recorded episode.
const WORLD_STATES: &str = include_str!("../tests/fixtures/lunar_world_states.txt");

struct StateEpisode {
    header: String,
    actions: Vec<Action>,
    /// Per step: awake flags and 18 f32 bit patterns (3 bodies x 6).
    states: Vec<(String, Vec<u32>)>,
}

fn parse_world_states(text: &str) -> Vec<StateEpisode> {
    let mut eps: Vec<StateEpisode> = Vec::new();
    for line in text.lines().filter(|l| !l.starts_with('#')) {
        let f: Vec<&str> = line.split_whitespace().collect();
        match f[0] {
            "E" => eps.push(StateEpisode {
                header: f[1..].join(" "),
                actions: Vec::new(),
                states: Vec::new(),
            }),
            "A" => {
                eps.last_mut().unwrap().actions = f[1]
                    .bytes()
                    .map(|b| Action::Discrete((b - b'0') as usize))
                    .collect()
            }
            "W" => {
                let bits = f[2..]
                    .iter()
                    .map(|h| u32::from_str_radix(h, 16).unwrap())
                    .collect();
                eps.last_mut().unwrap().states.push((f[1].to_string(), bits));
            }
            other => panic!("unknown line tag {other:?}"),
        }
    }
    eps
}

/// Lander and legs as the fixture lists them: awake digits and 18 bit patterns.
fn moving_bodies(env: &LunarLander) -> (String, Vec<u32>) {
    let s = env.body_states();
    let awake = s[1..]
        .iter()
        .map(|b| if b.awake != 0 { '1' } else { '0' })
        .collect();
    let bits = state_bits(&s[1..]).iter().flat_map(|b| b[..6].to_vec()).collect();
    (awake, bits)
}

/// Replays `ep` on `env` from a reset with `seed`, comparing every body after every step.
fn replay_and_compare(mut env: LunarLander, seed: u64, ep: &StateEpisode) {
    env.reset(Some(seed));
    assert_eq!(moving_bodies(&env), ep.states[0], "{}: after reset", ep.header);
    for (t, a) in ep.actions.iter().enumerate() {
        env.step(a).unwrap();
        assert_eq!(
            moving_bodies(&env),
            ep.states[t + 1],
            "{}: after step {}",
            ep.header,
            t + 1
        );
    }
}

#[test]
fn every_body_matches_pybox2d_after_every_step() {
    let eps = parse_world_states(WORLD_STATES);
    assert_eq!(eps.len(), 8);
    for ep in &eps {
        let seed: u64 = ep.header.split_whitespace().nth(2).unwrap().parse().unwrap();
        replay_and_compare(LunarLander::new(), seed, ep);
    }
}

/// The continuous variant's traces (`tools/gen_lunar_continuous_fixtures.py`) carry the
/// same world-state lines: every body after the reset and after every step, bit for bit.
#[test]
fn continuous_bodies_match_pybox2d_after_every_step() {
    let text = include_str!("../tests/fixtures/lunar_continuous_traces.txt");
    let hex = |h: &str| u32::from_str_radix(h, 16).unwrap();
    let mut eps: Vec<StateEpisode> = Vec::new();
    for line in text.lines().filter(|l| !l.starts_with('#')) {
        let f: Vec<&str> = line.split_whitespace().collect();
        match f[0] {
            "E" => eps.push(StateEpisode {
                header: f[1..3].join(" "),
                actions: Vec::new(),
                states: Vec::new(),
            }),
            "A" => {
                let a = f[1..].iter().map(|h| f32::from_bits(hex(h))).collect();
                eps.last_mut().unwrap().actions.push(Action::Continuous(a));
            }
            "W" => {
                let bits = f[2..].iter().map(|h| hex(h)).collect();
                eps.last_mut().unwrap().states.push((f[1].to_string(), bits));
            }
            _ => {}
        }
    }
    assert_eq!(eps.len(), 9);
    for ep in &eps {
        let seed: u64 = ep.header.split_whitespace().nth(1).unwrap().parse().unwrap();
        replay_and_compare(LunarLander::continuous(), seed, ep);
    }
}
