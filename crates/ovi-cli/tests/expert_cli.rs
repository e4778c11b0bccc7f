//! `ovi expert` end to end: eval of a shipped expert, SB3 import, a short training run.

use assert_cmd::Command;

fn ovi() -> Command {
    Command::cargo_bin("ovi").unwrap()
}

#[test]
fn eval_shipped_cartpole_json() {
    let out = ovi()
        .args([
            "expert",
            "eval",
            "--env",
            "CartPole-v1",
            "--episodes",
            "3",
            "--json",
        ])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["mean_return"], 500.0);
    assert_eq!(v["std_return"], 0.0);
    assert_eq!(v["episodes"], 3);
}

#[test]
fn import_train_and_eval_round_trip() {
    let dir = tempfile::tempdir().unwrap();
    let zip = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../ovi-sb3/tests/fixtures/ppo_cartpole_tanh.zip"
    );
    let imported = dir.path().join("imported.safetensors");
    let out = ovi()
        .args([
            "expert",
            "import-sb3",
            zip,
            "--env",
            "CartPole-v1",
            "--eval-episodes",
            "2",
            "--out",
        ])
        .arg(&imported)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stdout).contains("policy"));
    let e = ovi_expert::Expert::load(&imported).unwrap();
    assert_eq!(e.metadata["source"], "sb3:ppo_cartpole_tanh.zip");

    let trained = dir.path().join("t.safetensors");
    let out = ovi()
        .args([
            "expert",
            "train",
            "--env",
            "CartPole-v1",
            "--steps",
            "2000",
            "--n-steps",
            "256",
            "--eval-episodes",
            "1",
            "--out",
        ])
        .arg(&trained)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let out = ovi()
        .args([
            "expert",
            "eval",
            "--env",
            "CartPole-v1",
            "--episodes",
            "2",
            "--stochastic",
            "--json",
            "--expert",
        ])
        .arg(&trained)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["episodes"], 2);
    // Wrong env for the file is an error naming both.
    let out = ovi()
        .args([
            "expert",
            "eval",
            "--env",
            "Acrobot-v1",
            "--episodes",
            "1",
            "--expert",
        ])
        .arg(&trained)
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("CartPole-v1"));
    // Unknown algorithm.
    let out = ovi()
        .args([
            "expert",
            "train",
            "--env",
            "CartPole-v1",
            "--algo",
            "sac",
            "--out",
        ])
        .arg(&trained)
        .output()
        .unwrap();
    assert!(!out.status.success());
}
