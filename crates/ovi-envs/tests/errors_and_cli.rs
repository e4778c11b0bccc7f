//! Bad input is an error, never a panic; `replay` and `bench` behave as `ovi env` documents.

use ovi_envs::commands::{bench, replay, ReplayError};
use ovi_envs::{list, make, make_discretized, make_with, Action, EnvError, VecEnv};
use serde_json::Value;

#[test]
fn registry_lists_and_rejects_unknown_ids() {
    let ids = list();
    for id in ["CartPole-v1", "Acrobot-v1", "MountainCar-v0", "Pendulum-v1"] {
        assert!(ids.contains(&id), "{id} missing from {ids:?}");
        assert_eq!(make(id).unwrap().id(), id);
    }
    assert!(matches!(make("CartPole-v0"), Err(EnvError::UnknownEnv(_))));
    // Discretizing a discrete space, or into 0 bins, is an error.
    assert!(make_discretized("CartPole-v1", 11).is_err());
    assert!(make_discretized("Pendulum-v1", 0).is_err());
    assert_eq!(
        make_discretized("Pendulum-v1", 11).unwrap().action_space(),
        ovi_envs::Space::Discrete(11)
    );
}

#[test]
fn discrete_envs_reject_bad_actions() {
    for (id, n) in [("CartPole-v1", 2), ("Acrobot-v1", 3), ("MountainCar-v0", 3)] {
        let mut env = make(id).unwrap();
        assert_eq!(env.step(&Action::Discrete(0)), Err(EnvError::NeedsReset), "{id}");
        env.reset(Some(0));
        assert!(
            matches!(
                env.step(&Action::Discrete(n)),
                Err(EnvError::InvalidAction { .. })
            ),
            "{id}"
        );
        assert!(
            matches!(
                env.step(&Action::Continuous(vec![0.0])),
                Err(EnvError::InvalidAction { .. })
            ),
            "{id}"
        );
        // The rejected actions did not advance the episode.
        assert!(env.step(&Action::Discrete(0)).is_ok(), "{id}");
    }
}

#[test]
fn pendulum_rejects_nan_and_wrong_length_but_clips_large_torques() {
    let mut env = make("Pendulum-v1").unwrap();
    env.reset(Some(3));
    for bad in [vec![f32::NAN], vec![], vec![0.0, 0.0]] {
        assert!(matches!(
            env.step(&Action::Continuous(bad)),
            Err(EnvError::InvalidAction { .. })
        ));
    }
    assert!(matches!(
        env.step(&Action::Discrete(0)),
        Err(EnvError::InvalidAction { .. })
    ));
    // Out-of-range torques are clipped to [-2, 2], as Gymnasium does.
    let mut a = make("Pendulum-v1").unwrap();
    let mut b = make("Pendulum-v1").unwrap();
    a.reset(Some(3));
    b.reset(Some(3));
    assert_eq!(
        a.step(&Action::Continuous(vec![50.0])).unwrap(),
        b.step(&Action::Continuous(vec![2.0])).unwrap()
    );
    let mut d = make_discretized("Pendulum-v1", 11).unwrap();
    d.reset(Some(0));
    assert!(matches!(
        d.step(&Action::Discrete(11)),
        Err(EnvError::InvalidAction { .. })
    ));
}

#[test]
fn stepping_after_the_episode_ended_is_an_error() {
    let mut env = make("Pendulum-v1").unwrap();
    env.reset(Some(1));
    for k in 0..200 {
        let s = env.step(&Action::Continuous(vec![0.0])).unwrap();
        assert_eq!(s.truncated, k == 199);
    }
    assert_eq!(
        env.step(&Action::Continuous(vec![0.0])),
        Err(EnvError::NeedsReset)
    );
    // A terminated CartPole episode also needs a reset.
    let mut env = make("CartPole-v1").unwrap();
    env.reset(Some(1));
    while !env.step(&Action::Discrete(1)).unwrap().terminated {}
    assert_eq!(env.step(&Action::Discrete(1)), Err(EnvError::NeedsReset));
    env.reset(None);
    assert!(env.step(&Action::Discrete(1)).is_ok());
}

