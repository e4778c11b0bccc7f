//! Imports an SB3 zip and writes the neutral model as JSON (weights included), so the
//! import can be checked end to end outside Rust (see tools/eval_sb3_import.py).
//!
//!     cargo run -p ovi-sb3 --example sb3_to_json -- MODEL.zip OUT.json

use std::process::ExitCode;

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().collect();
    if args.len() != 3 {
        eprintln!("usage: sb3_to_json MODEL.zip OUT.json");
        return ExitCode::from(2);
    }
    let model = match ovi_sb3::load_sb3_zip(&args[1]) {
        Ok(m) => m,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::FAILURE;
        }
    };
    let dims = |ls: &[ovi_sb3::DenseLayer]| {
        ls.iter()
            .map(|l| format!("{}->{}", l.in_dim, l.out_dim))
            .collect::<Vec<_>>()
            .join(", ")
    };
    eprintln!(
        "{}: algo {:?}, layout {:?}, obs_dim {}, n_actions {}, activation {:?}\n  policy [{}]\n  value  [{}]",
        args[1],
        model.algo,
        model.layout,
        model.obs_dim,
        model.n_actions,
        model.activation,
        dims(&model.policy),
        model.value.as_deref().map(dims).unwrap_or_default()
    );
    let json = match serde_json::to_string(&model) {
        Ok(j) => j,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::FAILURE;
        }
    };
    if let Err(e) = std::fs::write(&args[2], json) {
        eprintln!("error: cannot write {}: {e}", args[2]);
        return ExitCode::FAILURE;
    }
    ExitCode::SUCCESS
}
