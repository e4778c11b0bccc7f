//! PPO's clipped surrogate with the entropy bonus, as SB3 computes it.

use super::softmax::softmax_into;
use super::{check_index, check_len, check_shape};
use crate::error::{NnError, Result};

/// Components of [`ppo_clipped`]'s loss and SB3's logged diagnostics.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PpoLoss {
    /// `policy_loss + ent_coef · entropy_loss` (what `grad` is the gradient of).
    pub loss: f32,
    /// `−mean(min(A·r, A·clip(r, 1−ε, 1+ε)))`.
    pub policy_loss: f32,
    /// `−mean(H(π(·|s)))`.
    pub entropy_loss: f32,
    /// SB3's `approx_kl`: `mean((r − 1) − log r)`.
    pub approx_kl: f32,
    /// Fraction of rows with `|r − 1| > ε`.
    pub clip_fraction: f32,
}

/// PPO's clipped surrogate plus entropy bonus for a categorical policy, as SB3 computes
/// it: `ratio = exp(log π(a|s) − old_log_prob)`; loss = −mean(min(A·r, A·clip(r, 1±ε)))
/// − ent_coef·mean(H). The gradient follows torch's autograd exactly, including
/// `torch.min`'s tie rule (the gradient is split half/half when both branches are equal,
/// i.e. whenever r is inside the clip range) and `clamp`'s pass-through at the bounds.
/// Advantage normalization is the caller's job (SB3 does it per minibatch).
#[allow(clippy::too_many_arguments)]
pub fn ppo_clipped(
    logits: &[f32],
    n: usize,
    a: usize,
    actions: &[usize],
    old_log_probs: &[f32],
    advantages: &[f32],
    clip_range: f32,
    ent_coef: f32,
    grad: &mut [f32],
) -> Result<PpoLoss> {
    check_shape("ppo logits", logits, n, a, grad)?;
    check_len("ppo actions", actions.len(), n)?;
    check_len("ppo old_log_probs", old_log_probs.len(), n)?;
    check_len("ppo advantages", advantages.len(), n)?;
    if !(clip_range >= 0.0 && clip_range.is_finite()) {
        return Err(NnError::Value {
            what: "clip_range",
            msg: format!("{clip_range} (must be finite and ≥ 0)"),
        });
    }
    let inv_n = 1.0 / n as f32;
    let (lo, hi) = (1.0 - clip_range, 1.0 + clip_range);
    let (mut pl, mut ent, mut kl, mut clipped) = (0.0f64, 0.0f64, 0.0f64, 0usize);
    for (i, (z, g)) in logits.chunks_exact(a).zip(grad.chunks_exact_mut(a)).enumerate() {
        let act = actions[i];
        check_index("ppo actions", i, act, a)?;
        let (max, lse) = softmax_into(z, g); // g now holds p
        let log_p = z[act] - max - lse;
        let log_ratio = log_p - old_log_probs[i];
        let ratio = log_ratio.exp();
        let adv = advantages[i];
        let s1 = adv * ratio;
        let rc = ratio.clamp(lo, hi);
        let s2 = adv * rc;
        pl -= s1.min(s2) as f64;
        kl += ((ratio - 1.0) - log_ratio) as f64;
        if (ratio - 1.0).abs() > clip_range {
            clipped += 1;
        }
        // d min(s1, s2) / d ratio, with torch's tie split and clamp's mask.
        let clamp_pass = if (lo..=hi).contains(&ratio) { 1.0 } else { 0.0 };
        let dmin = if s1 < s2 {
            adv
        } else if s1 > s2 {
            adv * clamp_pass
        } else {
            0.5 * adv + 0.5 * adv * clamp_pass
        };
        // d policy_loss / d log_p = −dmin · ratio / n.
        let dlp = -dmin * ratio * inv_n;
        // Entropy H = −Σ p log p; dH/dz_k = −p_k (log p_k + H).
        let mut h = 0.0f32;
        for (&pk, &zk) in g.iter().zip(z) {
            let lpk = zk - max - lse;
            if pk > 0.0 {
                h -= pk * lpk;
            }
        }
        ent += h as f64;
        for (gk, &zk) in g.iter_mut().zip(z) {
            let pk = *gk;
            let lpk = zk - max - lse;
            // policy part: dlp · (1[k=a] − p_k); entropy_loss = −mean H part: ent_coef · p_k (log p_k + H) / n.
            *gk = -dlp * pk + ent_coef * pk * (lpk + h) * inv_n;
        }
        g[act] += dlp;
    }
    let nn = n.max(1) as f64;
    let policy_loss = (pl / nn) as f32;
    let entropy_loss = (-ent / nn) as f32;
    Ok(PpoLoss {
        loss: policy_loss + ent_coef * entropy_loss,
        policy_loss,
        entropy_loss,
        approx_kl: (kl / nn) as f32,
        clip_fraction: (clipped as f64 / nn) as f32,
    })
}
