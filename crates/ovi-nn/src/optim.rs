//! Adam / AdamW with `torch.optim.Adam(W)`'s exact update order, and `clip_grad_norm_`.

use crate::error::{check_len, NnError, Result};

/// Hyper-parameters of [`Adam`]; defaults are PyTorch's (`lr=1e-3, betas=(0.9, 0.999),
/// eps=1e-8, weight_decay=0`). Scalars are f64 because PyTorch computes the bias
/// corrections and step size in Python floats before casting them to the tensor dtype.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AdamConfig {
    pub lr: f64,
    pub beta1: f64,
    pub beta2: f64,
    pub eps: f64,
    pub weight_decay: f64,
    /// `false`: Adam's L2 penalty (grad += wd·θ). `true`: AdamW's decoupled decay
    /// (θ ← θ·(1 − lr·wd) before the update).
    pub decoupled_weight_decay: bool,
}

impl Default for AdamConfig {
    fn default() -> Self {
        AdamConfig {
            lr: 1e-3,
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
            weight_decay: 0.0,
            decoupled_weight_decay: false,
        }
    }
}

impl AdamConfig {
    /// `torch.optim.Adam(lr=lr)`.
    pub fn adam(lr: f64) -> Self {
        AdamConfig {
            lr,
            ..Default::default()
        }
    }
    /// `torch.optim.AdamW(lr=lr, weight_decay=wd)` (PyTorch's AdamW default wd is 0.01).
    pub fn adamw(lr: f64, weight_decay: f64) -> Self {
        AdamConfig {
            lr,
            weight_decay,
            decoupled_weight_decay: true,
            ..Default::default()
        }
    }

    fn validate(&self) -> Result<()> {
        let bad = |what: &'static str, msg: String| Err(NnError::Value { what, msg });
        if !(self.lr >= 0.0 && self.lr.is_finite()) {
            return bad("lr", format!("{} (must be finite and ≥ 0)", self.lr));
        }
        if !(0.0..1.0).contains(&self.beta1) {
            return bad("beta1", format!("{} (must be in [0, 1))", self.beta1));
        }
        if !(0.0..1.0).contains(&self.beta2) {
            return bad("beta2", format!("{} (must be in [0, 1))", self.beta2));
        }
        if !(self.eps >= 0.0 && self.eps.is_finite()) {
            return bad("eps", format!("{} (must be finite and ≥ 0)", self.eps));
        }
        if !(self.weight_decay >= 0.0 && self.weight_decay.is_finite()) {
            return bad(
                "weight_decay",
                format!("{} (must be finite and ≥ 0)", self.weight_decay),
            );
        }
        Ok(())
    }
}

/// Adam state for one flat parameter vector. One `Adam` per network is equivalent to one
/// torch optimizer over several networks (the update is element-wise and every parameter
/// takes the same number of steps), e.g. SB3's single optimizer over policy + value nets.
#[derive(Clone, Debug)]
pub struct Adam {
    cfg: AdamConfig,
    m: Vec<f32>,
    v: Vec<f32>,
    step: u64,
}

impl Adam {
    pub fn new(num_params: usize, cfg: AdamConfig) -> Result<Self> {
        cfg.validate()?;
        Ok(Adam {
            cfg,
            m: vec![0.0; num_params],
            v: vec![0.0; num_params],
            step: 0,
        })
    }
    pub fn config(&self) -> &AdamConfig {
        &self.cfg
    }
    /// Changes the learning rate for the following steps (schedules).
    pub fn set_lr(&mut self, lr: f64) -> Result<()> {
        let cfg = AdamConfig { lr, ..self.cfg };
        cfg.validate()?;
        self.cfg = cfg;
        Ok(())
    }
    /// Steps taken so far.
    pub fn steps(&self) -> u64 {
        self.step
    }
    /// First and second moment buffers (`exp_avg`, `exp_avg_sq`).
    pub fn moments(&self) -> (&[f32], &[f32]) {
        (&self.m, &self.v)
    }
    /// Forgets all state (as a freshly built optimizer).
    pub fn reset(&mut self) {
        self.m.fill(0.0);
        self.v.fill(0.0);
        self.step = 0;
    }

