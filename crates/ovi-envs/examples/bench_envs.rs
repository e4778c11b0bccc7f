//! Steps/s of ovi-envs on one thread, one JSON line per environment:
//! `cargo run --release -p ovi-envs --example bench_envs -- [STEPS] [NUM_ENVS] [ENV_ID ...]`
//! (`Pendulum-v1:11` means `--discretize 11`).

use ovi_envs::commands::bench;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let steps: u64 = args.first().and_then(|s| s.parse().ok()).unwrap_or(2_000_000);
    let num_envs: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(1);
    let ids: Vec<String> = if args.len() > 2 {
        args[2..].to_vec()
    } else {
        [
            "CartPole-v1",
            "Acrobot-v1",
            "MountainCar-v0",
            "Pendulum-v1",
            "Pendulum-v1:11",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect()
    };
    for spec in ids {
        let (id, disc) = match spec.split_once(':') {
            Some((id, n)) => (id.to_string(), n.parse().ok()),
            None => (spec.clone(), None),
        };
        match bench(&id, disc, steps, num_envs, 0) {
            Ok(r) => println!("{}", r.to_json()),
            Err(e) => {
                eprintln!("{spec}: {e}");
                std::process::exit(1);
            }
        }
    }
}
