//! Cross-entropy with hard targets (BC, DAgger) and soft targets (the OVI/SPOIL policy
//! step), blocked so the `exp` and `ln` of a block of rows run as vector loops.

use super::softmax::{exp_block, BLOCK};
use super::{check_index, check_len, check_shape};
use crate::error::Result;
use crate::simd::{ln_f32, multiversion};

/// `F.cross_entropy(logits, targets)`: mean over rows of `−log softmax(z)[target]`.
pub fn cross_entropy(logits: &[f32], n: usize, a: usize, targets: &[usize], grad: &mut [f32]) -> Result<f32> {
    check_shape("cross_entropy logits", logits, n, a, grad)?;
    check_len("cross_entropy targets", targets.len(), n)?;
    for (i, &t) in targets.iter().enumerate() {
        check_index("cross_entropy targets", i, t, a)?;
    }
    let total = cross_entropy_core(logits, n, a, targets, grad);
    Ok((total / n.max(1) as f64) as f32)
}

multiversion! {
    /// The checked-input body of [`cross_entropy`]; returns the summed loss. Common class
    /// counts get their own constant-`a` copy so the per-row loops unroll.
    fn cross_entropy_core(logits: &[f32], n: usize, a: usize, targets: &[usize], grad: &mut [f32]) -> f64 {
        match a {
            2 => ce_blocks(logits, n, 2, targets, grad),
            3 => ce_blocks(logits, n, 3, targets, grad),
            4 => ce_blocks(logits, n, 4, targets, grad),
            _ => ce_blocks(logits, n, a, targets, grad),
        }
    }
}

#[inline(always)]
fn ce_blocks(logits: &[f32], n: usize, a: usize, targets: &[usize], grad: &mut [f32]) -> f64 {
    let inv_n = 1.0 / n as f32;
    let mut total = 0.0f64;
    let mut mx = [0.0f32; BLOCK];
    let mut ls = [0.0f32; BLOCK];
    let mut inv = [0.0f32; BLOCK];
    for r0 in (0..n).step_by(BLOCK) {
        let rows = (n - r0).min(BLOCK);
        let z = &logits[r0 * a..(r0 + rows) * a];
        let g = &mut grad[r0 * a..(r0 + rows) * a];
        exp_block(z, a, g, &mut mx, &mut ls);
        for (v, &s) in inv[..rows].iter_mut().zip(&ls[..rows]) {
            *v = inv_n / s;
        }
        ls[..rows].iter_mut().for_each(|v| *v = ln_f32(*v));
        let mut block_total = 0.0f32;
        for (r, gr) in g.chunks_exact_mut(a).enumerate() {
            let t = targets[r0 + r];
            // −log softmax(z)_t = ln Σ e^(z−max) − (z_t − max)
            block_total += ls[r] - (z[r * a + t] - mx[r]);
            gr.iter_mut().for_each(|v| *v *= inv[r]);
            gr[t] -= inv_n;
        }
        total += block_total as f64;
    }
    total
}

/// `F.cross_entropy(logits, probs)` with a target distribution per row (soft labels):
/// mean over rows of −Σ_k p_k log softmax(z)_k. Gradient (Σp)·softmax − p, over n.
pub fn cross_entropy_soft(
    logits: &[f32],
    n: usize,
    a: usize,
    target_probs: &[f32],
    grad: &mut [f32],
) -> Result<f32> {
    check_soft_ce(logits, n, a, target_probs, grad)?;
    Ok((soft_ce_core(logits, n, a, target_probs, grad) / n.max(1) as f64) as f32)
}

/// The input checks shared by [`cross_entropy_soft`] and [`cross_entropy_soft_grad`].
fn check_soft_ce(logits: &[f32], n: usize, a: usize, target_probs: &[f32], grad: &[f32]) -> Result<()> {
    check_shape("cross_entropy_soft logits", logits, n, a, grad)?;
    check_len("cross_entropy_soft target_probs", target_probs.len(), n * a)
}

