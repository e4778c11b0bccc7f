//! Losses as "value + gradient with respect to the network output", plus softmax helpers.
//!
//! Every loss takes the row-major network output `[n × a]`, returns the scalar loss (summed
//! in f64, reduced by the mean over rows as PyTorch's default `reduction='mean'`), and
//! OVERWRITES `grad` (same shape) with dL/d(output), ready for [`crate::Mlp::backward`].
//! None allocates. Shapes and labels are checked; violations are [`NnError`]s.
//! [`cross_entropy_soft_grad`] is the one gradient-only variant (same gradient bits, no
//! loss value), for the hot loop that discards it.

use crate::error::{check_len, NnError, Result};
use crate::simd::{exp_f32, ln_f32, multiversion};

fn check_shape(what: &'static str, out: &[f32], n: usize, a: usize, grad: &[f32]) -> Result<()> {
    if a == 0 {
        return Err(NnError::Value {
            what,
            msg: "zero output columns".into(),
        });
    }
    check_len(what, out.len(), n * a)?;
    check_len("grad", grad.len(), n * a)
}

fn check_index(what: &'static str, row: usize, index: usize, len: usize) -> Result<()> {
    if index < len {
        Ok(())
    } else {
        Err(NnError::Index {
            what,
            row,
            index,
            len,
        })
    }
}

/// Writes softmax(`z`) into `p` (numerically stable; same length) and returns
/// `(max, log Σ exp(z − max))`, so `log_softmax(z)_k = z_k − max − lse`.
#[inline]
fn softmax_into(z: &[f32], p: &mut [f32]) -> (f32, f32) {
    let max = z.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    let mut s = 0.0f32;
    for (pk, &zk) in p.iter_mut().zip(z) {
        let e = exp_f32(zk - max);
        *pk = e;
        s += e;
    }
    let inv = 1.0 / s;
    p.iter_mut().for_each(|v| *v *= inv);
    (max, ln_f32(s))
}

/// Softmax of one row into `out`.
pub fn softmax_row(logits: &[f32], out: &mut [f32]) -> Result<()> {
    check_len("softmax out", out.len(), logits.len())?;
    if !logits.is_empty() {
        softmax_into(logits, out);
    }
    Ok(())
}

/// Log-softmax of one row into `out` (`z − max − log Σ exp(z − max)`, as torch).
pub fn log_softmax_row(logits: &[f32], out: &mut [f32]) -> Result<()> {
    check_len("log_softmax out", out.len(), logits.len())?;
    if logits.is_empty() {
        return Ok(());
    }
    let (max, lse) = softmax_into(logits, out);
    for (o, &z) in out.iter_mut().zip(logits) {
        *o = z - max - lse;
    }
    Ok(())
}

/// Row-wise softmax of a row-major `[n × a]` matrix.
pub fn softmax(logits: &[f32], a: usize, out: &mut [f32]) -> Result<()> {
    check_len("softmax out", out.len(), logits.len())?;
    if a == 0 || !logits.len().is_multiple_of(a) {
        return Err(NnError::Value {
            what: "softmax columns",
            msg: format!("{a} does not divide {}", logits.len()),
        });
    }
    softmax_core(logits, a, out);
    Ok(())
}

multiversion! {
    /// The checked-input body of [`softmax`]: blocks of rows with the `exp` over the whole
    /// block (as the blocked losses), the same operations per element as [`softmax_into`]
    /// (so the same bits) without its unused `ln`. Row-by-row it was ≈ 2.6% of a
    /// `gym-grid` sweep (perf; OVI's π_k probabilities once per inner iteration).
    fn softmax_core(logits: &[f32], a: usize, out: &mut [f32]) {
        let mut mx = [0.0f32; BLOCK];
        let mut sums = [0.0f32; BLOCK];
        for (z, p) in logits.chunks(BLOCK * a).zip(out.chunks_mut(BLOCK * a)) {
            exp_block(z, a, p, &mut mx, &mut sums);
            for (pr, &s) in p.chunks_exact_mut(a).zip(&sums) {
                let inv = 1.0 / s;
                pr.iter_mut().for_each(|v| *v *= inv);
            }
        }
    }
}

