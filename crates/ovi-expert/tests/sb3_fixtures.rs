//! Converting the tiny SB3 fixtures of `ovi-sb3` gives the same logits / Q-values / values
//! as `Sb3Model`'s own forward pass (which `ovi-sb3`'s tests check against SB3's outputs).

use std::path::PathBuf;

use ovi_expert::{Expert, ExpertKind};
use ovi_sb3::load_sb3_zip;

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../ovi-sb3/tests/fixtures")
        .join(name)
}

fn max_abs_diff(a: &[f32], b: &[f32]) -> f32 {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f32::max)
}

#[test]
fn converted_fixtures_match_sb3model_forward() {
    // (zip, env, discretize, kind)
    let cases = [
        ("ppo_cartpole_tanh.zip", "CartPole-v1", None, ExpertKind::Ppo),
        ("a2c_acrobot_relu.zip", "Acrobot-v1", None, ExpertKind::Ppo),
        ("dqn_cartpole_relu.zip", "CartPole-v1", None, ExpertKind::Dqn),
        (
            "dqn_mountaincar_tanh.zip",
            "MountainCar-v0",
            None,
            ExpertKind::Dqn,
        ),
        ("ppo_shared_v1_style.zip", "", None, ExpertKind::Ppo),
        ("ppo_mixed_v1_style.zip", "", None, ExpertKind::Ppo),
    ];
    let mut checked = 0;
    for (zip, env, disc, kind) in cases {
        let m = load_sb3_zip(fixture(zip)).unwrap();
        // The v1-style fixtures are built for a made-up env; pick ours by shape.
        let env = if env.is_empty() {
            match (m.obs_dim, m.n_actions) {
                (4, 2) => "CartPole-v1",
                (6, 3) => "Acrobot-v1",
                (2, 3) => "MountainCar-v0",
                (8, 4) => "LunarLander-v3",
                other => panic!("{zip}: no env of shape {other:?}"),
            }
        } else {
            env
        };
        let e = Expert::from_sb3(&m, env, disc).unwrap_or_else(|e| panic!("{zip}: {e}"));
        assert_eq!(e.kind, kind, "{zip}");
        assert_eq!(e.value.is_some(), kind == ExpertKind::Ppo, "{zip}");
        let d = m.obs_dim;
        let mut ws_v = e.value.as_ref().map(|v| v.workspace(1));
        for k in 0..20 {
            let obs: Vec<f32> = (0..d)
                .map(|i| ((k * 7 + i * 3) as f32 * 0.37).sin() * 2.0)
                .collect();
            let want = m.action_logits(&obs).unwrap();
            let mut got = vec![0f32; m.n_actions];
            e.outputs_batch(&obs, 1, &mut got).unwrap();
            assert!(
                max_abs_diff(&want, &got) < 1e-5,
                "{zip} obs {k}: {want:?} vs {got:?}"
            );
            assert_eq!(
                e.greedy_action(&obs),
                m.greedy_action(&obs).unwrap(),
                "{zip} obs {k}"
            );
            if let (Some(v), Some(ws)) = (&e.value, ws_v.as_mut()) {
                let got = v.forward(&obs, 1, ws).unwrap()[0];
                let want = m.value(&obs).unwrap();
                assert!((got - want).abs() < 1e-5, "{zip} value obs {k}: {want} vs {got}");
            }
        }
        // Save / load round trip keeps everything.
        let dir = std::env::temp_dir().join(format!("ovi-expert-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join(format!("{zip}.safetensors"));
        e.save(&p).unwrap();
        let back = Expert::load(&p).unwrap();
        assert_eq!(back, e, "{zip}");
        assert_eq!(back.metadata["format"], "ovi-expert-v1");
        checked += 1;
    }
    assert_eq!(checked, 6);
}

#[test]
fn batched_queries_equal_single_row_queries() {
    let m = load_sb3_zip(fixture("ppo_cartpole_tanh.zip")).unwrap();
    let e = Expert::from_sb3(&m, "CartPole-v1", None).unwrap();
    let n = 9;
    let obs: Vec<f32> = (0..n * 4).map(|i| (i as f32 * 0.61).cos()).collect();
    let mut pb = vec![0f32; n * 2];
    e.action_probs_batch(&obs, n, &mut pb);
    let mut gb = vec![0usize; n];
    e.greedy_actions_batch(&obs, n, &mut gb);
    for i in 0..n {
        let mut p = [0f32; 2];
        e.action_probs(&obs[i * 4..(i + 1) * 4], &mut p);
        assert!(max_abs_diff(&p, &pb[i * 2..(i + 1) * 2]) < 1e-6);
        assert!((p[0] + p[1] - 1.0).abs() < 1e-6);
        assert_eq!(gb[i], e.greedy_action(&obs[i * 4..(i + 1) * 4]));
    }
}

#[test]
fn wrong_env_and_bad_files_are_errors() {
    let m = load_sb3_zip(fixture("ppo_cartpole_tanh.zip")).unwrap();
    let err = Expert::from_sb3(&m, "Acrobot-v1", None).unwrap_err();
    assert!(err.to_string().contains("Acrobot-v1"), "{err}");
    assert!(Expert::from_sb3(&m, "NoSuchEnv-v0", None).is_err());
    let dir = std::env::temp_dir().join(format!("ovi-expert-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("junk.safetensors");
    std::fs::write(&p, b"not a safetensors file").unwrap();
    let err = Expert::load(&p).unwrap_err();
    assert!(err.to_string().contains("junk.safetensors"), "{err}");
    // A plain ovi-nn file without the expert metadata is rejected by name.
    let mlp = ovi_nn::Mlp::zeros(&[4, 2], ovi_nn::Activation::Tanh).unwrap();
    ovi_nn::io::save(&p, &[("policy", &mlp)], &Default::default()).unwrap();
    let err = Expert::load(&p).unwrap_err();
    assert!(err.to_string().contains("format"), "{err}");
    assert!(Expert::shipped("NoSuchEnv-v0").is_err());
}
