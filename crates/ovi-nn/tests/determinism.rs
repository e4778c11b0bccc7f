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
        let handles: Vec<_> = (0..3)
            .map(|_| std::thread::spawn(move || train(11, w)))
            .collect();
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