/// [`cross_entropy_soft`]'s gradient alone (the same bits), for callers that discard the
/// loss value (OVI's policy fit): skips the `ln` per row and the loss sum, a serial f64
/// chain over every element.
pub fn cross_entropy_soft_grad(
    logits: &[f32],
    n: usize,
    a: usize,
    target_probs: &[f32],
    grad: &mut [f32],
) -> Result<()> {
    check_soft_ce(logits, n, a, target_probs, grad)?;
    soft_ce_grad_core(logits, n, a, target_probs, grad);
    Ok(())
}

multiversion! {
    /// The checked-input body of [`cross_entropy_soft`]; returns the summed loss.
    fn soft_ce_core(logits: &[f32], n: usize, a: usize, target_probs: &[f32], grad: &mut [f32]) -> f64 {
        soft_ce_by_classes::<true>(logits, n, a, target_probs, grad)
    }
}

multiversion! {
    /// The checked-input body of [`cross_entropy_soft_grad`].
    fn soft_ce_grad_core(logits: &[f32], n: usize, a: usize, target_probs: &[f32], grad: &mut [f32]) {
        soft_ce_by_classes::<false>(logits, n, a, target_probs, grad);
    }
}

/// Common class counts get their own constant-`a` copy so the per-row loops unroll.
#[inline(always)]
fn soft_ce_by_classes<const LOSS: bool>(
    logits: &[f32],
    n: usize,
    a: usize,
    target_probs: &[f32],
    grad: &mut [f32],
) -> f64 {
    match a {
        2 => soft_ce_blocks::<LOSS>(logits, n, 2, target_probs, grad),
        3 => soft_ce_blocks::<LOSS>(logits, n, 3, target_probs, grad),
        4 => soft_ce_blocks::<LOSS>(logits, n, 4, target_probs, grad),
        _ => soft_ce_blocks::<LOSS>(logits, n, a, target_probs, grad),
    }
}

/// Blocks of rows, each step over the whole block so the `exp` (the cost of this loss)
/// vectorizes; per element the operations and their order are those of a row-by-row
/// softmax (`max`, `e = exp(z − max)`, `s = Σ e`, `p = e·(1/s)`, `lse = ln s`), so the
/// result does not depend on the block size. On CartPole's width-2 OVI runs the row-by-row
/// version was 28–38% of the run (perf, Xeon 2.0 GHz); see `ce_blocks` for the same idea.
/// `LOSS = false` computes the gradient only (returns 0).
#[inline(always)]
fn soft_ce_blocks<const LOSS: bool>(
    logits: &[f32],
    n: usize,
    a: usize,
    target_probs: &[f32],
    grad: &mut [f32],
) -> f64 {
    let inv_n = 1.0 / n as f32;
    let mut total = 0.0f64;
    let mut mx = [0.0f32; BLOCK];
    let mut ls = [0.0f32; BLOCK];
    let mut inv = [0.0f32; BLOCK];
    for r0 in (0..n).step_by(BLOCK) {
        let rows = (n - r0).min(BLOCK);
        let z = &logits[r0 * a..(r0 + rows) * a];
        let t = &target_probs[r0 * a..(r0 + rows) * a];
        let g = &mut grad[r0 * a..(r0 + rows) * a];
        exp_block(z, a, g, &mut mx, &mut ls);
        for (v, &s) in inv[..rows].iter_mut().zip(&ls[..rows]) {
            *v = 1.0 / s;
        }
        if LOSS {
            ls[..rows].iter_mut().for_each(|v| *v = ln_f32(*v));
        }
        for (r, ((gr, tr), zr)) in g
            .chunks_exact_mut(a)
            .zip(t.chunks_exact(a))
            .zip(z.chunks_exact(a))
            .enumerate()
        {
            let mut psum = 0.0f32;
            for (&pk, &zk) in tr.iter().zip(zr) {
                if LOSS {
                    total -= (pk * (zk - mx[r] - ls[r])) as f64;
                }
                psum += pk;
            }
            for (gk, &pk) in gr.iter_mut().zip(tr) {
                *gk = (psum * (*gk * inv[r]) - pk) * inv_n;
            }
        }
    }
    total
}
