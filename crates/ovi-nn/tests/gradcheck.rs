//! Central finite-difference checks of every loss (w.r.t. the network output) and of the
//! backward pass of every layer type (w.r.t. all parameters), in f32 with a step and a
//! tolerance sized for f32 rounding: |fd − analytic| ≤ 2e-3 + 2e-2·|analytic|.

use ovi_nn::{loss, Activation, Mlp};

fn pseudo(i: usize, scale: f32) -> f32 {
    // Deterministic, irregular values in (−scale, scale).
    let v = ((i as u64 * 2654435761 + 12345) % 10007) as f32 / 10007.0;
    (2.0 * v - 1.0) * scale
}

fn check(what: &str, x0: &[f32], analytic: &[f32], h: f32, f: impl Fn(&[f32]) -> f32) {
    check_kinks(what, x0, analytic, h, false, f)
}

/// With `kinks`, coordinates whose one-sided differences disagree (a ReLU switched inside
/// the step) are skipped; at most 5% may be.
fn check_kinks(
    what: &str,
    x0: &[f32],
    analytic: &[f32],
    h: f32,
    kinks: bool,
    f: impl Fn(&[f32]) -> f32,
) {
    let mut x = x0.to_vec();
    let mut max_abs = 0.0f32;
    let mut skipped = 0;
    let f0 = f(&x) as f64;
    for i in 0..x.len() {
        let orig = x[i];
        x[i] = orig + h;
        let fp = f(&x) as f64;
        x[i] = orig - h;
        let fm = f(&x) as f64;
        x[i] = orig;
        let fd = ((fp - fm) / (2.0 * h as f64)) as f32;
        let a = analytic[i];
        let (right, left) = ((fp - f0) / h as f64, (f0 - fm) / h as f64);
        if kinks && (right - left).abs() > 2e-3 * (1.0 + right.abs()) {
            skipped += 1;
            continue;
        }
        assert!(
            (fd - a).abs() <= 2e-3 + 2e-2 * a.abs(),
            "{what}[{i}]: finite difference {fd} vs analytic {a}"
        );
        max_abs = max_abs.max(a.abs());
    }
    assert!(
        max_abs > 1e-3,
        "{what}: gradient is trivially zero, check is vacuous"
    );
    assert!(
        skipped * 20 <= x.len(),
        "{what}: {skipped} of {} coordinates at kinks",
        x.len()
    );
}

const N: usize = 6;
const A: usize = 4;

fn logits() -> Vec<f32> {
    (0..N * A).map(|i| pseudo(i, 2.0)).collect()
}

#[test]
fn cross_entropy_hard_and_soft() {
    let z = logits();
    let t: Vec<usize> = (0..N).map(|i| (i * 3) % A).collect();
    let mut g = vec![0.0; N * A];
    loss::cross_entropy(&z, N, A, &t, &mut g).unwrap();
    check("cross_entropy", &z, &g, 1e-2, |z| {
        loss::cross_entropy(z, N, A, &t, &mut [0.0; N * A]).unwrap()
    });
    // Soft targets, rows not summing to one (the gradient keeps the Σp factor).
    let p: Vec<f32> = (0..N * A).map(|i| pseudo(i + 99, 0.5) + 0.5).collect();
    loss::cross_entropy_soft(&z, N, A, &p, &mut g).unwrap();
    check("cross_entropy_soft", &z, &g, 1e-2, |z| {
        loss::cross_entropy_soft(z, N, A, &p, &mut [0.0; N * A]).unwrap()
    });
}

#[test]
fn ovi_linear_objective() {
    let q = logits();
    let ae: Vec<usize> = (0..N).map(|i| (i * 5 + 1) % A).collect();
    let mut pi: Vec<f32> = (0..N * A).map(|i| pseudo(i + 7, 0.5) + 0.5).collect();
    for row in pi.chunks_exact_mut(A) {
        let s: f32 = row.iter().sum();
        row.iter_mut().for_each(|v| *v /= s);
    }
    let mut g = vec![0.0; N * A];
    loss::ovi_linear_loss(&q, N, A, &ae, &pi, &mut g).unwrap();
    check("ovi_linear_loss", &q, &g, 1e-2, |q| {
        loss::ovi_linear_loss(q, N, A, &ae, &pi, &mut [0.0; N * A]).unwrap()
    });
}