#[test]
fn same_seed_same_episode_and_unseeded_resets_continue() {
    let mut a = make("Acrobot-v1").unwrap();
    let mut b = make("Acrobot-v1").unwrap();
    assert_eq!(a.reset(Some(9)), b.reset(Some(9)));
    let second = a.reset(None);
    assert_ne!(second, b.reset(Some(9)));
}

#[test]
fn vec_env_errors_leave_state_unchanged() {
    let mut v = VecEnv::new("CartPole-v1", None, 3).unwrap();
    assert_eq!(v.step_discrete(&[0, 0, 0]).unwrap_err(), EnvError::NeedsReset);
    v.reset(Some(0));
    assert!(v.step_discrete(&[0, 0]).is_err());
    assert!(v.step_discrete(&[0, 2, 0]).is_err());
    let mut w = VecEnv::new("CartPole-v1", None, 3).unwrap();
    w.reset(Some(0));
    assert_eq!(
        v.step_discrete(&[1, 0, 1]).unwrap(),
        w.step_discrete(&[1, 0, 1]).unwrap()
    );
    assert!(VecEnv::new("CartPole-v1", None, 0).is_err());
}

fn parse(lines: &[String]) -> Vec<Value> {
    lines.iter().map(|l| serde_json::from_str(l).unwrap()).collect()
}

#[test]
fn replay_matches_the_gymnasium_trace_and_round_trips_floats() {
    let doc: Value = serde_json::from_str(
        &std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/tests/fixtures/classic_Pendulum-v1.json"
        ))
        .unwrap(),
    )
    .unwrap();
    let ep = &doc["traces"][0]["episodes"][0];
    let actions: String = ep["actions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|a| format!("{}\n", a.as_f64().unwrap() as f32))
        .collect();
    let out = parse(&replay("Pendulum-v1", None, ep["seed"].as_u64().unwrap(), &actions).unwrap());
    assert_eq!(out.len(), 201);
    assert_eq!(out[0].as_object().unwrap().len(), 1, "reset line holds only obs");
    for (k, line) in out.iter().enumerate() {
        let got: Vec<u32> = line["obs"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| (x.as_f64().unwrap() as f32).to_bits())
            .collect();
        let want: Vec<u32> = ep["obs"][k]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_u64().unwrap() as u32)
            .collect();
        assert_eq!(
            got, want,
            "line {k}: printed floats must round-trip to the same f32"
        );
        if k > 0 {
            assert_eq!(
                line["reward"].as_f64().unwrap(),
                ep["rewards"][k - 1].as_f64().unwrap()
            );
            assert_eq!(line["truncated"].as_bool().unwrap(), k == 200);
            assert!(!line["terminated"].as_bool().unwrap());
        }
    }
}

#[test]
fn replay_errors_name_the_line() {
    let line_of = |r: Result<Vec<String>, ReplayError>| match r {
        Err(ReplayError::Line { line, .. }) => line,
        other => panic!("expected a line error, got {other:?}"),
    };
    assert_eq!(line_of(replay("CartPole-v1", None, 0, "0\n1\nx\n")), 3);
    assert_eq!(line_of(replay("CartPole-v1", None, 0, "0\n2\n")), 2);
    assert_eq!(line_of(replay("CartPole-v1", None, 0, "0\n-1\n")), 2);
    assert_eq!(line_of(replay("CartPole-v1", None, 0, "0.5\n")), 1);
    assert_eq!(line_of(replay("Pendulum-v1", None, 0, "0.5\nnan\n")), 2);
    assert_eq!(line_of(replay("Pendulum-v1", None, 0, "0.5\n1 2\n")), 2);
    assert_eq!(line_of(replay("Pendulum-v1", Some(11), 0, "10\n11\n")), 2);
    // Past the end: CartPole pushed right always terminates well before 100 steps.
    let many = "1\n".repeat(100);
    let n = line_of(replay("CartPole-v1", None, 0, &many));
    let ok = replay("CartPole-v1", None, 0, &"1\n".repeat(n - 1)).unwrap();
    assert_eq!(ok.len(), n, "reset line + {} steps", n - 1);
    assert!(ok.last().unwrap().contains("\"terminated\":true"));
    assert!(matches!(
        replay("Nope-v0", None, 0, ""),
        Err(ReplayError::Env(EnvError::UnknownEnv(_)))
    ));
    // Blank lines are skipped; line numbers still count them.
    assert_eq!(line_of(replay("CartPole-v1", None, 0, "0\n\n7\n")), 3);
}

