//! TD losses on the selected actions (DQN's MSE and Huber) and plain MSE (PPO's value loss).

use super::{check_index, check_len, check_shape};
use crate::error::Result;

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
