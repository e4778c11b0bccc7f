//! The one matrix-product entry point of the engine, `C (+)= A·B` in f32 on one thread.
//!
//! Activations are stored feature-major (`[features × batch]`, batch contiguous), so every
//! product of a training step has the batch (1430 rows in OVI's CartPole runs) as a long,
//! unit-stride axis. The crate was chosen by measuring (`tools/matmul-bench`, `cargo run
//! --release` there; one core, µs per product, batch 1430, a quiet machine):
//!
//! ```text
//! feature-major layout            hand   matrixmultiply   gemm 0.19   faer 0.24
//! fwd W1[2x4]·Xt[4x1430]          2.35         4.58         1.76        1.18
//! fwd W2[2x2]·Ht[2x1430]          0.70         3.82         0.29        1.13
//! dW2 dYt[2x1430]·Htᵀ             0.43        18.42         0.23        4.23
//! dW1 dYt[2x1430]·Xtᵀ             2.26        16.71         0.63        5.65
//! dXt W2ᵀ[2x2]·dYt                0.58         3.11         0.43        1.31
//! fwd W2[8x8]·Ht[8x1430]          9.76         7.49         4.13        2.92
//! dW2 dYt[8x1430]·Htᵀ             9.20        15.89         4.89        9.62
//! fwd W1[64x4]·Xt[4x1430]        38.61        19.51        20.32       17.69
//! fwd W2[64x64]·Ht[64x1430]     771.08        94.89       135.83       91.31
//! dW2 dYt[64x1430]·Htᵀ          559.88       110.12       149.09       91.43
//! dW1 dYt[64x1430]·Xtᵀ           28.60        41.38        16.57       35.21
//! dXt W2ᵀ[64x64]·dYt            668.36        92.83       131.98       93.87
//! row-major layout (for contrast; batch-major activations)
//! fwd X[1430x4]·W1ᵀ[4x2]         10.73         5.08         6.63        6.06
//! dW2 dYᵀ[2x1430]·H[1430x2]       6.47        13.20         2.85        2.35
//! fwd H[1430x64]·W2ᵀ[64x64]    3785.28       103.40       124.49       76.26
//! ```
//!
//! So: feature-major layout; `gemm` for every product with a small dimension (its
//! small-matrix kernels beat a plain hand-written axpy/dot loop by 1.5–4× at width 2 and
//! matrixmultiply by up to 70× on the long-reduction weight gradients), and `faer` when all
//! three dimensions are ≥ 32, where it is ~1.5× faster than gemm (the 64×64 layer).
//! Hand-written loops never won, so there are none.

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

/// `C[m×n] = A[m×k]·B[k×n]` (or `C += A·B` when `accumulate`), C row-major with row stride
/// `ldc`. Panics (internal invariant, not user input) if a view exceeds its slice.
#[allow(clippy::too_many_arguments)]
pub(crate) fn matmul(m: usize, k: usize, n: usize, a: Op<'_>, b: Op<'_>, c: &mut [f32], ldc: usize, accumulate: bool) {
    if m == 0 || n == 0 {
        return;
    }
    if k == 0 {
        if !accumulate {
            for i in 0..m {
                c[i * ldc..i * ldc + n].fill(0.0);
            }
        }
        return;
    }
    assert!(a.data.len() >= extent(m, k, a.rs, a.cs), "matmul: A view out of bounds");
    assert!(b.data.len() >= extent(k, n, b.rs, b.cs), "matmul: B view out of bounds");
    assert!(c.len() >= extent(m, n, ldc, 1), "matmul: C view out of bounds");
    if m >= 32 && n >= 32 && k >= 32 {
        // SAFETY: the asserts above bound every index faer computes from these dimensions
        // and strides; C does not alias A or B (distinct borrows).
        unsafe {
            let am = faer::MatRef::<f32>::from_raw_parts(a.data.as_ptr(), m, k, a.rs as isize, a.cs as isize);
            let bm = faer::MatRef::<f32>::from_raw_parts(b.data.as_ptr(), k, n, b.rs as isize, b.cs as isize);
            let cm = faer::MatMut::<f32>::from_raw_parts_mut(c.as_mut_ptr(), m, n, ldc as isize, 1);
            let acc = if accumulate { faer::Accum::Add } else { faer::Accum::Replace };
            faer::linalg::matmul::matmul(cm, acc, am, bm, 1.0f32, faer::Par::Seq);
        }
    } else if b.cs == 1 {
        // Long rows of B and C (the batch): forward and input-gradient products.
        dispatch!(wide(m, k, n, a, b.data, b.rs, c, ldc, accumulate));
    } else if a.cs == 1 && b.rs == 1 {
        // A·Bᵀ with long rows in both (the batch reduction of weight gradients).
        dispatch!(dots(m, k, n, a.data, a.rs, b.data, b.cs, c, ldc, accumulate));
    } else {
        for i in 0..m {
            for j in 0..n {
                let mut s = if accumulate { c[i * ldc + j] } else { 0.0 };
                for p in 0..k {
                    s += a.data[i * a.rs + p * a.cs] * b.data[p * b.rs + j * b.cs];
                }
                c[i * ldc + j] = s;
            }
        }
    }
}

