//! LunarLander-v3 parity against golden traces from Gymnasium 1.4 (see
//! `tools/gen_lunar_fixtures.py` for how they were made and what each line means).

use ovi_envs::lunar_lander::{heuristic, LunarLander};
use ovi_envs::{Action, Env};

const TRACES: &str = include_str!("fixtures/lunar_traces.txt");
const SWEEP: &str = include_str!("fixtures/lunar_sweep.txt");
const HEURISTIC: &str = include_str!("fixtures/lunar_heuristic.txt");
/// gym.make's TimeLimit for LunarLander-v3.
const MAX_STEPS: usize = 1000;

#[derive(Debug)]
struct Episode {
    policy: String,
    seed: u64,
    steps: usize,
    terminated: bool,
    truncated: bool,
    /// 1-based step of the first ground contact (leg or body), or None.
    first_contact: Option<usize>,
    ret: f64,
    actions: Vec<usize>,
    obs: Vec<Vec<f32>>,
    rewards: Vec<f64>,
}

fn f32s(fields: &[&str]) -> Vec<f32> {
    fields
        .iter()
        .map(|h| f32::from_bits(u32::from_str_radix(h, 16).unwrap()))
        .collect()
}

fn f64_hex(h: &str) -> f64 {
    f64::from_bits(u64::from_str_radix(h, 16).unwrap())
}

fn parse(text: &str) -> Vec<Episode> {
    let mut eps: Vec<Episode> = Vec::new();
    for line in text.lines().filter(|l| !l.starts_with('#')) {
        let f: Vec<&str> = line.split_whitespace().collect();
        match f[0] {
            "E" => {
                let fc: i64 = f[6].parse().unwrap();
                eps.push(Episode {
                    policy: f[1].to_string(),
                    seed: f[2].parse().unwrap(),
                    steps: f[3].parse().unwrap(),
                    terminated: f[4] == "1",
                    truncated: f[5] == "1",
                    first_contact: (fc >= 0).then_some(fc as usize),
                    ret: f64_hex(f[7]),
                    actions: Vec::new(),
                    obs: Vec::new(),
                    rewards: Vec::new(),
                })
            }
            "A" => {
                let ep = eps.last_mut().unwrap();
                ep.actions = f[1].bytes().map(|b| (b - b'0') as usize).collect();
            }
            "O" | "F" => eps.last_mut().unwrap().obs.push(f32s(&f[1..])),
            "R" => eps.last_mut().unwrap().rewards.push(f64_hex(f[1])),
            other => panic!("unknown fixture line tag {other:?}"),
        }
    }
    for ep in &eps {
        assert_eq!(ep.actions.len(), ep.steps, "{} {}", ep.policy, ep.seed);
    }
    eps
}

fn bits(v: &[f32]) -> Vec<u32> {
    v.iter().map(|x| x.to_bits()).collect()
}

fn max_abs_diff(a: &[f32], b: &[f32]) -> f32 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f32::max)
}

/// Replays `ep.actions` open-loop; returns (observations, rewards, end step, terminated).
fn replay(ep: &Episode) -> (Vec<Vec<f32>>, Vec<f64>, usize, bool) {
    let mut env = LunarLander::new();
    let mut obs = vec![env.reset(Some(ep.seed))];
    let mut rewards = Vec::new();
    for (t, &a) in ep.actions.iter().enumerate() {
        let s = env.step(&Action::Discrete(a)).unwrap();
        obs.push(s.obs);
        rewards.push(s.reward);
        if s.terminated {
            return (obs, rewards, t + 1, true);
        }
        if t + 1 == MAX_STEPS {
            break;
        }
    }
    (obs, rewards, ep.actions.len(), false)
}

#[test]
fn first_observation_is_bit_identical() {
    let eps: Vec<Episode> = parse(TRACES).into_iter().chain(parse(SWEEP)).collect();
    assert!(eps.len() > 300);
    for ep in &eps {
        let mut env = LunarLander::new();
        let obs = env.reset(Some(ep.seed));
        assert_eq!(bits(&obs), bits(&ep.obs[0]), "{} seed {}", ep.policy, ep.seed);
    }
}

