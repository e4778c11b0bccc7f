//! Parity with the real Gymnasium 1.4: replays the golden traces written by
//! `tools/gen_gym_fixtures.py` (committed under `tests/fixtures/`).
//!
//! - First observations after every reset: bit-identical `f32`.
//! - Every step: observations within 1e-6, identical rewards, `terminated`, `truncated`.
//! - Controller-driven traces: our mirror of the Python heuristic picks the same actions.
//! - Statistical check (as envpool does): a fixed heuristic's mean return over many seeds
//!   matches Gymnasium's within its standard error (same seeds), and within three combined
//!   standard errors on a disjoint set of seeds.

use ovi_envs::{make_with, Action, Env};
use serde_json::Value;

fn load(name: &str) -> Value {
    let path = format!("{}/tests/fixtures/{name}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{path}: {e}"))
}

fn bits_to_f32(v: &Value) -> Vec<f32> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|b| f32::from_bits(b.as_u64().unwrap() as u32))
        .collect()
}

fn f32_bits(v: &[f32]) -> Vec<u32> {
    v.iter().map(|x| x.to_bits()).collect()
}

// ---- mirrors of the Python heuristics in tools/gen_gym_fixtures.py --------------------
fn cartpole_ctrl(o: &[f32]) -> f64 {
    if o[2] as f64 + 0.5 * o[3] as f64 > 0.0 {
        1.0
    } else {
        0.0
    }
}
fn cartpole_stat(o: &[f32]) -> f64 {
    if o[2] as f64 > 0.0 {
        1.0
    } else {
        0.0
    }
}
fn acrobot_ctrl(o: &[f32]) -> f64 {
    if o[4] as f64 + 0.5 * o[5] as f64 > 0.0 {
        2.0
    } else {
        0.0
    }
}
fn mountaincar_ctrl(o: &[f32]) -> f64 {
    if o[1] as f64 >= 0.0 {
        2.0
    } else {
        0.0
    }
}
fn pendulum_ctrl(o: &[f32]) -> f64 {
    let (c, s, thdot) = (o[0] as f64, o[1] as f64, o[2] as f64);
    let th = s.atan2(c);
    let u = if c > 0.85 {
        -(8.0 * th + 2.0 * thdot)
    } else {
        let e = 0.5 * thdot * thdot - 15.0 * (1.0 - c);
        let sg = if thdot >= 0.0 { 1.0 } else { -1.0 };
        if e < 0.0 {
            2.0 * sg
        } else {
            -0.5 * sg
        }
    };
    u.clamp(-2.0, 2.0)
}
fn pendulum_disc_ctrl(o: &[f32]) -> f64 {
    let n = 11.0;
    let u = pendulum_ctrl(o);
    ((u + 2.0) / (4.0 / (n - 1.0)) + 0.5).floor().clamp(0.0, n - 1.0)
}

fn policy(name: &str) -> fn(&[f32]) -> f64 {
    match name {
        "cartpole_ctrl" => cartpole_ctrl,
        "cartpole_stat" => cartpole_stat,
        "acrobot_ctrl" => acrobot_ctrl,
        "mountaincar_ctrl" => mountaincar_ctrl,
        "pendulum_ctrl" => pendulum_ctrl,
        "pendulum_disc_ctrl" => pendulum_disc_ctrl,
        other => panic!("unknown policy {other}"),
    }
}

fn to_action(env: &dyn Env, a: f64) -> Action {
    match env.action_space() {
        ovi_envs::Space::Discrete(_) => Action::Discrete(a as usize),
        ovi_envs::Space::Box { .. } => Action::Continuous(vec![a as f32]),
    }
}

