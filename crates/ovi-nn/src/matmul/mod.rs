//! The one matrix-product entry point of the engine, `C (+)= A·B` in f32 on one thread.
//!
//! Activations are stored feature-major (`[features × batch]`, batch contiguous), so every
//! product of a training step has the batch (1430 rows in OVI's CartPole runs) as a long,
//! unit-stride axis. Products whose three dimensions are all ≥ 16 go to `faer`
//! (single-threaded), the fastest there; the small ones to two hand-written, allocation-free
//! kernels: [`wide`] (register tiles of 4 (AVX-512) or 2 rows × 32 columns, A broadcast,
//! for `A·B` along the batch) and [`dots`] / [`dots_avx512`] (blocks of 16-lane dot products
//! for the weight gradients' batch reductions), plus a scalar fallback for other strides.
//! `gemm` was as fast on small shapes but allocates on every call, which the engine's
//! no-allocation rule (`tests/alloc.rs`) forbids.
//!
//! The own kernels use mul + add, never FMA, and fix their lane counts and summation order,
//! so results are bit-identical whatever the instruction set and the batch size. The
//! measurements behind these choices (`tools/matmul-bench`, the FMA and fusion experiments
//! that were dropped) are in `docs/performance.md`.

mod dots;
mod wide;

use dots::dots;
#[cfg(target_arch = "x86_64")]
use dots::dots_avx512;
use wide::wide;

/// A strided matrix operand: element (i, j) at `data[i * rs + j * cs]`.
#[derive(Clone, Copy)]
pub(crate) struct Op<'a> {
    pub data: &'a [f32],
    pub rs: usize,
    pub cs: usize,
}

/// Highest index touched by a `rows × cols` view with strides (rs, cs), plus one.
#[inline]
fn extent(rows: usize, cols: usize, rs: usize, cs: usize) -> usize {
    if rows == 0 || cols == 0 {
        0
    } else {
        (rows - 1) * rs + (cols - 1) * cs + 1
    }
}

/// What C starts from before `A·B` is added.
#[derive(Clone, Copy)]
pub(crate) enum Init<'a> {
    /// C = A·B
    Zero,
    /// C += A·B
    Add,
    /// C[i, :] = bias[i] + (A·B)[i, :] (a layer's forward pass, bias fused into the tile).
    Bias(&'a [f32]),
}

impl Init<'_> {
    #[inline(always)]
    fn start(self, i: usize, current: f32) -> f32 {
        match self {
            Init::Zero => 0.0,
            Init::Add => current,
            Init::Bias(b) => b[i],
        }
    }
}

