//! The OVI/SPOIL linear objective of the Q step.

use super::{check_index, check_len, check_shape};
use crate::error::Result;
use crate::simd::multiversion;

/// The OVI/SPOIL linear objective, as a loss to minimize:
/// `loss = −mean_i (Q(s_i, a_E,i) − Σ_a π(a|s_i) Q(s_i, a))`, with `pi` a FIXED row-major
/// `[n × a]` probability matrix (no gradient flows into it). dL/dQ = (π − onehot(a_E)) / n.
pub fn ovi_linear_loss(
    q: &[f32],
    n: usize,
    a: usize,
    expert_actions: &[usize],
    pi: &[f32],
    grad: &mut [f32],
) -> Result<f32> {
    check_shape("ovi_linear_loss q", q, n, a, grad)?;
    check_len("ovi_linear_loss expert_actions", expert_actions.len(), n)?;
    check_len("ovi_linear_loss pi", pi.len(), n * a)?;
    for (i, &ae) in expert_actions.iter().enumerate() {
        check_index("ovi_linear_loss expert_actions", i, ae, a)?;
    }
    Ok((ovi_linear_core(q, a, expert_actions, pi, grad) / n.max(1) as f64) as f32)
}

multiversion! {
    /// The checked-input body of [`ovi_linear_loss`] (returns the summed loss), with
    /// constant-`a` copies for common action counts so the rows unroll.
    fn ovi_linear_core(q: &[f32], a: usize, expert_actions: &[usize], pi: &[f32], grad: &mut [f32]) -> f64 {
        match a {
            2 => ovi_linear_rows(q, 2, expert_actions, pi, grad),
            3 => ovi_linear_rows(q, 3, expert_actions, pi, grad),
            4 => ovi_linear_rows(q, 4, expert_actions, pi, grad),
            _ => ovi_linear_rows(q, a, expert_actions, pi, grad),
        }
    }
}

#[inline(always)]
fn ovi_linear_rows(q: &[f32], a: usize, expert_actions: &[usize], pi: &[f32], grad: &mut [f32]) -> f64 {
    let inv_n = 1.0 / expert_actions.len() as f32;
    let mut total = 0.0f64;
    for (((qr, g), p), &ae) in q
        .chunks_exact(a)
        .zip(grad.chunks_exact_mut(a))
        .zip(pi.chunks_exact(a))
        .zip(expert_actions)
    {
        let mut expect = 0.0f32;
        for ((gk, &pk), &qk) in g.iter_mut().zip(p).zip(qr) {
            expect += pk * qk;
            *gk = pk * inv_n;
        }
        g[ae] -= inv_n;
        total -= (qr[ae] - expect) as f64;
    }
    total
}