fn check_file(name: &str) {
    let doc = load(name);
    let id = doc["env"].as_str().unwrap();
    let disc = doc["discretize"].as_u64().map(|n| n as usize);
    let mut n_steps = 0usize;
    let mut max_err = 0f32;
    for (ti, trace) in doc["traces"].as_array().unwrap().iter().enumerate() {
        let pname = trace["policy"].as_str().unwrap();
        let mut env = make_with(id, disc).unwrap();
        for (ei, ep) in trace["episodes"].as_array().unwrap().iter().enumerate() {
            let ctx = format!("{name} trace {ti} ({pname}) episode {ei}");
            let seed = ep["seed"].as_u64();
            let obs = env.reset(seed);
            let want0 = bits_to_f32(&ep["obs"][0]);
            assert_eq!(f32_bits(&obs), f32_bits(&want0), "{ctx}: first observation");
            let mut prev = obs;
            let actions = ep["actions"].as_array().unwrap();
            for (k, a) in actions.iter().enumerate() {
                let a = a.as_f64().unwrap();
                if pname != "random" {
                    assert_eq!(policy(pname)(&prev), a, "{ctx} step {k}: controller action");
                }
                let s = env
                    .step(&to_action(env.as_ref(), a))
                    .unwrap_or_else(|e| panic!("{ctx} step {k}: {e}"));
                let want = bits_to_f32(&ep["obs"][k + 1]);
                for (x, y) in s.obs.iter().zip(&want) {
                    let err = (x - y).abs();
                    max_err = max_err.max(err);
                    assert!(err <= 1e-6, "{ctx} step {k}: obs {:?} vs gym {:?}", s.obs, want);
                }
                assert_eq!(
                    s.reward,
                    ep["rewards"][k].as_f64().unwrap(),
                    "{ctx} step {k}: reward"
                );
                assert_eq!(
                    s.terminated as u64,
                    ep["terminated"][k].as_u64().unwrap(),
                    "{ctx} step {k}: terminated"
                );
                assert_eq!(
                    s.truncated as u64,
                    ep["truncated"][k].as_u64().unwrap(),
                    "{ctx} step {k}: truncated"
                );
                prev = s.obs;
                n_steps += 1;
            }
            // The episode ended; stepping again is an error, not a panic.
            assert!(
                env.step(&to_action(env.as_ref(), 0.0)).is_err(),
                "{ctx}: step after end"
            );
        }
    }
    eprintln!("{name}: {n_steps} steps match Gymnasium, max |obs error| {max_err:e}");
}

#[test]
fn cartpole_matches_gymnasium() {
    check_file("classic_CartPole-v1.json");
}

#[test]
fn acrobot_matches_gymnasium() {
    check_file("classic_Acrobot-v1.json");
}

#[test]
fn mountain_car_matches_gymnasium() {
    check_file("classic_MountainCar-v0.json");
}

#[test]
fn pendulum_continuous_matches_gymnasium() {
    check_file("classic_Pendulum-v1.json");
}

#[test]
fn pendulum_discretized_matches_gymnasium() {
    check_file("classic_Pendulum-v1_d11.json");
}

fn episode_return(env: &mut dyn Env, seed: u64, pol: fn(&[f32]) -> f64) -> f64 {
    let mut obs = env.reset(Some(seed));
    let mut ret = 0.0;
    loop {
        let s = env.step(&to_action(env, pol(&obs))).unwrap();
        ret += s.reward;
        if s.terminated || s.truncated {
            return ret;
        }
        obs = s.obs;
    }
}

fn mean_se(r: &[f64]) -> (f64, f64) {
    let n = r.len() as f64;
    let m = r.iter().sum::<f64>() / n;
    let var = r.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1.0);
    (m, (var / n).sqrt())
}

#[test]
fn heuristic_mean_returns_match_gymnasium() {
    for name in [
        "classic_CartPole-v1.json",
        "classic_Acrobot-v1.json",
        "classic_MountainCar-v0.json",
        "classic_Pendulum-v1.json",
        "classic_Pendulum-v1_d11.json",
    ] {
        let doc = load(name);
        let id = doc["env"].as_str().unwrap();
        let disc = doc["discretize"].as_u64().map(|n| n as usize);
        let st = &doc["stat"];
        let pol = policy(st["policy"].as_str().unwrap());
        let (lo, hi) = (st["seeds"][0].as_u64().unwrap(), st["seeds"][1].as_u64().unwrap());
        let (gym_mean, gym_se) = (st["mean"].as_f64().unwrap(), st["se"].as_f64().unwrap());
        let mut env = make_with(id, disc).unwrap();
        let same: Vec<f64> = (lo..hi).map(|s| episode_return(env.as_mut(), s, pol)).collect();
        let (m, _) = mean_se(&same);
        assert!(
            (m - gym_mean).abs() <= gym_se,
            "{name}: same seeds mean {m} vs gym {gym_mean} ± {gym_se}"
        );
        // Disjoint seeds: an independent sample of the same return distribution.
        let other: Vec<f64> = (10_000 + lo..10_000 + hi)
            .map(|s| episode_return(env.as_mut(), s, pol))
            .collect();
        let (m2, se2) = mean_se(&other);
        let tol = 3.0 * (gym_se * gym_se + se2 * se2).sqrt();
        assert!(
            (m2 - gym_mean).abs() <= tol,
            "{name}: disjoint seeds mean {m2} ± {se2} vs gym {gym_mean} ± {gym_se}"
        );
        eprintln!("{name}: gym {gym_mean:.3} ± {gym_se:.3}; ours same seeds {m:.3}, disjoint seeds {m2:.3} ± {se2:.3}");
    }
}

