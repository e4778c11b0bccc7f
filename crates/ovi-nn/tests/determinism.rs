//! Same seed and data → bit-identical trained weights, whichever thread trains and however
//! many train at once (the engine never uses threads itself).

use ovi_nn::{loss, Activation, AdamConfig, Mlp, Trainer};

fn train(seed: u64, w: usize) -> Vec<f32> {
    let n = 300;
    let x: Vec<f32> = (0..n * 4)
        .map(|i| ((i * 7919 % 1000) as f32) * 2e-3 - 1.0)
        .collect();
    let t: Vec<usize> = (0..n).map(|i| (i * 13 % 5) % 3).collect();
    let mlp = Mlp::torch_default(&[4, w, w, 3], Activation::Tanh, seed).unwrap();
    let mut tr = Trainer::new(mlp, AdamConfig::adamw(3e-3, 0.01), n)
        .unwrap()
        .with_max_grad_norm(1.0);
    for _ in 0..30 {
        tr.step(&x, n, |o, g| loss::cross_entropy(o, n, 3, &t, g))
            .unwrap();
    }
    tr.mlp.params().to_vec()
}

#[test]
fn bit_identical_across_threads() {
    for w in [2, 64] {
        let a = train(11, w);
        let handles: Vec<_> = (0..3).map(|_| std::thread::spawn(move || train(11, w))).collect();
        for h in handles {
            let b = h.join().unwrap();
            assert!(
                a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()),
                "width {w}"
            );
        }
        assert_ne!(a, train(12, w), "a different seed gives different weights");
    }
}

/// `step_after_forward` reuses the preceding forward pass only when it was on the same
/// batch with unchanged parameters; either way it gives the same weights as `step`.
#[test]
fn step_after_forward_matches_step() {
    let n = 200;
    let x: Vec<f32> = (0..n * 4)
        .map(|i| ((i * 7919 % 1000) as f32) * 2e-3 - 1.0)
        .collect();
    let other: Vec<f32> = x.iter().map(|v| -v).collect();
    let t: Vec<usize> = (0..n).map(|i| (i * 13 % 5) % 3).collect();
    let mlp = Mlp::torch_default(&[4, 64, 64, 3], Activation::Tanh, 3).unwrap();
    let fresh = || Trainer::new(mlp.clone(), AdamConfig::adam(1e-3), n).unwrap();
    let (mut plain, mut reuse) = (fresh(), fresh());
    for round in 0..4 {
        // Rounds 0 and 2: forward on this batch then step (reused); round 1: forward on a
        // different batch (must not be reused); round 3: a step right after a step.
        let probe = if round == 1 { &other } else { &x };
        let a = plain.forward(probe, n).unwrap().to_vec();
        let b = reuse.forward(probe, n).unwrap().to_vec();
        assert_eq!(a, b);
        for _ in 0..2 {
            plain
                .step(&x, n, |o, g| loss::cross_entropy(o, n, 3, &t, g))
                .unwrap();
            reuse
                .step_after_forward(&x, n, |o, g| loss::cross_entropy(o, n, 3, &t, g))
                .unwrap();
        }
        let same = plain
            .mlp
            .params()
            .iter()
            .zip(reuse.mlp.params())
            .all(|(p, q)| p.to_bits() == q.to_bits());
        assert!(same, "round {round}");
    }
    // And a reused step really skipped nothing it needed: a stale forward (on `other`,
    // then a step on `x` with the same length) is detected by the slice address.
    let mut stale = fresh();
    stale.forward(&other, n).unwrap();
    stale
        .step_after_forward(&x, n, |o, g| loss::cross_entropy(o, n, 3, &t, g))
        .unwrap();
    let mut want = fresh();
    want.step(&x, n, |o, g| loss::cross_entropy(o, n, 3, &t, g))
        .unwrap();
    assert_eq!(stale.mlp.params(), want.mlp.params());
}
