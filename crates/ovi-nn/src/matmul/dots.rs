//! The `A·Bᵀ` kernel for weight gradients: blocks of 16-lane dot products over the batch,
//! portable and AVX-512, with one definition of the lane and tail sums so both give the
//! same bits.

use super::Init;
use crate::simd::multiversion;

/// Lanes of the dot-product accumulators: one AVX-512 register, two AVX2, four SSE2.
/// Fixed in code (not by the CPU), so the summation order never changes.
const LANES: usize = 16;

#[inline(always)]
fn lane_sum(acc: &[f32; LANES]) -> f32 {
    let mut h = [0.0f32; 8];
    for l in 0..8 {
        h[l] = acc[l] + acc[l + 8];
    }
    ((h[0] + h[4]) + (h[1] + h[5])) + ((h[2] + h[6]) + (h[3] + h[7]))
}

/// The end of one dot product of [`dots`] and [`dots_avx512`] (one definition, so both give
/// the same bits): the 16 lanes summed by [`lane_sum`], plus the products past the last full
/// lane chunk (`x[body..]·y[body..]`) summed in order from 0.
#[inline(always)]
fn finish_dot(lanes: &[f32; LANES], x: &[f32], y: &[f32], body: usize) -> f32 {
    let tail = x[body..]
        .iter()
        .zip(&y[body..])
        .map(|(p, q)| p * q)
        .fold(0.0, |t, v| t + v);
    lane_sum(lanes) + tail
}

multiversion! {
/// `C[m×n] (+)= A[m×K]·Bᵀ` where row i of A and row j of B (`[n×K]`) are long contiguous
/// vectors (the batch): 2×2 blocks of dot products with 16-lane accumulators, lanes and
/// tails summed in a fixed order.
pub(super) fn dots(m: usize, kk: usize, n: usize, a: &[f32], lda: usize, b: &[f32], ldb: usize, c: &mut [f32], ldc: usize, init: Init<'_>) {
    let body = kk / LANES * LANES;
    let mut store = |i: usize, j: usize, v: f32| {
        let idx = i * ldc + j;
        c[idx] = init.start(i, c[idx]) + v;
    };
    let mut i = 0;
    while i < m {
        let two_i = i + 1 < m;
        let mut j = 0;
        while j < n {
            let two_j = j + 1 < n;
            let a0 = &a[i * lda..i * lda + kk];
            let b0 = &b[j * ldb..j * ldb + kk];
            if two_i && two_j {
                let a1 = &a[(i + 1) * lda..(i + 1) * lda + kk];
                let b1 = &b[(j + 1) * ldb..(j + 1) * ldb + kk];
                let (mut s00, mut s01, mut s10, mut s11) = ([0.0f32; LANES], [0.0f32; LANES], [0.0f32; LANES], [0.0f32; LANES]);
                for (((x0, x1), y0), y1) in a0[..body]
                    .chunks_exact(LANES)
                    .zip(a1[..body].chunks_exact(LANES))
                    .zip(b0[..body].chunks_exact(LANES))
                    .zip(b1[..body].chunks_exact(LANES))
                {
                    for l in 0..LANES {
                        s00[l] += x0[l] * y0[l];
                        s01[l] += x0[l] * y1[l];
                        s10[l] += x1[l] * y0[l];
                        s11[l] += x1[l] * y1[l];
                    }
                }
                store(i, j, finish_dot(&s00, a0, b0, body));
                store(i, j + 1, finish_dot(&s01, a0, b1, body));
                store(i + 1, j, finish_dot(&s10, a1, b0, body));
                store(i + 1, j + 1, finish_dot(&s11, a1, b1, body));
                j += 2;
            } else {
                // Edge row or column: one dot at a time, same lane structure.
                let (ri, rj) = (if two_i { 2 } else { 1 }, if two_j { 2 } else { 1 });
                for (ii, jj) in (i..i + ri).flat_map(|ii| (j..j + rj).map(move |jj| (ii, jj))) {
                    let x = &a[ii * lda..ii * lda + kk];
                    let y = &b[jj * ldb..jj * ldb + kk];
                    let mut s = [0.0f32; LANES];
                    for (xc, yc) in x[..body].chunks_exact(LANES).zip(y[..body].chunks_exact(LANES)) {
                        for l in 0..LANES {
                            s[l] += xc[l] * yc[l];
                        }
                    }
                    store(ii, jj, finish_dot(&s, x, y, body));
                }
                j += if two_j { 2 } else { 1 };
            }
        }
        i += if two_i { 2 } else { 1 };
    }
}
}

