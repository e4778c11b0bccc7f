//! A training step allocates nothing after warm-up: counted with a global allocator.
//! Runs without libtest's harness (`harness = false`): the harness's own thread may
//! allocate at any moment, so the process must be single-threaded for an exact count.

use ovi_nn::{loss, Activation, AdamConfig, Mlp, Trainer};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

fn note() {
    ALLOCS.fetch_add(1, Ordering::SeqCst);
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        note();
        unsafe { System.alloc(l) }
    }
    unsafe fn alloc_zeroed(&self, l: Layout) -> *mut u8 {
        note();
        unsafe { System.alloc_zeroed(l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        note();
        unsafe { System.realloc(p, l, n) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn batch(n: usize, d: usize) -> Vec<f32> {
    (0..n * d)
        .map(|i| ((i * 7919 % 1000) as f32) * 2e-3 - 1.0)
        .collect()
}

fn main() {
    training_steps_do_not_allocate();
    // The closing line CI runners look for.
    println!("test result: ok. 1 passed; 0 failed");
}

fn training_steps_do_not_allocate() {
    // Widths 2 and 8 take the own kernels, 16 and 64 faer; batch 1430 as in OVI, 64 as
    // PPO, 1 as acting in an environment.
    for &(w, n) in &[
        (2usize, 1430usize),
        (8, 1430),
        (16, 1430),
        (64, 1430),
        (64, 64),
        (64, 1),
    ] {
        let mlp = Mlp::torch_default(&[4, w, w, 2], Activation::Tanh, 1).unwrap();
        let mut tr = Trainer::new(mlp, AdamConfig::adam(1e-3), n)
            .unwrap()
            .with_max_grad_norm(0.5);
        let x = batch(n, 4);
        let targets: Vec<usize> = (0..n).map(|i| i % 2).collect();
        let pi: Vec<f32> = (0..n * 2)
            .map(|i| if i % 2 == 0 { 0.3 } else { 0.7 })
            .collect();
        let old_lp = vec![-0.7f32; n];
        let adv: Vec<f32> = (0..n).map(|i| (i % 5) as f32 - 2.0).collect();
        let tq = vec![0.5f32; n];
        let run = |tr: &mut Trainer| {
            tr.step(&x, n, |o, g| loss::cross_entropy(o, n, 2, &targets, g))
                .unwrap();
            tr.step(&x, n, |o, g| {
                loss::ovi_linear_loss(o, n, 2, &targets, &pi, g)
            })
            .unwrap();
            tr.step(&x, n, |o, g| {
                loss::ppo_clipped(o, n, 2, &targets, &old_lp, &adv, 0.2, 0.01, g)
            })
            .unwrap();
            tr.step(&x, n, |o, g| {
                loss::huber_selected(o, n, 2, &targets, &tq, g)
            })
            .unwrap();
            tr.step(&x, n, |o, g| loss::cross_entropy_soft(o, n, 2, &pi, g))
                .unwrap();
        };
        run(&mut tr);
        run(&mut tr);
        let before = ALLOCS.load(Ordering::SeqCst);
        for _ in 0..5 {
            run(&mut tr);
        }
        // Smaller batches than the workspace was sized for also reuse it.
        let k = n.min(10);
        tr.step(&x[..k * 4], k, |o, g| {
            loss::cross_entropy(o, k, 2, &targets[..k], g)
        })
        .unwrap();
        let after = ALLOCS.load(Ordering::SeqCst);
        assert_eq!(
            after - before,
            0,
            "width {w}, batch {n}: {} allocations in 26 steps",
            after - before
        );
        // The counter works: growing past the workspace does allocate.
        let big = batch(2 * n, 4);
        let t2: Vec<usize> = vec![0; 2 * n];
        tr.step(&big, 2 * n, |o, g| loss::cross_entropy(o, 2 * n, 2, &t2, g))
            .unwrap();
        assert!(ALLOCS.load(Ordering::SeqCst) > after);
    }
}
