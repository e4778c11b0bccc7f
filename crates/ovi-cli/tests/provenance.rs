//! Results you can trust: a record is the same whatever the shard layout or resume history;
//! records made with other settings are never reused; `ovi report` only reads records and
//! says when a sweep is incomplete. Through the built `ovi` binary, with a hand-made linear
//! CartPole expert (no reference files needed).

mod support;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};
use support::write_expert;

/// N = 12 is above CartPole's default N_max (10), N = 1 below: the offline dataset's size
/// comes from the whole plan, so every shard must see N_max = 12.
fn write_spec(dir: &Path, expert: &Path, bc_lr: f64) -> PathBuf {
    let spec = format!(
        "name = \"t\"\nenvs = [\"CartPole-v1\"]\nalgos = [\"ovi\", \"bc\", \"dagger\"]\nwidths = [2]\nn_traj = [1, 12]\nseeds = [0, 1, 2]\n[ovi]\ninner_iterations = 2\n[bc]\nlr = {bc_lr}\nsteps = 20\n[common]\neval_episodes = 2\n[experts]\n\"CartPole-v1\" = \"{}\"\n",
        expert.display()
    );
    let p = dir.join(format!("spec-{bc_lr}.toml"));
    std::fs::write(&p, spec).unwrap();
    p
}

fn ovi(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_ovi"))
        .args(args)
        .output()
        .unwrap()
}

fn ok(o: Output) -> Output {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    o
}

fn sweep(spec: &Path, out: &Path, extra: &[&str]) -> Output {
    let mut args = vec![
        "sweep",
        spec.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--jobs",
        "2",
    ];
    args.extend_from_slice(extra);
    ovi(&args)
}

/// Every record line below `dir` without `wall_s`, sorted.
fn records(dir: &Path) -> Vec<String> {
    let mut v = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if p.file_name().unwrap() == "runs.jsonl" {
                for l in std::fs::read_to_string(&p).unwrap().lines() {
                    let i = l.find(",\"wall_s\"").expect("wall_s is the last field");
                    v.push(l[..i].to_string());
                }
            }
        }
    }
    v.sort();
    v
}

