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
pub(crate) fn matmul(
    m: usize,
    k: usize,
    n: usize,
    a: Op<'_>,
    b: Op<'_>,
    c: &mut [f32],
    ldc: usize,
    accumulate: bool,
) {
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
    // SAFETY: the asserts above bound every index either library computes from these
    // dimensions and strides; C does not alias A or B (distinct borrows).
    unsafe {
        if m >= 32 && n >= 32 && k >= 32 {
            let am = faer::MatRef::<f32>::from_raw_parts(a.data.as_ptr(), m, k, a.rs as isize, a.cs as isize);
            let bm = faer::MatRef::<f32>::from_raw_parts(b.data.as_ptr(), k, n, b.rs as isize, b.cs as isize);
            let cm = faer::MatMut::<f32>::from_raw_parts_mut(c.as_mut_ptr(), m, n, ldc as isize, 1);
            let acc = if accumulate { faer::Accum::Add } else { faer::Accum::Replace };
            faer::linalg::matmul::matmul(cm, acc, am, bm, 1.0f32, faer::Par::Seq);
        } else {
            // gemm computes dst = alpha·dst + beta·lhs·rhs; strides are (column, row).
            gemm::gemm(
                m,
                n,
                k,
                c.as_mut_ptr(),
                1,
                ldc as isize,
                accumulate,
                a.data.as_ptr(),
                a.cs as isize,
                a.rs as isize,
                b.data.as_ptr(),
                b.cs as isize,
                b.rs as isize,
                1.0f32,
                1.0f32,
                false,
                false,
                false,
                gemm::Parallelism::None,
            );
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

    #[test]
    fn both_paths_match_naive_with_strides() {
        for &(m, k, n) in &[(3, 5, 7), (40, 33, 50), (2, 100, 1), (64, 64, 64)] {
            let a: Vec<f32> = (0..m * k).map(|i| ((i * 37 % 11) as f32) - 5.0).collect();
            let b: Vec<f32> = (0..k * n).map(|i| ((i * 17 % 7) as f32) * 0.5 - 1.0).collect();
            // A transposed view of a [k×m] buffer, B row-major.
            let av = Op { data: &a, rs: 1, cs: m };
            let bv = Op { data: &b, rs: n, cs: 1 };
            let want = naive(m, k, n, av, bv);
            let mut c = vec![1.0f32; m * n];
            matmul(m, k, n, av, bv, &mut c, n, true);
            for (x, w) in c.iter().zip(&want) {
                assert!((*x as f64 - (w + 1.0)).abs() < 1e-3, "accumulate {m}x{k}x{n}");
            }
            matmul(m, k, n, av, bv, &mut c, n, false);
            for (x, w) in c.iter().zip(&want) {
                assert!((*x as f64 - w).abs() < 1e-3, "replace {m}x{k}x{n}");
            }
        }
    }
}