    /// One update, in `torch.optim.adam._single_tensor_adam`'s order (the CPU default):
    /// ```text
    /// [Adam]  g ← g + wd·θ          [AdamW]  θ ← θ·(1 − lr·wd)
    /// m ← m + (1−β1)(g − m)          (lerp_)
    /// v ← v·β2 + ((1−β2)·g)·g        (mul_, addcmul_)
    /// denom ← √v / √(1−β2ᵗ) + eps    (scalars from f64, cast to f32)
    /// θ ← θ + (−lr/(1−β1ᵗ)) · (m / denom)   (addcdiv_)
    /// ```
    /// Never allocates.
    pub fn step(&mut self, params: &mut [f32], grads: &[f32]) -> Result<()> {
        check_len("adam params", params.len(), self.m.len())?;
        check_len("adam grads", grads.len(), self.m.len())?;
        self.step += 1;
        let c = self.cfg;
        let t = self.step as f64;
        let bc1 = 1.0 - c.beta1.powf(t);
        let bc2 = 1.0 - c.beta2.powf(t);
        let step_size = -(c.lr / bc1) as f32;
        let bc2_sqrt = bc2.sqrt() as f32;
        let w1 = (1.0 - c.beta1) as f32;
        let beta2 = c.beta2 as f32;
        let w2 = (1.0 - c.beta2) as f32;
        let eps = c.eps as f32;
        let wd = c.weight_decay as f32;
        let decay = (1.0 - c.lr * c.weight_decay) as f32;
        let l2 = c.weight_decay != 0.0 && !c.decoupled_weight_decay;
        let decoupled = c.weight_decay != 0.0 && c.decoupled_weight_decay;
        for (((p, &g0), m), v) in params
            .iter_mut()
            .zip(grads)
            .zip(self.m.iter_mut())
            .zip(self.v.iter_mut())
        {
            let g = if l2 { g0 + wd * *p } else { g0 };
            if decoupled {
                *p *= decay;
            }
            *m += w1 * (g - *m);
            *v = *v * beta2 + w2 * g * g;
            let denom = v.sqrt() / bc2_sqrt + eps;
            *p += step_size * (*m / denom);
        }
        Ok(())
    }
}

/// `torch.nn.utils.clip_grad_norm_(params, max_norm)` over one flat gradient buffer:
/// total 2-norm, `coef = max_norm / (norm + 1e-6)`, gradients scaled by `coef` only if
/// `coef < 1`. Returns the total norm before clipping.
pub fn clip_grad_norm(grads: &mut [f32], max_norm: f32) -> f32 {
    clip_grad_norm_multi(&mut [grads], max_norm)
}

/// [`clip_grad_norm`] with one total norm over several buffers (e.g. the policy and value
/// networks that SB3's PPO clips together).
pub fn clip_grad_norm_multi(grads: &mut [&mut [f32]], max_norm: f32) -> f32 {
    let sq: f64 = grads
        .iter()
        .flat_map(|g| g.iter())
        .map(|&x| x as f64 * x as f64)
        .sum();
    let norm = sq.sqrt() as f32;
    let coef = max_norm / (norm + 1e-6);
    if coef < 1.0 {
        for g in grads.iter_mut() {
            g.iter_mut().for_each(|x| *x *= coef);
        }
    }
    norm
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_adam_step_moves_by_lr_times_sign() {
        // With bias correction, step 1 moves every coordinate by ≈ lr·sign(g).
        let mut p = vec![1.0f32, -2.0, 0.5];
        let g = [0.3f32, -4.0, 1e-3];
        let mut opt = Adam::new(3, AdamConfig::adam(0.01)).unwrap();
        opt.step(&mut p, &g).unwrap();
        let want = [1.0 - 0.01, -2.0 + 0.01, 0.5 - 0.01];
        for (a, b) in p.iter().zip(want) {
            assert!((a - b).abs() < 1e-5, "{a} vs {b}");
        }
        assert_eq!(opt.steps(), 1);
    }

    #[test]
    fn rejects_bad_config() {
        assert!(Adam::new(
            1,
            AdamConfig {
                beta1: 1.0,
                ..Default::default()
            }
        )
        .is_err());
        assert!(Adam::new(1, AdamConfig::adam(-1.0)).is_err());
        assert!(Adam::new(
            1,
            AdamConfig {
                eps: f64::NAN,
                ..Default::default()
            }
        )
        .is_err());
        let mut opt = Adam::new(2, AdamConfig::default()).unwrap();
        assert!(opt.step(&mut [0.0; 3], &[0.0; 3]).is_err());
    }

    #[test]
    fn clip_only_when_above() {
        let mut g = vec![3.0f32, 4.0];
        assert_eq!(clip_grad_norm(&mut g, 10.0), 5.0);
        assert_eq!(g, vec![3.0, 4.0]);
        let n = clip_grad_norm(&mut g, 1.0);
        assert_eq!(n, 5.0);
        let after = (g[0] * g[0] + g[1] * g[1]).sqrt();
        assert!((after - 1.0).abs() < 1e-5);
    }
}
