//! Steps LunarLander-v3 with uniformly random actions on one thread and prints one JSON
//! line `{"env", "steps", "seconds", "steps_per_sec"}`. Episodes end on termination or
//! at Gymnasium's 1000-step time limit and are reset, as `bench/lunar_vs_gymnasium.py`
//! does on the Gymnasium side.
//!
//! `cargo run --release -p ovi-envs --example bench_lunar -- [STEPS] [SEED]`

use std::time::Instant;

use ovi_envs::lunar_lander::LunarLander;
use ovi_envs::{Action, Env, NpRandom};

fn main() {
    let mut args = std::env::args().skip(1);
    let steps: usize = args
        .next()
        .map(|s| s.parse().expect("STEPS must be an integer"))
        .unwrap_or(200_000);
    let seed: u64 = args
        .next()
        .map(|s| s.parse().expect("SEED must be an integer"))
        .unwrap_or(0);

    let mut env = LunarLander::new();
    let mut actions = NpRandom::from_seed(seed ^ 0x9e37_79b9);
    let start = Instant::now();
    env.reset(Some(seed));
    let mut t = 0usize;
    let mut checksum = 0.0f64;
    for _ in 0..steps {
        let a = actions.below(4) as usize;
        let s = env.step(&Action::Discrete(a)).expect("valid action");
        checksum += s.reward;
        t += 1;
        if s.terminated || t == 1000 {
            env.reset(None);
            t = 0;
        }
    }
    let secs = start.elapsed().as_secs_f64();
    // The checksum keeps the work observable; it is not part of the JSON contract.
    eprintln!("reward sum {checksum:.3}");
    println!(
        "{{\"env\": \"LunarLander-v3\", \"steps\": {steps}, \"seconds\": {secs:.6}, \"steps_per_sec\": {:.1}}}",
        steps as f64 / secs
    );
}