#[test]
fn td_losses() {
    let q = logits();
    let act: Vec<usize> = (0..N).map(|i| (i * 7 + 2) % A).collect();
    // Huber differences away from ±1 (its kink in the second derivative) and 0.
    let tgt: Vec<f32> = (0..N)
        .map(|i| q[i * A + act[i]] + [0.4, -2.0, 1.6, -0.3, 3.0, -0.7][i])
        .collect();
    let mut g = vec![0.0; N * A];
    loss::mse_selected(&q, N, A, &act, &tgt, &mut g).unwrap();
    check("mse_selected", &q, &g, 1e-2, |q| {
        loss::mse_selected(q, N, A, &act, &tgt, &mut [0.0; N * A]).unwrap()
    });
    loss::huber_selected(&q, N, A, &act, &tgt, &mut g).unwrap();
    check("huber_selected", &q, &g, 1e-2, |q| {
        loss::huber_selected(q, N, A, &act, &tgt, &mut [0.0; N * A]).unwrap()
    });
    let v: Vec<f32> = (0..N).map(|i| pseudo(i, 3.0)).collect();
    let r: Vec<f32> = (0..N).map(|i| pseudo(i + 50, 3.0)).collect();
    let mut gv = vec![0.0; N];
    loss::value_mse(&v, &r, &mut gv).unwrap();
    check("value_mse", &v, &gv, 1e-2, |v| {
        loss::value_mse(v, &r, &mut [0.0; N]).unwrap()
    });
}

#[test]
fn ppo_surrogate_and_entropy() {
    let z = logits();
    let act: Vec<usize> = (0..N).map(|i| (i * 3 + 1) % A).collect();
    let mut lp = vec![0.0; N * A];
    loss::log_softmax(&z, A, &mut lp).unwrap();
    // Ratios exp(shift): inside the clip range, clipped above and below, away from edges.
    let shifts = [0.05f32, 0.4, -0.45, -0.1, 0.3, 0.0];
    let old: Vec<f32> = (0..N).map(|i| lp[i * A + act[i]] - shifts[i]).collect();
    let adv = [1.0f32, -0.5, 2.0, -1.5, 0.7, 1.2];
    for ent_coef in [0.0f32, 0.5] {
        let mut g = vec![0.0; N * A];
        let r = loss::ppo_clipped(&z, N, A, &act, &old, &adv, 0.2, ent_coef, &mut g).unwrap();
        assert!(r.clip_fraction > 0.0 && r.clip_fraction < 1.0);
        check(
            &format!("ppo_clipped ent_coef={ent_coef}"),
            &z,
            &g,
            2e-3,
            |z| {
                loss::ppo_clipped(z, N, A, &act, &old, &adv, 0.2, ent_coef, &mut [0.0; N * A])
                    .unwrap()
                    .loss
            },
        );
    }
}

#[test]
fn mlp_backward_every_layer() {
    for act in [Activation::Tanh, Activation::Relu] {
        // Batch 40 with widths ≥ 32 exercises the faer path (tanh only: with ~2700 ReLU
        // units some always sit within a finite-difference step of their kink; ReLU's
        // large case is covered by the PyTorch golden test).
        for (sizes, n) in [
            (vec![3usize, 5, 4, 2], 7usize),
            (vec![5, 33, 34, 3], 40),
            (vec![2, 3], 4),
        ] {
            if act == Activation::Relu && n == 40 {
                continue;
            }
            let mut m = Mlp::torch_default(&sizes, act, 3).unwrap();
            let x: Vec<f32> = (0..n * sizes[0]).map(|i| pseudo(i, 1.5)).collect();
            let dout = m.output_dim();
            let c: Vec<f32> = (0..n * dout).map(|i| pseudo(i + 1000, 1.0)).collect();
            let mut ws = m.workspace(n);
            m.forward(&x, n, &mut ws).unwrap();
            let mut g = vec![0.0; m.num_params()];
            m.backward(&mut ws, &c, &mut g).unwrap();
            // Accumulation: a second backward adds the same gradient again.
            let mut g2 = g.clone();
            m.backward(&mut ws, &c, &mut g2).unwrap();
            for (a, b) in g.iter().zip(&g2) {
                assert!((2.0 * a - b).abs() <= 1e-6 * a.abs().max(1.0));
            }
            let p0 = m.params().to_vec();
            let label = format!("{:?} {}", sizes, act.name());
            let f = |p: &[f32]| -> f32 {
                let mut mm = m.clone();
                mm.set_params(p).unwrap();
                let mut w = mm.workspace(n);
                let out = mm.forward(&x, n, &mut w).unwrap();
                out.iter().zip(&c).map(|(o, c)| (o * c) as f64).sum::<f64>() as f32
            };
            // ReLU: a small step so no pre-activation crosses its kink.
            let h = if act == Activation::Relu { 1e-3 } else { 1e-2 };
            check_kinks(&label, &p0, &g, h, act == Activation::Relu, f);
            m.set_params(&p0).unwrap();
        }
    }
}