/// `C[m×n] = init + A[m×k]·B[k×n]`, C row-major with row stride `ldc`. Panics (internal
/// invariant, not user input) if a view exceeds its slice.
#[allow(clippy::too_many_arguments)]
pub(crate) fn matmul(
    m: usize,
    k: usize,
    n: usize,
    a: Op<'_>,
    b: Op<'_>,
    c: &mut [f32],
    ldc: usize,
    init: Init<'_>,
) {
    if m == 0 || n == 0 {
        return;
    }
    if let Init::Bias(bias) = init {
        assert!(bias.len() >= m, "matmul: bias shorter than m");
    }
    if k == 0 {
        for i in 0..m {
            for v in &mut c[i * ldc..i * ldc + n] {
                *v = init.start(i, *v);
            }
        }
        return;
    }
    assert!(
        a.data.len() >= extent(m, k, a.rs, a.cs),
        "matmul: A view out of bounds"
    );
    assert!(
        b.data.len() >= extent(k, n, b.rs, b.cs),
        "matmul: B view out of bounds"
    );
    assert!(c.len() >= extent(m, n, ldc, 1), "matmul: C view out of bounds");
    if m >= 16 && n >= 16 && k >= 16 {
        // SAFETY: the asserts above bound every index faer computes from these dimensions
        // and strides; C does not alias A or B (distinct borrows).
        unsafe {
            let am = faer::MatRef::<f32>::from_raw_parts(a.data.as_ptr(), m, k, a.rs as isize, a.cs as isize);
            let bm = faer::MatRef::<f32>::from_raw_parts(b.data.as_ptr(), k, n, b.rs as isize, b.cs as isize);
            let acc = match init {
                Init::Zero => faer::Accum::Replace,
                Init::Add => faer::Accum::Add,
                Init::Bias(bias) => {
                    for (i, &bi) in bias[..m].iter().enumerate() {
                        c[i * ldc..i * ldc + n].fill(bi);
                    }
                    faer::Accum::Add
                }
            };
            let cm = faer::MatMut::<f32>::from_raw_parts_mut(c.as_mut_ptr(), m, n, ldc as isize, 1);
            faer::linalg::matmul::matmul(cm, acc, am, bm, 1.0f32, faer::Par::Seq);
        }
    } else if b.cs == 1 {
        // Long rows of B and C (the batch): forward and input-gradient products.
        wide(m, k, n, a, b.data, b.rs, c, ldc, init);
    } else if a.cs == 1 && b.rs == 1 {
        // A·Bᵀ with long rows in both (the batch reduction of weight gradients).
        #[cfg(target_arch = "x86_64")]
        if crate::simd::level() >= 3 {
            // SAFETY: AVX-512F is present (`level`); the asserts above bound every row the
            // blocks read (row i of A at `i * a.rs`, row j of B at `j * b.cs`, k each).
            unsafe { dots_avx512(m, k, n, a.data, a.rs, b.data, b.cs, c, ldc, init) };
            return;
        }
        dots(m, k, n, a.data, a.rs, b.data, b.cs, c, ldc, init);
    } else {
        for i in 0..m {
            for j in 0..n {
                let mut s = init.start(i, c[i * ldc + j]);
                for p in 0..k {
                    s += a.data[i * a.rs + p * a.cs] * b.data[p * b.rs + j * b.cs];
                }
                c[i * ldc + j] = s;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn naive(m: usize, k: usize, n: usize, a: Op<'_>, b: Op<'_>) -> Vec<f64> {
        let mut c = vec![0.0; m * n];
        for i in 0..m {
            for j in 0..n {
                for p in 0..k {
                    c[i * n + j] += a.data[i * a.rs + p * a.cs] as f64 * b.data[p * b.rs + j * b.cs] as f64;
                }
            }
        }
        c
    }

    /// A column computed alone (batch of one) equals the same column inside a long batch,
    /// bit for bit, wherever it falls (tile, or the padded 11-column tail): the sum order
    /// never depends on n.
    #[test]
    fn column_results_do_not_depend_on_batch_size() {
        let (m, k, n) = (19, 13, 75);
        let a: Vec<f32> = (0..m * k)
            .map(|i| ((i * 37 % 101) as f32) * 0.013 - 0.6)
            .collect();
        let b: Vec<f32> = (0..k * n).map(|i| ((i * 17 % 89) as f32) * 0.021 - 0.9).collect();
        let bias: Vec<f32> = (0..m).map(|i| i as f32 * 0.1 - 0.7).collect();
        let av = Op {
            data: &a,
            rs: k,
            cs: 1,
        };
        let mut full = vec![0.0f32; m * n];
        matmul(
            m,
            k,
            n,
            av,
            Op {
                data: &b,
                rs: n,
                cs: 1,
            },
            &mut full,
            n,
            Init::Bias(&bias),
        );
        for j in [0, 5, 31, 32, 63, 64, 74] {
            let col: Vec<f32> = (0..k).map(|p| b[p * n + j]).collect();
            let mut one = vec![0.0f32; m];
            matmul(
                m,
                k,
                1,
                av,
                Op {
                    data: &col,
                    rs: 1,
                    cs: 1,
                },
                &mut one,
                1,
                Init::Bias(&bias),
            );
            for i in 0..m {
                assert_eq!(one[i].to_bits(), full[i * n + j].to_bits(), "row {i} column {j}");
            }
        }
    }

    /// The AVX-512 dot-product blocks give the portable kernel's bits exactly, for every
    /// block shape (1..=4 × 1..=4 edges), lane tails (K mod 16 ≠ 0) and each `Init`.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn avx512_dots_equal_the_portable_kernel_bit_for_bit() {
        if !std::arch::is_x86_feature_detected!("avx512f") {
            eprintln!("skipped: no AVX-512F on this CPU");
            return;
        }
        for &(m, kk, n) in &[
            (11, 1800, 64),
            (64, 1800, 3),
            (5, 37, 7),
            (1, 16, 1),
            (2, 15, 2),
            (7, 100, 6),
            (4, 0, 4),
        ] {
            let a: Vec<f32> = (0..m * kk)
                .map(|i| ((i * 7919 % 1009) as f32) * 1e-3 - 0.5)
                .collect();
            let b: Vec<f32> = (0..n * kk)
                .map(|i| ((i * 104_729 % 997) as f32) * 2e-3 - 1.0)
                .collect();
            let bias: Vec<f32> = (0..m).map(|i| i as f32 * 0.3 - 1.0).collect();
            for init in [Init::Zero, Init::Add, Init::Bias(&bias)] {
                let start: Vec<f32> = (0..m * n).map(|i| i as f32 * 0.01 - 0.2).collect();
                let mut want = start.clone();
                dots(m, kk, n, &a, kk, &b, kk, &mut want, n, init);
                let mut got = start.clone();
                // SAFETY: AVX-512F checked above; rows of length kk lie inside a and b.
                unsafe { dots_avx512(m, kk, n, &a, kk, &b, kk, &mut got, n, init) };
                for (idx, (g, w)) in got.iter().zip(&want).enumerate() {
                    assert_eq!(g.to_bits(), w.to_bits(), "{m}x{kk}x{n} element {idx}");
                }
            }
        }
    }

    #[test]
    fn every_path_matches_naive() {
        // (m, k, n, A (rs, cs), B (rs, cs)): covers faer, the wide and dot kernels (with
        // tiles and tails) and the generic fallback.
        type Case = (usize, usize, usize, (usize, usize), (usize, usize));
        let cases: &[Case] = &[
            (3, 5, 37, (1, 3), (37, 1)),     // wide, A transposed view, column tail
            (9, 4, 50, (4, 1), (50, 1)),     // wide, row tiles 4+4+1 (AVX-512)
            (20, 64, 1, (64, 1), (1, 1)),    // narrow only (one observation), rows 5 × 4
            (17, 5, 70, (1, 17), (70, 1)),   // wide tiles + narrow tail of 6 columns
            (6, 9, 45, (9, 1), (45, 1)),     // wide tile + padded tail of 13 columns
            (5, 64, 8, (64, 1), (8, 1)),     // padded tail only, k at the stack limit
            (3, 70, 45, (70, 1), (45, 1)),   // k above the padded limit: narrow tail
            (2, 100, 3, (100, 1), (1, 100)), // dots 2×2 + tail column, lane tail
            (5, 19, 4, (19, 1), (1, 19)),    // dots with odd rows
            (40, 33, 50, (33, 1), (50, 1)),  // faer
            (64, 64, 64, (1, 64), (1, 64)),  // faer, both transposed
            (3, 4, 5, (1, 3), (1, 4)),       // generic fallback
        ];
        for &(m, k, n, (ars, acs), (brs, bcs)) in cases {
            let a: Vec<f32> = (0..m * k).map(|i| ((i * 37 % 11) as f32) - 5.0).collect();
            let b: Vec<f32> = (0..k * n).map(|i| ((i * 17 % 7) as f32) * 0.5 - 1.0).collect();
            let av = Op {
                data: &a,
                rs: ars,
                cs: acs,
            };
            let bv = Op {
                data: &b,
                rs: brs,
                cs: bcs,
            };
            let want = naive(m, k, n, av, bv);
            let ldc = n + 3;
            let mut c = vec![1.0f32; m * ldc];
            matmul(m, k, n, av, bv, &mut c, ldc, Init::Add);
            for i in 0..m {
                for j in 0..n {
                    assert!(
                        (c[i * ldc + j] as f64 - (want[i * n + j] + 1.0)).abs() < 1e-3,
                        "accumulate {m}x{k}x{n} at ({i},{j})"
                    );
                }
                assert!(
                    c[i * ldc + n..(i + 1) * ldc].iter().all(|&v| v == 1.0),
                    "padding touched"
                );
            }
            matmul(m, k, n, av, bv, &mut c, ldc, Init::Zero);
            for i in 0..m {
                for j in 0..n {
                    assert!(
                        (c[i * ldc + j] as f64 - want[i * n + j]).abs() < 1e-3,
                        "replace {m}x{k}x{n} at ({i},{j})"
                    );
                }
            }
            let bias: Vec<f32> = (0..m).map(|i| i as f32 * 0.25 - 2.0).collect();
            matmul(m, k, n, av, bv, &mut c, ldc, Init::Bias(&bias));
            for i in 0..m {
                for j in 0..n {
                    assert!(
                        (c[i * ldc + j] as f64 - want[i * n + j] - bias[i] as f64).abs() < 1e-3,
                        "bias {m}x{k}x{n} at ({i},{j})"
                    );
                }
            }
        }
    }
}
