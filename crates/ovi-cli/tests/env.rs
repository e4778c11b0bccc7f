//! `ovi env list | replay | bench` end to end.

use assert_cmd::Command;

fn ovi() -> Command {
    Command::cargo_bin("ovi").unwrap()
}

#[test]
fn list_replay_bench() {
    let out = ovi().args(["env", "list"]).output().unwrap();
    let ids = String::from_utf8(out.stdout).unwrap();
    for id in [
        "CartPole-v1",
        "Acrobot-v1",
        "MountainCar-v0",
        "Pendulum-v1",
        "LunarLander-v3",
    ] {
        assert!(ids.lines().any(|l| l == id), "{id} missing from {ids}");
    }
    let t = tempfile::tempdir().unwrap();
    let actions = t.path().join("a.txt");
    std::fs::write(&actions, "10\n0\n5\n").unwrap();
    let out = ovi()
        .args([
            "env",
            "replay",
            "--env",
            "Pendulum-v1",
            "--discretize",
            "11",
            "--seed",
            "3",
            "--actions",
        ])
        .arg(&actions)
        .output()
        .unwrap();
    assert!(out.status.success());
    let lines: Vec<serde_json::Value> = String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 4);
    assert_eq!(lines[0]["obs"].as_array().unwrap().len(), 3);
    assert!(lines[1]["reward"].as_f64().unwrap() <= 0.0);
    // Out of range for 11 bins: the error names the line.
    std::fs::write(&actions, "0\n11\n").unwrap();
    let out = ovi()
        .args([
            "env",
            "replay",
            "--env",
            "Pendulum-v1",
            "--discretize",
            "11",
            "--seed",
            "3",
            "--actions",
        ])
        .arg(&actions)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("line 2"));
    let out = ovi()
        .args(["env", "bench", "--env", "CartPole-v1", "--steps", "10000"])
        .output()
        .unwrap();
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(r["steps"], 10000);
    assert!(r["steps_per_sec"].as_f64().unwrap() > 0.0);
    let out = ovi()
        .args(["env", "bench", "--env", "Nope-v0", "--steps", "10"])
        .output()
        .unwrap();
    assert!(String::from_utf8_lossy(&out.stderr).contains("Nope-v0"));
}