/// Row-wise softmax of a row-major `[n × a]` matrix in place, with the platform's `expf`
/// (`f32::exp`) rather than [`softmax`]'s polynomial. OVI's and SPOIL's policy targets
/// (softmax(ηQ), the mirror-ascent target) have always been computed this way; moving them to
/// the fast kernel would change the last bits of every recorded OVI and SPOIL result.
pub fn softmax_in_place_libm(x: &mut [f32], a: usize) -> Result<()> {
    if a == 0 || !x.len().is_multiple_of(a) {
        return Err(NnError::Value {
            what: "softmax columns",
            msg: format!("{a} does not divide {}", x.len()),
        });
    }
    for row in x.chunks_exact_mut(a) {
        let m = row.iter().copied().fold(f32::NEG_INFINITY, f32::max);
        let mut s = 0.0f32;
        for v in row.iter_mut() {
            *v = (*v - m).exp();
            s += *v;
        }
        let inv = 1.0 / s;
        row.iter_mut().for_each(|v| *v *= inv);
    }
    Ok(())
}

/// Row-wise log-softmax of a row-major `[n × a]` matrix.
pub fn log_softmax(logits: &[f32], a: usize, out: &mut [f32]) -> Result<()> {
    check_len("log_softmax out", out.len(), logits.len())?;
    if a == 0 || !logits.len().is_multiple_of(a) {
        return Err(NnError::Value {
            what: "log_softmax columns",
            msg: format!("{a} does not divide {}", logits.len()),
        });
    }
    for (z, o) in logits.chunks_exact(a).zip(out.chunks_exact_mut(a)) {
        log_softmax_row(z, o)?;
    }
    Ok(())
}

/// Index of the largest element (the first one on ties, as `torch.argmax`); NaN is never
/// chosen over a number. 0 for an empty row.
pub fn argmax(row: &[f32]) -> usize {
    let mut best = 0;
    for (i, &v) in row.iter().enumerate() {
        if v > row[best] || row[best].is_nan() && !v.is_nan() {
            best = i;
        }
    }
    best
}

/// Samples an action from categorical logits by inverting the CDF at `u ∈ [0, 1)`
/// (the caller supplies `u` from its own seeded RNG, so sampling is deterministic).
/// Allocation-free: the running softmax is recomputed on the fly.
pub fn sample_from_logits(logits: &[f32], u: f64) -> usize {
    if logits.is_empty() {
        return 0;
    }
    let max = logits.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    let total: f64 = logits.iter().map(|&z| ((z - max) as f64).exp()).sum();
    let target = u.clamp(0.0, 1.0) * total;
    let mut acc = 0.0f64;
    for (k, &z) in logits.iter().enumerate() {
        acc += ((z - max) as f64).exp();
        if target < acc {
            return k;
        }
    }
    // u·total landed at the very end through rounding: the last action with mass.
    logits
        .iter()
        .rposition(|&z| z > f32::NEG_INFINITY)
        .unwrap_or(logits.len() - 1)
}

/// Rows per block in [`cross_entropy`]: the block's exp and ln run as whole-slice
/// vector loops instead of per-row scalar calls (the width-2 step's largest cost).
const BLOCK: usize = 64;

/// `F.cross_entropy(logits, targets)`: mean over rows of −log softmax(z)[target].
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