#[test]
fn vec_env_same_step_matches_gymnasium_sync_vector_env() {
    let doc = load("vec_cartpole_same_step.json");
    let n = doc["num_envs"].as_u64().unwrap() as usize;
    let mut venv = ovi_envs::VecEnv::new(doc["env"].as_str().unwrap(), None, n).unwrap();
    let obs = venv.reset(doc["seed"].as_u64());
    let want: Vec<u32> = doc["reset_obs"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|o| f32_bits(&bits_to_f32(o)))
        .collect();
    assert_eq!(
        f32_bits(&obs),
        want,
        "vector reset observations (env i seeded with seed + i)"
    );
    for (k, st) in doc["steps"].as_array().unwrap().iter().enumerate() {
        let acts: Vec<usize> = st["actions"]
            .as_array()
            .unwrap()
            .iter()
            .map(|a| a.as_u64().unwrap() as usize)
            .collect();
        let out = venv.step_discrete(&acts).unwrap();
        for i in 0..n {
            let want = bits_to_f32(&st["obs"][i]);
            let got = &out.obs[i * 4..(i + 1) * 4];
            for (x, y) in got.iter().zip(&want) {
                assert!((x - y).abs() <= 1e-6, "step {k} env {i}: {got:?} vs {want:?}");
            }
            assert_eq!(out.rewards[i], st["rewards"][i].as_f64().unwrap());
            assert_eq!(
                out.terminated[i] as u64,
                st["terminated"][i].as_u64().unwrap(),
                "step {k} env {i}"
            );
            assert_eq!(
                out.truncated[i] as u64,
                st["truncated"][i].as_u64().unwrap(),
                "step {k} env {i}"
            );
            match (&out.final_obs[i], st["final_obs"][i].is_null()) {
                (None, true) => {}
                (Some(f), false) => {
                    let want = bits_to_f32(&st["final_obs"][i]);
                    for (x, y) in f.iter().zip(&want) {
                        assert!((x - y).abs() <= 1e-6, "step {k} env {i} final obs");
                    }
                }
                (got, _) => panic!("step {k} env {i}: final_obs {got:?} vs {}", st["final_obs"][i]),
            }
        }
    }
}

// ---- parity sweep: 400 seeds per environment, splitmix64 actions ----------------------
fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

fn sweep_action(env: &dyn Env, seed: u64, t: u64) -> Action {
    let x = splitmix64((seed << 20) ^ t);
    match env.action_space() {
        ovi_envs::Space::Discrete(n) => Action::Discrete((x % n as u64) as usize),
        ovi_envs::Space::Box { .. } => {
            Action::Continuous(vec![((x >> 11) as f64 * 2f64.powi(-53) * 5.0 - 2.5) as f32])
        }
    }
}

/// Every sweep episode: same length, same return (summed in the same order), same
/// terminated/truncated, final observation within 1e-6.
#[test]
fn parity_sweep_over_many_seeds() {
    for name in [
        "classic_CartPole-v1.json",
        "classic_Acrobot-v1.json",
        "classic_MountainCar-v0.json",
        "classic_Pendulum-v1.json",
        "classic_Pendulum-v1_d11.json",
    ] {
        let doc = load(name);
        let id = doc["env"].as_str().unwrap();
        let disc = doc["discretize"].as_u64().map(|n| n as usize);
        let mut env = make_with(id, disc).unwrap();
        let rows = doc["sweep"].as_array().unwrap();
        let mut steps = 0;
        for row in rows {
            let seed = row[0].as_u64().unwrap();
            env.reset(Some(seed));
            let (mut ret, mut t) = (0.0f64, 0u64);
            let last = loop {
                let s = env.step(&sweep_action(env.as_ref(), seed, t)).unwrap();
                ret += s.reward;
                t += 1;
                if s.terminated || s.truncated {
                    break s;
                }
            };
            steps += t;
            let ctx = format!("{name} sweep seed {seed}");
            assert_eq!(t, row[1].as_u64().unwrap(), "{ctx}: length");
            assert_eq!(ret, row[2].as_f64().unwrap(), "{ctx}: return");
            assert_eq!(
                last.terminated as u64,
                row[3].as_u64().unwrap(),
                "{ctx}: terminated"
            );
            assert_eq!(
                last.truncated as u64,
                row[4].as_u64().unwrap(),
                "{ctx}: truncated"
            );
            for (k, x) in last.obs.iter().enumerate() {
                let y = f32::from_bits(row[5 + k].as_u64().unwrap() as u32);
                assert!((x - y).abs() <= 1e-6, "{ctx}: final obs {:?}", last.obs);
            }
        }
        eprintln!("{name}: sweep of {} episodes ({steps} steps) matches", rows.len());
    }
}
