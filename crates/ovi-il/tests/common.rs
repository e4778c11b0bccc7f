// Shared by the tests and the example: the paper's SB3 experts as oracles.
#![allow(dead_code)]
use ovi_il::ExpertOracle;
use ovi_sb3::{load_sb3_zip, Sb3Model};

#[path = "../../ovi-sb3/tests/support/reference.rs"]
mod support;

pub struct Sb3Ppo(pub Sb3Model);

impl ExpertOracle for Sb3Ppo {
    fn n_actions(&self) -> usize {
        self.0.n_actions
    }
    fn action_probs(&self, obs: &[f32], out: &mut [f32]) {
        let z = self.0.action_logits(obs).expect("obs length");
        let m = z.iter().copied().fold(f32::NEG_INFINITY, f32::max);
        let s: f32 = z.iter().map(|v| (v - m).exp()).sum();
        for (o, v) in out.iter_mut().zip(&z) {
            *o = (v - m).exp() / s;
        }
    }
    fn greedy_action(&self, obs: &[f32]) -> usize {
        self.0.greedy_action(obs).expect("obs length")
    }
}

/// The authors' expert for `file`, or None (with a note) when the reference data is absent.
pub fn paper_expert(file: &str) -> Option<Sb3Ppo> {
    let p = support::reference_expert(file)?;
    Some(Sb3Ppo(load_sb3_zip(&p).expect("load SB3 zip")))
}
