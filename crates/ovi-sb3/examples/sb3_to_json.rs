//! Imports an SB3 zip and writes the neutral model as JSON (weights included), plus a
//! probe: outputs of this crate's own forward pass on 256 fixed pseudo-random
//! observations in [-2, 2), so the import can be checked end to end against PyTorch
//! (see tools/eval_sb3_import.py).
//!
//!     cargo run -p ovi-sb3 --example sb3_to_json -- MODEL.zip OUT.json

use std::process::ExitCode;

use serde_json::json;

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().collect();
    if args.len() != 3 {
        eprintln!("usage: sb3_to_json MODEL.zip OUT.json");
        return ExitCode::from(2);
    }
    match run(&args[1], &args[2]) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn run(input: &str, output: &str) -> Result<(), Box<dyn std::error::Error>> {
    let model = ovi_sb3::load_sb3_zip(input)?;
    eprintln!("{input}: {}", model.summary());
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let mut uniform = || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        -2.0 + 4.0 * ((state >> 40) as f32 / (1u64 << 24) as f32)
    };
    let (mut obs, mut out, mut val) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..256 {
        let o: Vec<f32> = (0..model.obs_dim).map(|_| uniform()).collect();
        out.push(model.action_logits(&o)?);
        if model.value.is_some() {
            val.push(model.value(&o)?);
        }
        obs.push(o);
    }
    let doc = json!({
        "model": model,
        "probe": { "obs": obs, "out": out, "value": val },
    });
    std::fs::write(output, serde_json::to_string(&doc)?)?;
    Ok(())
}
