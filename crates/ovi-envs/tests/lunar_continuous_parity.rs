//! LunarLanderContinuous-v3 parity against golden traces from Gymnasium 1.4 (see
//! `tools/gen_lunar_continuous_fixtures.py`): observations, rewards and the episode end
//! bit for bit, through the registry (TimeLimit 1000), on float32 actions including
//! out-of-range ones that Gymnasium clips.

use ovi_envs::{registry, Action};

const TRACES: &str = include_str!("fixtures/lunar_continuous_traces.txt");

struct Episode {
    header: String,
    seed: u64,
    steps: usize,
    terminated: bool,
    truncated: bool,
    actions: Vec<[f32; 2]>,
    obs: Vec<Vec<u32>>,
    rewards: Vec<u64>,
}

fn hex32(h: &str) -> u32 {
    u32::from_str_radix(h, 16).unwrap()
}

fn parse(text: &str) -> Vec<Episode> {
    let mut eps: Vec<Episode> = Vec::new();
    for line in text.lines().filter(|l| !l.starts_with('#')) {
        let f: Vec<&str> = line.split_whitespace().collect();
        match f[0] {
            "E" => eps.push(Episode {
                header: f[1..3].join(" "),
                seed: f[2].parse().unwrap(),
                steps: f[3].parse().unwrap(),
                terminated: f[4] == "1",
                truncated: f[5] == "1",
                actions: Vec::new(),
                obs: Vec::new(),
                rewards: Vec::new(),
            }),
            "A" => {
                let a = [f32::from_bits(hex32(f[1])), f32::from_bits(hex32(f[2]))];
                eps.last_mut().unwrap().actions.push(a);
            }
            "O" => eps
                .last_mut()
                .unwrap()
                .obs
                .push(f[1..].iter().map(|h| hex32(h)).collect()),
            "R" => eps
                .last_mut()
                .unwrap()
                .rewards
                .push(u64::from_str_radix(f[1], 16).unwrap()),
            "W" => {}
            other => panic!("unknown fixture line tag {other:?}"),
        }
    }
    eps
}

fn bits(v: &[f32]) -> Vec<u32> {
    v.iter().map(|x| x.to_bits()).collect()
}

#[test]
fn continuous_traces_are_bit_identical_to_gymnasium() {
    let eps = parse(TRACES);
    assert_eq!(eps.len(), 9);
    assert!(
        eps.iter().any(|e| e.truncated),
        "a 1000-step episode is among the traces"
    );
    let clipped = eps
        .iter()
        .flat_map(|e| &e.actions)
        .filter(|a| a.iter().any(|x| x.abs() > 1.0))
        .count();
    assert!(clipped > 0, "out-of-range actions are among the traces");
    for ep in &eps {
        assert_eq!(ep.actions.len(), ep.steps, "{}", ep.header);
        let mut env = registry::make("LunarLanderContinuous-v3").unwrap();
        assert_eq!(bits(&env.reset(Some(ep.seed))), ep.obs[0], "{}: reset", ep.header);
        for (t, a) in ep.actions.iter().enumerate() {
            let s = env.step(&Action::Continuous(a.to_vec())).unwrap();
            assert_eq!(
                bits(&s.obs),
                ep.obs[t + 1],
                "{}: obs after step {}",
                ep.header,
                t + 1
            );
            assert_eq!(
                s.reward.to_bits(),
                ep.rewards[t],
                "{}: reward of step {}",
                ep.header,
                t + 1
            );
            let last = t + 1 == ep.steps;
            assert_eq!(
                s.terminated,
                last && ep.terminated,
                "{}: terminated at {}",
                ep.header,
                t + 1
            );
            assert_eq!(
                s.truncated,
                last && ep.truncated,
                "{}: truncated at {}",
                ep.header,
                t + 1
            );
        }
    }
}

#[test]
fn bad_continuous_actions_are_refused_with_a_message() {
    let mut env = registry::make("LunarLanderContinuous-v3").unwrap();
    env.reset(Some(0));
    for bad in [
        Action::Continuous(vec![f32::NAN, 0.0]),
        Action::Continuous(vec![0.0, f32::NAN]),
        Action::Continuous(vec![0.5]),
        Action::Continuous(vec![0.5, 0.0, 0.0]),
        Action::Discrete(2),
    ] {
        let err = env.step(&bad).unwrap_err().to_string();
        assert!(err.contains("not in the action space"), "{bad:?}: {err}");
    }
    // Out of range is clipped, as Gymnasium does: (5, -7) steps like (1, -1).
    let mut a = registry::make("LunarLanderContinuous-v3").unwrap();
    let mut b = registry::make("LunarLanderContinuous-v3").unwrap();
    a.reset(Some(3));
    b.reset(Some(3));
    for _ in 0..20 {
        let sa = a.step(&Action::Continuous(vec![5.0, -7.0])).unwrap();
        let sb = b.step(&Action::Continuous(vec![1.0, -1.0])).unwrap();
        assert_eq!(sa, sb);
    }
}
