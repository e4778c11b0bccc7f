//! Fused hidden-layer kernels for tanh networks of width ≥ 16 (issue 16, part 2): the
//! product and the element-wise step after it in one pass over register tiles, so the
//! `[width × batch]` result is written once instead of written, read and written again.
//!
//! - [`bias_tanh`]: `Y = tanh(b + W·H)` (a hidden layer's forward pass).
//! - [`tanh_grad`]: `D = (Wᵀ·Δ) ⊙ (1 − Y²)` (the input gradient of the layer above,
//!   times tanh' of this one).
//!
//! Bits: each element is an FMA chain from +0 over k in order, then the epilogue with
//! exactly [`crate::tanh_f32`]'s and `apply_activation_grad`'s mul/add/div operations. That is
//! what faer (the product these kernels replace) computes on a CPU with FMA (checked bit
//! for bit in the tests below), so a run gives the same bits with or without these kernels.
//! They run only on AVX-512 (`simd::level() == 3`, every such CPU has FMA); elsewhere the
//! caller keeps faer and the separate element-wise pass.

#[cfg(target_arch = "x86_64")]
use std::arch::x86_64::*;

/// The hidden layer's activation after the product.
#[derive(Clone, Copy)]
pub(crate) enum Epilogue<'a> {
    /// `tanh(bias[i] + acc)`.
    BiasTanh(&'a [f32]),
    /// `acc · (1 − y[i, j]²)`, `y` row-major with the output's row stride.
    TanhGrad(&'a [f32]),
}

/// Rows per register tile: 8 rows × 3 vectors of 16 columns = 24 accumulators, leaving 8 of
/// AVX-512's 32 registers for B's three row vectors and A's broadcast.
const ROWS: usize = 8;
const VECS: usize = 3;

/// `C[m×n] = epilogue(A·B)` where `A[i, p] = a[i·a_rs + p·a_cs]`, B is row-major
/// `[k × n]` with row stride `ldb`, C row-major `[m × n]` with row stride `ldc` (the
/// epilogue's `y` too). Returns false (doing nothing) when the CPU lacks AVX-512, so the
/// caller uses the unfused path. Panics (internal invariant) if a view exceeds its slice.
#[allow(clippy::too_many_arguments)]
pub(crate) fn fused_product(
    m: usize,
    k: usize,
    n: usize,
    a: &[f32],
    a_rs: usize,
    a_cs: usize,
    b: &[f32],
    ldb: usize,
    c: &mut [f32],
    ldc: usize,
    epilogue: Epilogue<'_>,
) -> bool {
    #[cfg(target_arch = "x86_64")]
    if crate::simd::level() >= 3 && m > 0 && n > 0 && k > 0 {
        assert!(
            a.len() > (m - 1) * a_rs + (k - 1) * a_cs,
            "fused: A view out of bounds"
        );
        assert!(b.len() >= (k - 1) * ldb + n, "fused: B view out of bounds");
        assert!(c.len() >= (m - 1) * ldc + n, "fused: C view out of bounds");
        match epilogue {
            Epilogue::BiasTanh(bias) => assert!(bias.len() >= m, "fused: bias shorter than m"),
            Epilogue::TanhGrad(y) => assert!(y.len() >= (m - 1) * ldc + n, "fused: y out of bounds"),
        }
        // SAFETY: AVX-512F is present (`level`); the asserts bound every index the tiles
        // read or write; C aliases none of the inputs (distinct borrows).
        unsafe { avx512::product(m, k, n, a, a_rs, a_cs, b, ldb, c, ldc, epilogue) };
        return true;
    }
    let _ = (m, k, n, a, a_rs, a_cs, b, ldb, c, ldc, epilogue);
    false
}

#[cfg(target_arch = "x86_64")]
mod avx512 {
    use super::*;
    use crate::mlp::tanh_coefficients as tc;

    #[target_feature(enable = "avx512f")]
    #[allow(clippy::too_many_arguments)]
    pub(super) unsafe fn product(
        m: usize,
        k: usize,
        n: usize,
        a: &[f32],
        a_rs: usize,
        a_cs: usize,
        b: &[f32],
        ldb: usize,
        c: &mut [f32],
        ldc: usize,
        epilogue: Epilogue<'_>,
    ) {
        let (a, b, c) = (a.as_ptr(), b.as_ptr(), c.as_mut_ptr());
        let strip = 16 * VECS;
        // Column strips outer (B's strip, k × 48 floats, stays in L1 across the row tiles),
        // row tiles inner; the last strip is narrower and its last vector masked.
        let mut j = 0;
        while j < n {
            let cols = strip.min(n - j);
            let mut masks = [0u16; VECS];
            for (v, mask) in masks.iter_mut().enumerate() {
                let live = cols.saturating_sub(16 * v).min(16);
                *mask = if live == 16 { u16::MAX } else { (1u16 << live) - 1 };
            }
            let full = cols == strip;
            let mut i = 0;
            while i + ROWS <= m {
                if full {
                    tile::<ROWS, true>(k, a, a_rs, a_cs, b, ldb, c, ldc, i, j, &masks, epilogue);
                } else {
                    tile::<ROWS, false>(k, a, a_rs, a_cs, b, ldb, c, ldc, i, j, &masks, epilogue);
                }
                i += ROWS;
            }
            while i < m {
                tile::<1, false>(k, a, a_rs, a_cs, b, ldb, c, ldc, i, j, &masks, epilogue);
                i += 1;
            }
            j += strip;
        }
    }

    #[target_feature(enable = "avx512f")]
    #[inline]
    #[allow(clippy::too_many_arguments, clippy::needless_range_loop)]
    unsafe fn tile<const R: usize, const FULL: bool>(
        k: usize,
        a: *const f32,
        a_rs: usize,
        a_cs: usize,
        b: *const f32,
        ldb: usize,
        c: *mut f32,
        ldc: usize,
        i0: usize,
        j0: usize,
        masks: &[u16; VECS],
        epilogue: Epilogue<'_>,
    ) {
        let mut acc = [[_mm512_setzero_ps(); VECS]; R];
        for p in 0..k {
            let row = b.add(p * ldb + j0);
            let mut bv = [_mm512_setzero_ps(); VECS];
            for v in 0..VECS {
                if FULL {
                    bv[v] = _mm512_loadu_ps(row.add(16 * v));
                } else if masks[v] != 0 {
                    bv[v] = _mm512_maskz_loadu_ps(masks[v], row.add(16 * v));
                }
            }
            for r in 0..R {
                let w = _mm512_set1_ps(*a.add((i0 + r) * a_rs + p * a_cs));
                for v in 0..VECS {
                    acc[r][v] = _mm512_fmadd_ps(w, bv[v], acc[r][v]);
                }
            }
        }
        for r in 0..R {
            let out = c.add((i0 + r) * ldc + j0);
            for v in 0..VECS {
                if masks[v] == 0 {
                    continue;
                }
                let z = acc[r][v];
                let value = match epilogue {
                    Epilogue::BiasTanh(bias) => tanh(_mm512_add_ps(_mm512_set1_ps(bias[i0 + r]), z)),
                    Epilogue::TanhGrad(y) => {
                        let yv =
                            _mm512_maskz_loadu_ps(masks[v], y.as_ptr().add((i0 + r) * ldc + j0 + 16 * v));
                        _mm512_mul_ps(z, _mm512_sub_ps(_mm512_set1_ps(1.0), _mm512_mul_ps(yv, yv)))
                    }
                };
                _mm512_mask_storeu_ps(out.add(16 * v), masks[v], value);
            }
        }
    }

    /// [`crate::tanh_f32`] on 16 lanes, operation for operation (separate mul and add, the
    /// same compares and selects, so NaN and the clamps behave the same).
    #[target_feature(enable = "avx512f")]
    #[inline]
    unsafe fn tanh(x: __m512) -> __m512 {
        let s = _mm512_set1_ps;
        let mul = |a, b| _mm512_mul_ps(a, b);
        let add = |a, b| _mm512_add_ps(a, b);
        let xc = _mm512_mask_blend_ps(_mm512_cmp_ps_mask::<_CMP_GT_OQ>(x, s(9.0)), x, s(9.0));
        let xc = _mm512_mask_blend_ps(_mm512_cmp_ps_mask::<_CMP_LT_OQ>(x, s(-9.0)), xc, s(-9.0));
        let x2 = mul(xc, xc);
        let mut p = s(tc::A[6]);
        for &coef in tc::A[..6].iter().rev() {
            p = add(mul(p, x2), s(coef));
        }
        let p = mul(p, xc);
        let mut q = s(tc::B[3]);
        for &coef in tc::B[..3].iter().rev() {
            q = add(mul(q, x2), s(coef));
        }
        let r = _mm512_div_ps(p, q);
        let r = _mm512_mask_blend_ps(_mm512_cmp_ps_mask::<_CMP_GT_OQ>(r, s(1.0)), r, s(1.0));
        let r = _mm512_mask_blend_ps(_mm512_cmp_ps_mask::<_CMP_LT_OQ>(r, s(-1.0)), r, s(-1.0));
        let tiny = _mm512_cmp_ps_mask::<_CMP_LT_OQ>(x, s(tc::TINY))
            & _mm512_cmp_ps_mask::<_CMP_GT_OQ>(x, s(-tc::TINY));
        _mm512_mask_blend_ps(tiny, r, x)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::matmul::{matmul, Init, Op};

    fn data(len: usize, salt: usize) -> Vec<f32> {
        (0..len)
            .map(|i| ((i * 7919 + salt * 104_729) % 2003) as f32 * 1.3e-3 - 1.3)
            .collect()
    }

    #[allow(clippy::too_many_arguments)]
    /// The portable definition of both kernels: `f32::mul_add` chains from +0 in k order.
    fn reference(
        m: usize,
        k: usize,
        n: usize,
        a: &[f32],
        a_rs: usize,
        a_cs: usize,
        b: &[f32],
        epi: Epilogue<'_>,
    ) -> Vec<f32> {
        let mut c = vec![0.0f32; m * n];
        for i in 0..m {
            for j in 0..n {
                let mut acc = 0.0f32;
                for p in 0..k {
                    acc = a[i * a_rs + p * a_cs].mul_add(b[p * n + j], acc);
                }
                c[i * n + j] = match epi {
                    Epilogue::BiasTanh(bias) => crate::tanh_f32(bias[i] + acc),
                    Epilogue::TanhGrad(y) => acc * (1.0 - y[i * n + j] * y[i * n + j]),
                };
            }
        }
        c
    }

    fn bits(v: &[f32]) -> Vec<u32> {
        v.iter().map(|x| x.to_bits()).collect()
    }

    /// Both epilogues, every shape class (row tail, column tail, masked last vector, long
    /// batch), against the `mul_add` reference and against faer + the separate element-wise
    /// pass (what `Mlp` runs without these kernels), bit for bit. Inputs include values that
    /// hit tanh's clamps and its tiny-input branch, zeros, and a NaN.
    #[test]
    fn fused_kernels_equal_faer_and_the_reference_bit_for_bit() {
        let avx512 = cfg!(target_arch = "x86_64") && crate::simd::level() >= 3;
        if !avx512 {
            // Without AVX-512 the kernels must decline, so `Mlp` keeps faer and the passes.
            let mut c = vec![0.0f32; 256];
            let x = data(256, 0);
            assert!(!fused_product(
                16,
                16,
                16,
                &x,
                16,
                1,
                &x,
                16,
                &mut c,
                16,
                Epilogue::TanhGrad(&x)
            ));
            return;
        }
        for &(m, k, n) in &[
            (64, 64, 1430),
            (16, 16, 16),
            (19, 23, 75),
            (64, 64, 47),
            (33, 17, 200),
        ] {
            let mut a = data(m * k, 1);
            a[3] = 0.0;
            let mut b = data(k * n, 2);
            b[5] = 40.0; // saturates tanh
            b[7] = f32::NAN;
            let bias = data(m, 3);
            let y = data(m * n, 4);
            // Forward: W [m × k] row-major.
            let want = reference(m, k, n, &a, k, 1, &b, Epilogue::BiasTanh(&bias));
            let mut got = vec![7.0f32; m * n];
            assert!(fused_product(
                m,
                k,
                n,
                &a,
                k,
                1,
                &b,
                n,
                &mut got,
                n,
                Epilogue::BiasTanh(&bias)
            ));
            assert_eq!(bits(&got), bits(&want), "bias_tanh {m}x{k}x{n} vs reference");
            let mut faer_path = vec![0.0f32; m * n];
            let w = Op {
                data: &a,
                rs: k,
                cs: 1,
            };
            let h = Op {
                data: &b,
                rs: n,
                cs: 1,
            };
            matmul(m, k, n, w, h, &mut faer_path, n, Init::Bias(&bias));
            faer_path.iter_mut().for_each(|v| *v = crate::tanh_f32(*v));
            assert_eq!(
                bits(&got),
                bits(&faer_path),
                "bias_tanh {m}x{k}x{n} vs faer + tanh"
            );
            // Input gradient: A = Wᵀ of a [k × m] weight (rs 1, cs m).
            let wt = data(k * m, 5);
            let want = reference(m, k, n, &wt, 1, m, &b, Epilogue::TanhGrad(&y));
            let mut got = vec![7.0f32; m * n];
            assert!(fused_product(
                m,
                k,
                n,
                &wt,
                1,
                m,
                &b,
                n,
                &mut got,
                n,
                Epilogue::TanhGrad(&y)
            ));
            assert_eq!(bits(&got), bits(&want), "tanh_grad {m}x{k}x{n} vs reference");
            let mut faer_path = vec![0.0f32; m * n];
            let wop = Op {
                data: &wt,
                rs: 1,
                cs: m,
            };
            matmul(m, k, n, wop, h, &mut faer_path, n, Init::Zero);
            faer_path.iter_mut().zip(&y).for_each(|(d, &y)| *d *= 1.0 - y * y);
            assert_eq!(
                bits(&got),
                bits(&faer_path),
                "tanh_grad {m}x{k}x{n} vs faer + tanh'"
            );
        }
    }
}
