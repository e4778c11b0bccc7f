//! Single-core f32 FMA peak: `chains` independent accumulators (vector registers), each
//! updated `acc = acc * a + b` by one fused multiply-add per iteration, so the loop is bound
//! by FMA throughput, not latency (Zen 3: 2 FMA pipes × 4 cycles latency ⇒ ≥ 8 chains; the
//! default 12 also covers cores with deeper pipes). FLOPs: 2 per lane per FMA.
//!
//! The instruction set is detected at run time (AVX-512F, then AVX2 + FMA, else a portable
//! `f32::mul_add` loop), so a plain `cargo build --release` measures the best path the CPU has
//! (no `-C target-cpu=native` needed). Best of `--reps` timed repetitions, after a warm-up.
//!
//!     cargo run --release --manifest-path tools/fma-peak/Cargo.toml [-- --iters 200000000 --reps 5]
//!     taskset -c 1 tools/fma-peak/target/release/fma-peak --json

use std::hint::black_box;
use std::time::Instant;

/// FMA chains per kernel (independent accumulators).
const CHAINS: usize = 12;

#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::CHAINS;
    use std::arch::x86_64::*;

    /// `iters` × `CHAINS` 256-bit FMAs; returns a checksum so nothing is optimized away.
    #[target_feature(enable = "avx2,fma")]
    pub unsafe fn avx2(iters: u64, a: f32, b: f32) -> f32 {
        let va = _mm256_set1_ps(a);
        let vb = _mm256_set1_ps(b);
        let mut acc = [_mm256_setzero_ps(); CHAINS];
        for (i, x) in acc.iter_mut().enumerate() {
            *x = _mm256_set1_ps(i as f32 * 0.01);
        }
        for _ in 0..iters {
            // Unrolled by hand: CHAINS independent dependency chains.
            acc[0] = _mm256_fmadd_ps(acc[0], va, vb);
            acc[1] = _mm256_fmadd_ps(acc[1], va, vb);
            acc[2] = _mm256_fmadd_ps(acc[2], va, vb);
            acc[3] = _mm256_fmadd_ps(acc[3], va, vb);
            acc[4] = _mm256_fmadd_ps(acc[4], va, vb);
            acc[5] = _mm256_fmadd_ps(acc[5], va, vb);
            acc[6] = _mm256_fmadd_ps(acc[6], va, vb);
            acc[7] = _mm256_fmadd_ps(acc[7], va, vb);
            acc[8] = _mm256_fmadd_ps(acc[8], va, vb);
            acc[9] = _mm256_fmadd_ps(acc[9], va, vb);
            acc[10] = _mm256_fmadd_ps(acc[10], va, vb);
            acc[11] = _mm256_fmadd_ps(acc[11], va, vb);
        }
        let mut s = _mm256_setzero_ps();
        for x in acc {
            s = _mm256_add_ps(s, x);
        }
        let mut out = [0f32; 8];
        _mm256_storeu_ps(out.as_mut_ptr(), s);
        out.iter().sum()
    }

    /// `iters` × `CHAINS` 512-bit FMAs.
    #[target_feature(enable = "avx512f")]
    pub unsafe fn avx512(iters: u64, a: f32, b: f32) -> f32 {
        let va = _mm512_set1_ps(a);
        let vb = _mm512_set1_ps(b);
        let mut acc = [_mm512_setzero_ps(); CHAINS];
        for (i, x) in acc.iter_mut().enumerate() {
            *x = _mm512_set1_ps(i as f32 * 0.01);
        }
        for _ in 0..iters {
            acc[0] = _mm512_fmadd_ps(acc[0], va, vb);
            acc[1] = _mm512_fmadd_ps(acc[1], va, vb);
            acc[2] = _mm512_fmadd_ps(acc[2], va, vb);
            acc[3] = _mm512_fmadd_ps(acc[3], va, vb);
            acc[4] = _mm512_fmadd_ps(acc[4], va, vb);
            acc[5] = _mm512_fmadd_ps(acc[5], va, vb);
            acc[6] = _mm512_fmadd_ps(acc[6], va, vb);
            acc[7] = _mm512_fmadd_ps(acc[7], va, vb);
            acc[8] = _mm512_fmadd_ps(acc[8], va, vb);
            acc[9] = _mm512_fmadd_ps(acc[9], va, vb);
            acc[10] = _mm512_fmadd_ps(acc[10], va, vb);
            acc[11] = _mm512_fmadd_ps(acc[11], va, vb);
        }
        let mut s = _mm512_setzero_ps();
        for x in acc {
            s = _mm512_add_ps(s, x);
        }
        _mm512_reduce_add_ps(s)
    }
}