#[test]
fn records_are_the_same_whole_sharded_and_resumed() {
    let t = tempfile::tempdir().unwrap();
    let spec = write_spec(t.path(), &write_expert(t.path()), 0.001);
    let whole = t.path().join("whole");
    ok(sweep(&spec, &whole, &[]));
    let want = records(&whole);
    assert_eq!(want.len(), 3 * 2 * 3);
    assert!(want.iter().all(|l| l.contains("\"settings\":\"")), "{want:?}");

    // Three shards, each in its own directory under one parent.
    let sharded = t.path().join("sharded");
    for i in 0..3 {
        let dir = sharded.join(format!("shard-{i}"));
        ok(sweep(&spec, &dir, &["--shard", &format!("{i}/3")]));
    }
    assert_eq!(records(&sharded), want, "sharded ≠ whole");

    // Resume across layouts: shard 0 first, then the whole plan into the parent directory
    // runs only the other two thirds.
    let mixed = t.path().join("mixed");
    ok(sweep(&spec, &mixed.join("shard-0"), &["--shard", "0/3"]));
    let o = ok(sweep(&spec, &mixed, &[]));
    let msg = String::from_utf8_lossy(&o.stderr);
    assert!(msg.contains("6 already done, 12 ran"), "{msg}");
    assert_eq!(records(&mixed), want, "resumed across layouts ≠ whole");

    // Killed and resumed.
    let cut = t.path().join("cut");
    let mut child = Command::new(env!("CARGO_BIN_EXE_ovi"))
        .args([
            "sweep",
            spec.to_str().unwrap(),
            "--out",
            cut.to_str().unwrap(),
            "--jobs",
            "1",
        ])
        .spawn()
        .unwrap();
    let start = Instant::now();
    loop {
        let n = std::fs::read_to_string(cut.join("runs.jsonl")).map_or(0, |s| s.lines().count());
        if n >= 3 || child.try_wait().unwrap().is_some() || start.elapsed() > Duration::from_secs(120) {
            let _ = child.kill();
            break;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    let _ = child.wait();
    assert!(records(&cut).len() < want.len(), "finished before the kill");
    ok(sweep(&spec, &cut, &[]));
    assert_eq!(records(&cut), want, "killed and resumed ≠ whole");
}

#[test]
fn records_made_with_other_settings_are_never_reused() {
    let t = tempfile::tempdir().unwrap();
    let expert = write_expert(t.path());
    let out = t.path().join("out");
    ok(sweep(&write_spec(t.path(), &expert, 0.001), &out, &[]));
    let other = write_spec(t.path(), &expert, 0.01);
    let o = sweep(&other, &out, &[]);
    assert!(!o.status.success());
    let msg = String::from_utf8_lossy(&o.stderr);
    assert!(msg.contains("config.bc.lr: 0.001 → 0.01"), "{msg}");
    assert!(msg.contains("--force-new"), "{msg}");
    assert_eq!(msg.trim().lines().count(), 1, "{msg}");
    // --force-new starts over: every record then has the new settings.
    let o = ok(sweep(&other, &out, &["--force-new"]));
    assert!(String::from_utf8_lossy(&o.stderr).contains("0 already done, 18 ran"));
    let fresh = t.path().join("fresh");
    ok(sweep(&other, &fresh, &[]));
    assert_eq!(records(&out), records(&fresh));
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(manifest["plan_size"], 18);
    let settings = manifest["settings"].as_object().unwrap();
    assert_eq!(settings.len(), 1, "{settings:?}");
    let s = settings.values().next().unwrap();
    assert_eq!(s["n_max"], 12);
    assert_eq!(s["config"]["bc"]["lr"], 0.01);
    assert_eq!(s["expert_sha256"].as_str().unwrap().len(), 64);
}

#[test]
fn report_only_reads_records_and_says_what_is_missing() {
    let t = tempfile::tempdir().unwrap();
    let spec = write_spec(t.path(), &write_expert(t.path()), 0.001);
    let dir = t.path().join("partial");
    ok(sweep(&spec, &dir.join("shard-0"), &["--shard", "0/3"]));
    // A writer killed mid-line: the torn last line stays as it is.
    let runs = dir.join("shard-0").join("runs.jsonl");
    let mut text = std::fs::read_to_string(&runs).unwrap();
    text.push_str("{\"env\":\"CartPole-v1\",\"alg");
    std::fs::write(&runs, &text).unwrap();
    let listing = |d: &Path| {
        let mut v: Vec<String> = std::fs::read_dir(d)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    };
    let before = (listing(&dir), listing(&dir.join("shard-0")));
    let elsewhere = t.path().join("report");
    let o = ok(ovi(&[
        "report",
        dir.to_str().unwrap(),
        "--out",
        elsewhere.to_str().unwrap(),
    ]));
    assert_eq!(
        std::fs::read_to_string(&runs).unwrap(),
        text,
        "report modified runs.jsonl"
    );
    assert_eq!(
        (listing(&dir), listing(&dir.join("shard-0"))),
        before,
        "report wrote into DIR"
    );
    let md = String::from_utf8_lossy(&o.stdout);
    assert!(md.contains("Incomplete"), "{md}");
    assert!(md.contains("line 7 is incomplete"), "{md}");
    assert!(md.contains("shard 0 of 3"), "{md}");
    let csv = std::fs::read_to_string(elsewhere.join("report.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let planned = header
        .iter()
        .position(|h| *h == "planned_seeds")
        .expect("planned_seeds column");
    assert!(
        csv.lines()
            .skip(1)
            .all(|l| l.split(',').nth(planned) == Some("3")),
        "{csv}"
    );
    // The whole sweep, resumed into the same tree, completes it (the writer repairs its own
    // torn line when it resumes).
    ok(sweep(&spec, &dir, &[]));
    ok(sweep(&spec, &dir.join("shard-0"), &["--shard", "0/3"]));
    let o = ok(ovi(&["report", dir.to_str().unwrap()]));
    let md = String::from_utf8_lossy(&o.stdout);
    assert!(md.contains("Complete: every one of the 6 planned cells"), "{md}");
}