/// Runs a kernel compiled for AVX2 when the CPU has it, else the baseline (SSE2) build of
/// the same code. No FMA: both builds do the same roundings in the same order, so results
/// do not depend on the CPU's vector width.
macro_rules! dispatch {
    ($f:ident($($arg:expr),*)) => {{
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: AVX2 presence checked just above.
                unsafe { avx2::$f($($arg),*) }
            } else {
                $f::<false>($($arg),*)
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            $f::<false>($($arg),*)
        }
    }};
}
use dispatch;

#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::Op;
    #[target_feature(enable = "avx2")]
    #[allow(clippy::too_many_arguments)]
    pub(super) unsafe fn wide(m: usize, k: usize, n: usize, a: Op<'_>, b: &[f32], ldb: usize, c: &mut [f32], ldc: usize, acc: bool) {
        super::wide::<true>(m, k, n, a, b, ldb, c, ldc, acc)
    }
    #[target_feature(enable = "avx2")]
    #[allow(clippy::too_many_arguments)]
    pub(super) unsafe fn dots(m: usize, k: usize, n: usize, a: &[f32], lda: usize, b: &[f32], ldb: usize, c: &mut [f32], ldc: usize, acc: bool) {
        super::dots::<true>(m, k, n, a, lda, b, ldb, c, ldc, acc)
    }
}

const NR: usize = 16;

/// `C[m×n] (+)= A[m×k]·B[k×n]` with B, C row-major and n long: register tiles of
/// 4 rows × 16 columns, A's entries broadcast. `_AVX` only selects the monomorphized copy.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn wide<const _AVX: bool>(m: usize, k: usize, n: usize, a: Op<'_>, b: &[f32], ldb: usize, c: &mut [f32], ldc: usize, accumulate: bool) {
    let mut i = 0;
    while i < m {
        let rows = (m - i).min(4);
        match rows {
            4 => wide_rows::<4>(i, k, n, a, b, ldb, c, ldc, accumulate),
            3 => wide_rows::<3>(i, k, n, a, b, ldb, c, ldc, accumulate),
            2 => wide_rows::<2>(i, k, n, a, b, ldb, c, ldc, accumulate),
            _ => wide_rows::<1>(i, k, n, a, b, ldb, c, ldc, accumulate),
        }
        i += rows;
    }
}

#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn wide_rows<const MR: usize>(i0: usize, k: usize, n: usize, a: Op<'_>, b: &[f32], ldb: usize, c: &mut [f32], ldc: usize, accumulate: bool) {
    let mut j = 0;
    while j + NR <= n {
        let mut acc = [[0.0f32; NR]; MR];
        if accumulate {
            for r in 0..MR {
                acc[r].copy_from_slice(&c[(i0 + r) * ldc + j..(i0 + r) * ldc + j + NR]);
            }
        }
        for p in 0..k {
            let brow: &[f32; NR] = b[p * ldb + j..p * ldb + j + NR].try_into().expect("NR slice");
            for r in 0..MR {
                let av = a.data[(i0 + r) * a.rs + p * a.cs];
                for l in 0..NR {
                    acc[r][l] += av * brow[l];
                }
            }
        }
        for r in 0..MR {
            c[(i0 + r) * ldc + j..(i0 + r) * ldc + j + NR].copy_from_slice(&acc[r]);
        }
        j += NR;
    }
    // Column tail: same accumulation order per element as the tiles.
    for r in 0..MR {
        for jj in j..n {
            let mut s = if accumulate { c[(i0 + r) * ldc + jj] } else { 0.0 };
            for p in 0..k {
                s += a.data[(i0 + r) * a.rs + p * a.cs] * b[p * ldb + jj];
            }
            c[(i0 + r) * ldc + jj] = s;
        }
    }
}

const LANES: usize = 8;