/// Portable fallback: CHAINS × 8 scalar `mul_add` chains (the compiler may vectorize them).
fn portable(iters: u64, a: f32, b: f32) -> f32 {
    let mut acc = [0f32; CHAINS * 8];
    for (i, x) in acc.iter_mut().enumerate() {
        *x = i as f32 * 0.001;
    }
    for _ in 0..iters {
        for x in acc.iter_mut() {
            *x = x.mul_add(a, b);
        }
    }
    acc.iter().sum()
}

/// The best kernel this CPU runs: (name, f32 lanes per FMA, kernel).
fn kernel() -> (&'static str, usize, fn(u64, f32, f32) -> f32) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::env::var_os("FMA_PEAK_NO_AVX512").is_none() && is_x86_feature_detected!("avx512f") {
            // SAFETY: AVX-512F was detected at run time.
            return ("avx512f", 16, |n, a, b| unsafe { x86::avx512(n, a, b) });
        }
        if is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma") {
            // SAFETY: AVX2 and FMA were detected at run time.
            return ("avx2+fma", 8, |n, a, b| unsafe { x86::avx2(n, a, b) });
        }
    }
    ("portable mul_add", 8, portable)
}

fn main() {
    let mut iters: u64 = 200_000_000;
    let mut reps = 5;
    let mut json = false;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--iters" => iters = args.next().and_then(|v| v.parse().ok()).expect("--iters N"),
            "--reps" => reps = args.next().and_then(|v| v.parse().ok()).expect("--reps N"),
            "--json" => json = true,
            _ => {
                eprintln!("usage: fma-peak [--iters N] [--reps N] [--json]");
                std::process::exit(2);
            }
        }
    }
    let (name, lanes, f) = kernel();
    // a < 1 and b small: every chain converges to b/(1−a), no overflow, no denormals.
    let (a, b) = (black_box(0.999_999_9f32), black_box(1e-7f32));
    black_box(f(iters / 10, a, b)); // warm-up (clock ramp, page-in)
    let flop = iters as f64 * CHAINS as f64 * lanes as f64 * 2.0;
    let mut rates = Vec::new();
    for _ in 0..reps {
        let t = Instant::now();
        black_box(f(black_box(iters), a, b));
        rates.push(flop / t.elapsed().as_secs_f64() / 1e9);
    }
    let best = rates.iter().cloned().fold(0.0, f64::max);
    let mut sorted = rates.clone();
    sorted.sort_by(|x, y| x.partial_cmp(y).unwrap());
    let median = sorted[sorted.len() / 2];
    if json {
        println!(
            "{{\"kernel\":\"{name}\",\"chains\":{CHAINS},\"lanes\":{lanes},\"iters\":{iters},\"reps\":{reps},\"best_gflops\":{best:.2},\"median_gflops\":{median:.2}}}"
        );
    } else {
        println!("kernel {name}: {CHAINS} chains × {lanes} f32 lanes, {iters} iterations, {reps} reps");
        println!("single-core FMA peak: best {best:.1} GFLOP/s, median {median:.1} (2 FLOP per lane per FMA)");
    }
}