#[test]
fn trajectories_match_gymnasium_until_first_ground_contact() {
    let eps = parse(TRACES);
    let mut identical_after_contact = 0usize;
    let mut fully_identical = 0usize;
    for ep in &eps {
        let (obs, rewards, _, _) = replay(ep);
        let contact = ep.first_contact.unwrap_or(ep.steps);
        let diverge = (0..obs.len().min(ep.obs.len()))
            .find(|&t| bits(&obs[t]) != bits(&ep.obs[t]))
            .unwrap_or(obs.len().min(ep.obs.len()));
        if diverge == ep.obs.len() && obs.len() == ep.obs.len() {
            fully_identical += 1;
        }
        eprintln!(
            "{} seed {}: {} steps, first contact at {contact}, bit-identical obs 0..{diverge}",
            ep.policy, ep.seed, ep.steps
        );
        // Observations 0..contact come from contact-free flight: they must match.
        assert!(obs.len() >= contact, "{} seed {} ended early", ep.policy, ep.seed);
        for (t, (ours, gym)) in obs.iter().zip(&ep.obs).enumerate().take(contact) {
            let d = max_abs_diff(ours, gym);
            assert!(
                d <= 1e-6,
                "{} seed {} obs {t}: ours {ours:?} gymnasium {gym:?}",
                ep.policy,
                ep.seed,
            );
            assert_eq!(bits(ours), bits(gym), "{} seed {} obs {t}", ep.policy, ep.seed);
        }
        // Rewards match for as long as the trajectories do (beyond contact too).
        for t in 0..rewards.len().min(ep.rewards.len()) {
            if bits(&obs[t + 1]) != bits(&ep.obs[t + 1]) || bits(&obs[t]) != bits(&ep.obs[t]) {
                break;
            }
            assert!(
                (rewards[t] - ep.rewards[t]).abs() <= 1e-9,
                "{} seed {} reward {t}: ours {} gymnasium {}",
                ep.policy,
                ep.seed,
                rewards[t],
                ep.rewards[t]
            );
            if t + 1 >= contact {
                identical_after_contact += 1;
            }
        }
    }
    eprintln!(
        "{fully_identical} of {} traces bit-identical to the end; \
         {identical_after_contact} identical steps after first contact",
        eps.len()
    );
    // With the vendored Box2D patched to round like pybox2d's (box2d/README.md), whole
    // trajectories match, not just the contact-free part that the issue requires.
    assert_eq!(fully_identical, eps.len(), "traces that diverge after contact");
}

#[test]
fn heuristic_port_chooses_gymnasiums_actions() {
    let eps = parse(TRACES);
    let mut n = 0;
    for ep in eps.iter().filter(|e| e.policy == "heuristic") {
        for t in 0..ep.steps {
            assert_eq!(
                heuristic(&ep.obs[t]).unwrap(),
                ep.actions[t],
                "seed {} step {t} obs {:?}",
                ep.seed,
                ep.obs[t]
            );
            n += 1;
        }
    }
    assert!(n > 500);
}

#[test]
fn episodes_terminate_on_the_same_step() {
    let eps = parse(SWEEP);
    let mut same = 0;
    let mut mismatches = Vec::new();
    for ep in &eps {
        let (_, _, end, terminated) = replay(ep);
        let want_terminated = ep.terminated && !ep.truncated;
        if end == ep.steps && terminated == want_terminated {
            same += 1;
        } else {
            mismatches.push(format!(
                "{} seed {}: gymnasium ends at {} (terminated {}), ours at {end} (terminated {terminated})",
                ep.policy, ep.seed, ep.steps, want_terminated
            ));
        }
    }
    eprintln!(
        "same end step in {same} of {} episodes; mismatches: {mismatches:#?}",
        eps.len()
    );
    assert!(
        same * 100 >= eps.len() * 95,
        "only {same} of {} episodes end on Gymnasium's step",
        eps.len()
    );
}