/// [`dots`] with AVX-512 intrinsics and blocks of up to 4 × 4 dot products (16 of the 32
/// registers): the same 16-lane accumulation, lane sum, tail and store as [`dots`], so the
/// same bits. Why not plain loops: LLVM's vectorization of the block loops was erratic
/// (0.4 to 22 GFLOP/s depending on the block shape), while the intrinsics fix the code. The
/// 4 × 4 blocks also read each long row half as often as 2 × 2 blocks, which is what counts
/// in a real run, where the rows come from L3 (measurements in docs/performance.md).
///
/// # Safety
/// AVX-512F must be available; rows `i * lda .. i * lda + kk` of `a` for i < m and
/// `j * ldb .. j * ldb + kk` of `b` for j < n must lie inside the slices.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
#[allow(clippy::too_many_arguments)]
pub(super) unsafe fn dots_avx512(
    m: usize,
    kk: usize,
    n: usize,
    a: &[f32],
    lda: usize,
    b: &[f32],
    ldb: usize,
    c: &mut [f32],
    ldc: usize,
    init: Init<'_>,
) {
    let mut i = 0;
    while i < m {
        let bi = (m - i).min(4);
        let mut j = 0;
        while j < n {
            let bj = (n - j).min(4);
            macro_rules! go {
                ($($r:literal, $q:literal);*) => {
                    match (bi, bj) {
                        $(($r, $q) => dots_block_avx512::<$r, $q>(i, j, kk, a, lda, b, ldb, c, ldc, init),)*
                        _ => unreachable!("block sizes are 1..=4"),
                    }
                };
            }
            go!(4, 4; 4, 3; 4, 2; 4, 1; 3, 4; 3, 3; 3, 2; 3, 1; 2, 4; 2, 3; 2, 2; 2, 1; 1, 4; 1, 3; 1, 2; 1, 1);
            j += bj;
        }
        i += bi;
    }
}

/// One BI × BJ block of [`dots_avx512`].
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
#[allow(clippy::too_many_arguments, clippy::needless_range_loop)]
unsafe fn dots_block_avx512<const BI: usize, const BJ: usize>(
    i0: usize,
    j0: usize,
    kk: usize,
    a: &[f32],
    lda: usize,
    b: &[f32],
    ldb: usize,
    c: &mut [f32],
    ldc: usize,
    init: Init<'_>,
) {
    use std::arch::x86_64::{
        _mm512_add_ps, _mm512_loadu_ps, _mm512_mul_ps, _mm512_setzero_ps, _mm512_storeu_ps,
    };
    let body = kk / LANES * LANES;
    let ap: [*const f32; BI] = std::array::from_fn(|r| a.as_ptr().add((i0 + r) * lda));
    let bp: [*const f32; BJ] = std::array::from_fn(|q| b.as_ptr().add((j0 + q) * ldb));
    let mut s = [[_mm512_setzero_ps(); BJ]; BI];
    let mut p = 0;
    while p < body {
        let x: [_; BI] = std::array::from_fn(|r| _mm512_loadu_ps(ap[r].add(p)));
        let y: [_; BJ] = std::array::from_fn(|q| _mm512_loadu_ps(bp[q].add(p)));
        for r in 0..BI {
            for q in 0..BJ {
                s[r][q] = _mm512_add_ps(s[r][q], _mm512_mul_ps(x[r], y[q]));
            }
        }
        p += LANES;
    }
    for r in 0..BI {
        let x = &a[(i0 + r) * lda..(i0 + r) * lda + kk];
        for q in 0..BJ {
            let y = &b[(j0 + q) * ldb..(j0 + q) * ldb + kk];
            let mut lanes = [0.0f32; LANES];
            _mm512_storeu_ps(lanes.as_mut_ptr(), s[r][q]);
            let idx = (i0 + r) * ldc + j0 + q;
            c[idx] = init.start(i0 + r, c[idx]) + finish_dot(&lanes, x, y, body);
        }
    }
}