#[test]
fn bench_reports_its_steps() {
    for (id, d) in [
        ("CartPole-v1", None),
        ("Pendulum-v1", None),
        ("Pendulum-v1", Some(11)),
        ("Acrobot-v1", None),
    ] {
        let r = bench(id, d, 2000, 3, 0).unwrap();
        assert_eq!(r.steps, 2001, "{id}: rounded up to whole vector steps");
        assert!(r.seconds > 0.0 && r.steps_per_sec > 0.0);
        let v: Value = serde_json::from_str(&r.to_json()).unwrap();
        assert_eq!(v["steps"].as_u64(), Some(2001));
        for k in ["env", "seconds", "steps_per_sec"] {
            assert!(v.get(k).is_some(), "{k}");
        }
    }
    assert!(bench("Nope-v0", None, 10, 1, 0).is_err());
    let _ = make_with("CartPole-v1", None).unwrap();
}

#[test]
fn step_into_agrees_with_step_and_checks_the_buffer() {
    for (id, d) in [
        ("CartPole-v1", None),
        ("Acrobot-v1", None),
        ("MountainCar-v0", None),
        ("Pendulum-v1", None),
        ("Pendulum-v1", Some(5)),
    ] {
        let mut a = make_with(id, d).unwrap();
        let mut b = make_with(id, d).unwrap();
        assert_eq!(a.reset(Some(4)), b.reset(Some(4)));
        let dim = a.observation_space().dim();
        let mut buf = vec![0.0f32; dim];
        let mut short = vec![0.0f32; dim - 1];
        for k in 0..600usize {
            let act = match a.action_space() {
                ovi_envs::Space::Discrete(n) => Action::Discrete(k * 7 % n),
                _ => Action::Continuous(vec![(k as f32 * 0.37).sin() * 2.5]),
            };
            assert!(b.step_into(&act, &mut short).is_err(), "{id}: short buffer");
            let s = a.step(&act).unwrap();
            let o = b.step_into(&act, &mut buf).unwrap();
            assert_eq!(o.with_obs(buf.clone()), s, "{id} step {k}");
            if s.terminated || s.truncated {
                assert!(b.step_into(&act, &mut buf).is_err());
                a.reset(None);
                b.reset(None);
            }
        }
    }
}

#[test]
fn never_seeded_envs_start_from_seed_zero() {
    for id in list() {
        assert_eq!(
            make(id).unwrap().reset(None),
            make(id).unwrap().reset(Some(0)),
            "{id}"
        );
    }
}

/// An environment that implements only `step`, to exercise `Env::step_into`'s default.
struct Counter(u32);
impl ovi_envs::Env for Counter {
    fn reset(&mut self, _seed: Option<u64>) -> Vec<f32> {
        self.0 = 0;
        vec![0.0, 0.0]
    }
    fn step(&mut self, _a: &Action) -> Result<ovi_envs::Step, EnvError> {
        self.0 += 1;
        Ok(ovi_envs::Step {
            obs: vec![self.0 as f32, 1.0],
            reward: 1.0,
            terminated: false,
            truncated: false,
        })
    }
    fn observation_space(&self) -> ovi_envs::Space {
        ovi_envs::Space::Box {
            low: vec![0.0; 2],
            high: vec![9.0; 2],
        }
    }
    fn action_space(&self) -> ovi_envs::Space {
        ovi_envs::Space::Discrete(1)
    }
    fn id(&self) -> &str {
        "Counter"
    }
}

#[test]
fn default_step_into_checks_the_buffer_before_stepping() {
    use ovi_envs::Env;
    let mut c = Counter(0);
    c.reset(None);
    assert!(c.step_into(&Action::Discrete(0), &mut [0.0; 3]).is_err());
    let mut buf = [0.0; 2];
    c.step_into(&Action::Discrete(0), &mut buf).unwrap();
    assert_eq!(buf, [1.0, 1.0], "the failed call did not step");
    // A VecEnv over custom environments works through the default too.
    let mut v = VecEnv::from_envs(vec![Box::new(Counter(0)), Box::new(Counter(0))]).unwrap();
    v.reset(Some(1));
    assert_eq!(v.step_discrete(&[0, 0]).unwrap().obs, vec![1.0, 1.0, 1.0, 1.0]);
}
