//! Per-phase timing (forward / loss / backward / tanh) of one step at batch 1430:
//! `cargo run --release -p ovi-nn --example prof` (`PROF_W=64` for one width).
use ovi_nn::{loss, Activation, Mlp};
use std::time::Instant;
fn main() {
    let n = 1430;
    let x: Vec<f32> = (0..n * 4)
        .map(|i| ((i * 7919 % 1000) as f32) * 2e-3 - 1.0)
        .collect();
    let targets: Vec<usize> = (0..n).map(|i| (i * 31 % 7) % 2).collect();
    let ws_list: Vec<usize> = std::env::var("PROF_W")
        .map(|s| s.split(',').map(|x| x.parse().unwrap()).collect())
        .unwrap_or(vec![2, 8, 64]);
    for w in ws_list {
        let mlp = Mlp::torch_default(&[4, w, w, 2], Activation::Tanh, 0).unwrap();
        let mut ws = mlp.workspace(n);
        let mut g = vec![0.0; mlp.num_params()];
        let mut d = vec![0.0; n * 2];
        let reps = 2000 / w.max(8) * 8;
        let t = Instant::now();
        for _ in 0..reps {
            mlp.forward(&x, n, &mut ws).unwrap();
        }
        let tf = t.elapsed().as_secs_f64() * 1e6 / reps as f64;
        let out = mlp.forward(&x, n, &mut ws).unwrap().to_vec();
        let t = Instant::now();
        for _ in 0..reps {
            loss::cross_entropy(&out, n, 2, &targets, &mut d).unwrap();
        }
        let tl = t.elapsed().as_secs_f64() * 1e6 / reps as f64;
        let t = Instant::now();
        for _ in 0..reps {
            mlp.backward(&mut ws, &d, &mut g).unwrap();
        }
        let tb = t.elapsed().as_secs_f64() * 1e6 / reps as f64;
        let mut v = vec![0.3f32; n * w];
        let t = Instant::now();
        for _ in 0..reps {
            for x in v.iter_mut() {
                *x = ovi_nn::tanh_f32(*x);
            }
            std::hint::black_box(&mut v);
        }
        let tt = t.elapsed().as_secs_f64() * 1e6 / reps as f64;
        let reps1 = 20000;
        let t = Instant::now();
        for i in 0..reps1 {
            let r = i % n;
            std::hint::black_box(mlp.forward(&x[r * 4..r * 4 + 4], 1, &mut ws).unwrap());
        }
        let t1 = t.elapsed().as_secs_f64() * 1e6 / reps1 as f64;
        println!("w={w} forward(batch 1) {t1:.2}us");
        println!("w={w} forward {tf:.1}us loss {tl:.1}us backward {tb:.1}us tanh(n*w) {tt:.1}us");
    }
}