/// Closed-loop heuristic over the same seeds as Gymnasium's: means must agree within
/// Gymnasium's standard error. About 200k steps, so ignored by default:
/// `cargo test -p ovi-envs --test lunar_parity -- --ignored`.
#[test]
#[ignore]
fn heuristic_mean_return_matches_gymnasium() {
    let line = HEURISTIC.lines().find(|l| !l.starts_with('#')).unwrap();
    let f: Vec<&str> = line.split_whitespace().collect();
    let n: u64 = f[0].parse().unwrap();
    let (mean_py, se_py): (f64, f64) = (f[1].parse().unwrap(), f[2].parse().unwrap());
    let mut rets = Vec::new();
    let mut env = LunarLander::new();
    for seed in 0..n {
        let mut obs = env.reset(Some(seed));
        let mut total = 0.0;
        for _ in 0..MAX_STEPS {
            let s = env.step(&Action::Discrete(heuristic(&obs).unwrap())).unwrap();
            total += s.reward;
            obs = s.obs;
            if s.terminated {
                break;
            }
        }
        rets.push(total);
    }
    let mean = rets.iter().sum::<f64>() / n as f64;
    let var = rets.iter().map(|r| (r - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
    let se = (var / n as f64).sqrt();
    eprintln!("heuristic over {n} seeds: ours {mean:.3} ± {se:.3}, gymnasium {mean_py:.3} ± {se_py:.3}");
    assert!(
        (mean - mean_py).abs() <= se_py,
        "ours {mean}, gymnasium {mean_py} ± {se_py}"
    );
}

#[test]
fn returns_in_traces_are_consistent() {
    // Guards the fixture parser: the recorded return is the sum of the recorded rewards.
    for ep in parse(TRACES) {
        let s: f64 = ep.rewards.iter().sum();
        assert!((s - ep.ret).abs() < 1e-9, "{} {}", ep.policy, ep.seed);
    }
}

#[test]
fn registry_applies_the_1000_step_time_limit() {
    // A sweep episode that Gymnasium truncated at 1000 steps, replayed through make().
    let eps = parse(SWEEP);
    let ep = eps
        .iter()
        .find(|e| e.truncated && e.steps == MAX_STEPS)
        .expect("the sweep has a truncated episode");
    let mut env = ovi_envs::make("LunarLander-v3").unwrap();
    assert_eq!(env.id(), "LunarLander-v3");
    assert_eq!(bits(&env.reset(Some(ep.seed))), bits(&ep.obs[0]));
    for (t, &a) in ep.actions.iter().enumerate() {
        let s = env.step(&Action::Discrete(a)).unwrap();
        assert!(!s.terminated, "terminated at step {}", t + 1);
        assert_eq!(s.truncated, t + 1 == MAX_STEPS, "step {}", t + 1);
    }
    assert!(env.step(&Action::Discrete(0)).is_err());
}

#[test]
fn cli_replay_reproduces_a_gymnasium_trace() {
    // `ovi env replay --env LunarLander-v3` goes through commands::replay: its JSON lines
    // must carry Gymnasium's observations and rewards, and stop at termination.
    let eps = parse(TRACES);
    let ep = &eps[0];
    let actions: String = ep.actions.iter().map(|a| format!("{a}\n")).collect();
    let lines = ovi_envs::commands::replay("LunarLander-v3", None, ep.seed, &actions).unwrap();
    assert_eq!(lines.len(), ep.steps + 1);
    for (t, line) in lines.iter().enumerate() {
        let v: serde_json::Value = serde_json::from_str(line).unwrap();
        let obs: Vec<f32> = v["obs"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap() as f32)
            .collect();
        assert_eq!(bits(&obs), bits(&ep.obs[t]), "line {t}");
        if t > 0 {
            // Parse the reward text with Rust's correctly rounded parser: serde_json's
            // default float parsing may be off by an ulp, the printed digits are not.
            let raw = line.split("\"reward\":").nth(1).unwrap();
            let raw = raw.split(',').next().unwrap();
            let reward: f64 = raw.trim().parse().unwrap();
            assert_eq!(reward.to_bits(), ep.rewards[t - 1].to_bits(), "line {t}");
        }
    }
    // An action past the end, or out of range, is an error naming the line.
    let past_end = format!("{actions}0\n");
    let err = ovi_envs::commands::replay("LunarLander-v3", None, ep.seed, &past_end).unwrap_err();
    assert!(
        err.to_string().contains(&format!("line {}", ep.steps + 1)),
        "{err}"
    );
    let err = ovi_envs::commands::replay("LunarLander-v3", None, 0, "0\n4\n").unwrap_err();
    assert!(err.to_string().contains("line 2"), "{err}");
}

#[test]
fn unseeded_resets_continue_the_stream() {
    // reset(seed) once, then episodes started by unseeded resets, as Gymnasium's
    // autoreset does: each reset's first observation must be Gymnasium's.
    let text = include_str!("fixtures/lunar_unseeded.txt");
    let mut env = LunarLander::new();
    let mut n = 0;
    let mut seed: Option<u64> = None;
    for line in text.lines().filter(|l| !l.starts_with('#')) {
        let f: Vec<&str> = line.split_whitespace().collect();
        match f[0] {
            "S" => seed = Some(f[1].parse().unwrap()),
            "F" => {
                let obs = env.reset(seed.take());
                assert_eq!(bits(&obs), bits(&f32s(&f[1..])), "reset {n}");
                n += 1;
            }
            "A" => {
                let actions: Vec<usize> = f[1].bytes().map(|b| (b - b'0') as usize).collect();
                for (t, &a) in actions.iter().enumerate() {
                    let s = env.step(&Action::Discrete(a)).unwrap();
                    assert_eq!(s.terminated, t + 1 == actions.len(), "reset {n} step {t}");
                }
            }
            other => panic!("unknown line tag {other:?}"),
        }
    }
    assert_eq!(n, 8);
}