/// The shared first half of the blocked losses, for one block of rows of `z` (`a`
/// columns): `mx[r]` = the row's max, `e = exp(z − mx[r])` into `e`, `sums[r]` = Σ_k e_k
/// summed in column order — exactly the operations of a row-by-row softmax before its
/// normalization, with the `exp` over the whole block so it vectorizes.
#[inline(always)]
fn exp_block(z: &[f32], a: usize, e: &mut [f32], mx: &mut [f32; BLOCK], sums: &mut [f32; BLOCK]) {
    for ((zr, er), m) in z.chunks_exact(a).zip(e.chunks_exact_mut(a)).zip(mx.iter_mut()) {
        *m = zr.iter().copied().fold(f32::NEG_INFINITY, f32::max);
        for (ek, &zk) in er.iter_mut().zip(zr) {
            *ek = zk - *m;
        }
    }
    e.iter_mut().for_each(|v| *v = exp_f32(*v));
    for (er, s) in e.chunks_exact(a).zip(sums.iter_mut()) {
        let mut acc = 0.0f32;
        for &ek in er {
            acc += ek;
        }
        *s = acc;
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

#[allow(clippy::too_many_arguments)]
fn selected_td(
    what: &'static str,
    q: &[f32],
    n: usize,
    a: usize,
    actions: &[usize],
    targets: &[f32],
    grad: &mut [f32],
    f: impl Fn(f32) -> (f32, f32),
) -> Result<f32> {
    check_shape(what, q, n, a, grad)?;
    check_len("td actions", actions.len(), n)?;
    check_len("td targets", targets.len(), n)?;
    let inv_n = 1.0 / n as f32;
    let mut total = 0.0f64;
    for (i, ((qr, g), (&act, &t))) in q
        .chunks_exact(a)
        .zip(grad.chunks_exact_mut(a))
        .zip(actions.iter().zip(targets))
        .enumerate()
    {
        check_index("td actions", i, act, a)?;
        g.fill(0.0);
        let (l, dl) = f(qr[act] - t);
        total += l as f64;
        g[act] = dl * inv_n;
    }
    Ok((total / n.max(1) as f64) as f32)
}

/// `F.mse_loss(q.gather(1, actions), targets)`: TD regression on the chosen actions.
pub fn mse_selected(
    q: &[f32],
    n: usize,
    a: usize,
    actions: &[usize],
    targets: &[f32],
    grad: &mut [f32],
) -> Result<f32> {
    selected_td("mse_selected q", q, n, a, actions, targets, grad, |d| {
        (d * d, 2.0 * d)
    })
}

/// `F.smooth_l1_loss(q.gather(1, actions), targets)` (beta = 1; SB3's DQN loss):
/// ½d² for |d| < 1, |d| − ½ otherwise.
pub fn huber_selected(
    q: &[f32],
    n: usize,
    a: usize,
    actions: &[usize],
    targets: &[f32],
    grad: &mut [f32],
) -> Result<f32> {
    selected_td("huber_selected q", q, n, a, actions, targets, grad, |d| {
        if d.abs() < 1.0 {
            (0.5 * d * d, d)
        } else {
            (d.abs() - 0.5, d.signum())
        }
    })
}

/// `F.mse_loss(output, target)` over every element (any shape, flattened): mean of
/// (output − target)², gradient 2(output − target)/len.
pub fn mse(output: &[f32], target: &[f32], grad: &mut [f32]) -> Result<f32> {
    let n = output.len();
    check_len("mse target", target.len(), n)?;
    check_len("grad", grad.len(), n)?;
    let inv_n = 1.0 / n as f32;
    let mut total = 0.0f64;
    for ((g, &v), &r) in grad.iter_mut().zip(output).zip(target) {
        let d = v - r;
        total += (d * d) as f64;
        *g = 2.0 * d * inv_n;
    }
    Ok((total / n.max(1) as f64) as f32)
}

/// `F.mse_loss(returns, values)` for a value head `[n × 1]` (SB3 PPO's value loss,
/// before `vf_coef`). Gradient 2(v − r)/n.
pub fn value_mse(values: &[f32], returns: &[f32], grad: &mut [f32]) -> Result<f32> {
    mse(values, returns, grad)
}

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

#[cfg(test)]
mod tests {
    use super::*;

    /// The blocked soft cross-entropy equals the row-by-row computation bit for bit, for
    /// the specialized class counts and a generic one, across a partial last block.
    #[test]
    fn soft_cross_entropy_blocks_match_rows() {
        for a in [2usize, 3, 4, 11] {
            let n = 2 * BLOCK + 7;
            let z: Vec<f32> = (0..n * a)
                .map(|i| ((i * 7919 % 997) as f32) * 0.37 - 150.0)
                .collect();
            let mut t: Vec<f32> = (0..n * a).map(|i| ((i * 31 % 13) as f32) + 0.5).collect();
            for row in t.chunks_exact_mut(a) {
                let s: f32 = row.iter().sum();
                row.iter_mut().for_each(|v| *v /= s);
            }
            let mut g = vec![0.0f32; n * a];
            let loss = cross_entropy_soft(&z, n, a, &t, &mut g).unwrap();
            let inv_n = 1.0 / n as f32;
            let (mut want, mut total) = (vec![0.0f32; n * a], 0.0f64);
            for ((zr, gr), tr) in z
                .chunks_exact(a)
                .zip(want.chunks_exact_mut(a))
                .zip(t.chunks_exact(a))
            {
                let (max, lse) = softmax_into(zr, gr);
                let mut psum = 0.0f32;
                for (&pk, &zk) in tr.iter().zip(zr) {
                    total -= (pk * (zk - max - lse)) as f64;
                    psum += pk;
                }
                for (gk, &pk) in gr.iter_mut().zip(tr) {
                    *gk = (psum * *gk - pk) * inv_n;
                }
            }
            let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&g), bits(&want), "gradient, a = {a}");
            assert_eq!(loss, (total / n as f64) as f32, "a = {a}");
            let mut g_only = vec![0.0f32; n * a];
            cross_entropy_soft_grad(&z, n, a, &t, &mut g_only).unwrap();
            assert_eq!(bits(&g_only), bits(&want), "gradient-only, a = {a}");
            // The blocked `softmax` equals the row-by-row one bit for bit.
            let (mut p, mut p_rows) = (vec![0.0f32; n * a], vec![0.0f32; n * a]);
            softmax(&z, a, &mut p).unwrap();
            for (zr, pr) in z.chunks_exact(a).zip(p_rows.chunks_exact_mut(a)) {
                softmax_into(zr, pr);
            }
            assert_eq!(bits(&p), bits(&p_rows), "softmax, a = {a}");
        }
    }

    #[test]
    fn helpers() {
        let z = [1.0f32, 3.0, 2.0];
        let mut p = [0.0; 3];
        softmax_row(&z, &mut p).unwrap();
        assert!((p.iter().sum::<f32>() - 1.0).abs() < 1e-6);
        let mut lp = [0.0; 3];
        log_softmax_row(&z, &mut lp).unwrap();
        for (a, b) in p.iter().zip(lp) {
            assert!((a.ln() - b).abs() < 1e-6);
        }
        assert_eq!(argmax(&z), 1);
        assert_eq!(argmax(&[2.0, 2.0]), 0);
        assert_eq!(argmax(&[f32::NAN, 1.0]), 1);
        // Inverse CDF: u below p0 → 0, just above p0+p1 → 2.
        assert_eq!(sample_from_logits(&z, 0.0), 0);
        assert_eq!(sample_from_logits(&z, (p[0] as f64) * 0.999), 0);
        assert_eq!(sample_from_logits(&z, (p[0] + p[1]) as f64 * 1.0001), 2);
        assert_eq!(sample_from_logits(&z, 0.999_999_999), 2);
        assert_eq!(sample_from_logits(&[0.0, f32::NEG_INFINITY], 0.9999999), 0);
    }

    #[test]
    fn errors_name_the_argument() {
        let mut g = [0.0; 4];
        let e = cross_entropy(&[0.0; 4], 2, 2, &[0, 2], &mut g).unwrap_err();
        assert_eq!(e.to_string(), "cross_entropy targets[1] = 2 is out of range 0..2");
        let e = cross_entropy(&[0.0; 4], 2, 2, &[0], &mut g).unwrap_err();
        assert!(e.to_string().contains("cross_entropy targets"), "{e}");
        assert!(ppo_clipped(&[0.0; 4], 2, 2, &[0, 1], &[0.0; 2], &[0.0; 2], -0.1, 0.0, &mut g).is_err());
    }

    #[test]
    fn sampling_frequencies_match_softmax() {
        let z = [0.5f32, -1.0, 1.5, 0.0];
        let mut p = [0.0; 4];
        softmax_row(&z, &mut p).unwrap();
        let mut counts = [0usize; 4];
        let m = 100_000;
        for i in 0..m {
            counts[sample_from_logits(&z, (i as f64 + 0.5) / m as f64)] += 1;
        }
        for k in 0..4 {
            assert!((counts[k] as f64 / m as f64 - p[k] as f64).abs() < 1e-4);
        }
    }
}