/// `C[m×n] (+)= A[m×K]·Bᵀ` where row i of A and row j of B (`[n×K]`) are long contiguous
/// vectors: 2×2 blocks of dot products, 8 lanes each, lanes summed in a fixed order.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn dots<const _AVX: bool>(m: usize, kk: usize, n: usize, a: &[f32], lda: usize, b: &[f32], ldb: usize, c: &mut [f32], ldc: usize, accumulate: bool) {
    let body = kk / LANES * LANES;
    let finish = |acc: &[f32; LANES], ar: &[f32], br: &[f32]| -> f32 {
        let mut s = ((acc[0] + acc[4]) + (acc[1] + acc[5])) + ((acc[2] + acc[6]) + (acc[3] + acc[7]));
        for p in body..kk {
            s += ar[p] * br[p];
        }
        s
    };
    let mut i = 0;
    while i < m {
        let ri = (m - i).min(2);
        let mut j = 0;
        while j < n {
            let rj = (n - j).min(2);
            if ri == 2 && rj == 2 {
                let (a0, a1) = (&a[i * lda..i * lda + kk], &a[(i + 1) * lda..(i + 1) * lda + kk]);
                let (b0, b1) = (&b[j * ldb..j * ldb + kk], &b[(j + 1) * ldb..(j + 1) * ldb + kk]);
                let mut acc = [[0.0f32; LANES]; 4];
                for p in (0..body).step_by(LANES) {
                    let x0: &[f32; LANES] = a0[p..p + LANES].try_into().expect("lanes");
                    let x1: &[f32; LANES] = a1[p..p + LANES].try_into().expect("lanes");
                    let y0: &[f32; LANES] = b0[p..p + LANES].try_into().expect("lanes");
                    let y1: &[f32; LANES] = b1[p..p + LANES].try_into().expect("lanes");
                    for l in 0..LANES {
                        acc[0][l] += x0[l] * y0[l];
                        acc[1][l] += x0[l] * y1[l];
                        acc[2][l] += x1[l] * y0[l];
                        acc[3][l] += x1[l] * y1[l];
                    }
                }
                let vals = [finish(&acc[0], a0, b0), finish(&acc[1], a0, b1), finish(&acc[2], a1, b0), finish(&acc[3], a1, b1)];
                for (q, v) in vals.into_iter().enumerate() {
                    let idx = (i + q / 2) * ldc + j + q % 2;
                    c[idx] = if accumulate { c[idx] + v } else { v };
                }
            } else {
                for ii in i..i + ri {
                    for jj in j..j + rj {
                        let (ar, br) = (&a[ii * lda..ii * lda + kk], &b[jj * ldb..jj * ldb + kk]);
                        let mut acc = [0.0f32; LANES];
                        for p in (0..body).step_by(LANES) {
                            for l in 0..LANES {
                                acc[l] += ar[p + l] * br[p + l];
                            }
                        }
                        let v = finish(&acc, ar, br);
                        let idx = ii * ldc + jj;
                        c[idx] = if accumulate { c[idx] + v } else { v };
                    }
                }
            }
            j += rj;
        }
        i += ri;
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

    #[test]
    fn every_path_matches_naive() {
        // (m, k, n, A (rs, cs), B (rs, cs)): covers faer, the wide and dot kernels (with
        // tiles and tails) and the generic fallback.
        let cases: &[(usize, usize, usize, (usize, usize), (usize, usize))] = &[
            (3, 5, 37, (1, 3), (37, 1)),     // wide, A transposed view, column tail
            (9, 4, 50, (4, 1), (50, 1)),     // wide, row tiles 4+4+1
            (2, 100, 3, (100, 1), (1, 100)), // dots 2×2 + tail column, lane tail
            (5, 19, 4, (19, 1), (1, 19)),    // dots with odd rows
            (40, 33, 50, (33, 1), (50, 1)),  // faer
            (64, 64, 64, (1, 64), (1, 64)),  // faer, both transposed
            (3, 4, 5, (1, 3), (1, 4)),       // generic fallback
        ];
        for &(m, k, n, (ars, acs), (brs, bcs)) in cases {
            let a: Vec<f32> = (0..m * k).map(|i| ((i * 37 % 11) as f32) - 5.0).collect();
            let b: Vec<f32> = (0..k * n).map(|i| ((i * 17 % 7) as f32) * 0.5 - 1.0).collect();
            let av = Op { data: &a, rs: ars, cs: acs };
            let bv = Op { data: &b, rs: brs, cs: bcs };
            let want = naive(m, k, n, av, bv);
            let ldc = n + 3;
            let mut c = vec![1.0f32; m * ldc];
            matmul(m, k, n, av, bv, &mut c, ldc, true);
            for i in 0..m {
                for j in 0..n {
                    assert!((c[i * ldc + j] as f64 - (want[i * n + j] + 1.0)).abs() < 1e-3, "accumulate {m}x{k}x{n} at ({i},{j})");
                }
                assert!(c[i * ldc + n..(i + 1) * ldc].iter().all(|&v| v == 1.0), "padding touched");
            }
            matmul(m, k, n, av, bv, &mut c, ldc, false);
            for i in 0..m {
                for j in 0..n {
                    assert!((c[i * ldc + j] as f64 - want[i * n + j]).abs() < 1e-3, "replace {m}x{k}x{n} at ({i},{j})");
                }
            }
        }
    }
}
