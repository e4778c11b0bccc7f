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

use crate::simd::multiversion;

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

const NR: usize = 32;

multiversion! {
/// `C[m×n] (+)= A[m×k]·B[k×n]` with B, C row-major and n long: register tiles of
/// 4 (AVX-512) or 2 rows × 32 columns, A's entries broadcast; the last `n mod 32` columns
/// go to [`padded_tail`] or [`narrow`].
fn wide(m: usize, k: usize, n: usize, a: Op<'_>, b: &[f32], ldb: usize, c: &mut [f32], ldc: usize, init: Init<'_>) {
    let tiled = n / NR * NR;
    // Row tiles of 4 (8 accumulator registers) with AVX-512's 32 registers; AVX2's 16
    // registers hold a 2-row tile only (4 rows spill; measured slower, docs/performance.md).
    let max_rows = if crate::simd::level() >= 3 { 4 } else { 2 };
    // Column tiles outer, row tiles inner: B's k × 32 block is read from memory once and
    // reused from L1 by every row tile.
    let mut j = 0;
    while j < tiled {
        let mut i = 0;
        while i < m {
            let rows = (m - i).min(max_rows);
            // SAFETY: `matmul` asserted that A's m × k view and B's k × n view (unit column
            // stride) lie inside their slices; this tile reads rows i..i+rows < m of A,
            // rows 0..k of B and columns j..j+32 ≤ n.
            unsafe {
                match rows {
                    4 => wide_tile::<4>(i, j, k, a, b, ldb, c, ldc, init),
                    3 => wide_tile::<3>(i, j, k, a, b, ldb, c, ldc, init),
                    2 => wide_tile::<2>(i, j, k, a, b, ldb, c, ldc, init),
                    _ => wide_tile::<1>(i, j, k, a, b, ldb, c, ldc, init),
                }
            }
            i += rows;
        }
        j += NR;
    }
    if n - tiled >= TAIL_MIN && k <= TAIL_MAX_K {
        padded_tail(m, k, tiled, n, a, b, ldb, c, ldc, init);
    } else {
        narrow(m, k, tiled..n, a, b, ldb, c, ldc, init);
    }
}
}

/// Tails of at least this many columns go through a zero-padded 32-column tile instead of
/// [`narrow`]'s scalar loop.
const TAIL_MIN: usize = 8;
/// Inner dimensions up to this fit the padded copy of B's tail on the stack (every layer of
/// the paper's networks: k ≤ 64).
const TAIL_MAX_K: usize = 64;

/// Columns `j0..n` (fewer than 32) as one vector tile: B's tail copied into a zero-padded
/// `k × 32` block, the tile computed exactly as in [`wide_tile`] (each element
/// `init + Σ_p a[i,p]·b[p,j]` in order p = 0, 1, …, so the same bits as [`narrow`]), and
/// only the real columns written back. The scalar tail was ≈ a quarter of `wide`'s time in
/// a width-64 OVI run (perf: the 1430-row batch leaves 22 tail columns per product).
#[inline(always)]
#[allow(clippy::too_many_arguments, clippy::needless_range_loop)]
fn padded_tail(
    m: usize,
    k: usize,
    j0: usize,
    n: usize,
    a: Op<'_>,
    b: &[f32],
    ldb: usize,
    c: &mut [f32],
    ldc: usize,
    init: Init<'_>,
) {
    let t = n - j0;
    let mut bp = [0.0f32; TAIL_MAX_K * NR];
    for p in 0..k {
        bp[p * NR..p * NR + t].copy_from_slice(&b[p * ldb + j0..p * ldb + n]);
    }
    let mut i = 0;
    while i < m {
        let rows = (m - i).min(4);
        match rows {
            4 => padded_tail_rows::<4>(i, k, j0, t, a, &bp, c, ldc, init),
            3 => padded_tail_rows::<3>(i, k, j0, t, a, &bp, c, ldc, init),
            2 => padded_tail_rows::<2>(i, k, j0, t, a, &bp, c, ldc, init),
            _ => padded_tail_rows::<1>(i, k, j0, t, a, &bp, c, ldc, init),
        }
        i += rows;
    }
}

#[inline(always)]
#[allow(clippy::too_many_arguments, clippy::needless_range_loop)]
fn padded_tail_rows<const MR: usize>(
    i0: usize,
    k: usize,
    j0: usize,
    t: usize,
    a: Op<'_>,
    bp: &[f32; TAIL_MAX_K * NR],
    c: &mut [f32],
    ldc: usize,
    init: Init<'_>,
) {
    let mut acc = [[0.0f32; NR]; MR];
    for r in 0..MR {
        match init {
            Init::Zero => {}
            Init::Add => acc[r][..t].copy_from_slice(&c[(i0 + r) * ldc + j0..(i0 + r) * ldc + j0 + t]),
            Init::Bias(bias) => acc[r] = [bias[i0 + r]; NR],
        }
    }
    for p in 0..k {
        let brow: &[f32; NR] = bp[p * NR..p * NR + NR].try_into().expect("NR slice");
        let mut av = [0.0f32; MR];
        for r in 0..MR {
            av[r] = a.data[(i0 + r) * a.rs + p * a.cs];
        }
        for r in 0..MR {
            for l in 0..NR {
                acc[r][l] += av[r] * brow[l];
            }
        }
    }
    for r in 0..MR {
        c[(i0 + r) * ldc + j0..(i0 + r) * ldc + j0 + t].copy_from_slice(&acc[r][..t]);
    }
}

/// The MR × 32 tile of C at rows `i0..i0+MR`, columns `j..j+32`: each element is
/// `init + Σ_p a[i,p]·b[p,j]` summed in order p = 0, 1, ….
///
/// The inner loop reads A and B through raw pointers: with slice indexing LLVM kept a
/// bounds check and a stride multiply per operand and broadcast A's entries through a
/// register (2.1–2.9× slower, same IEEE operations in the same order; docs/performance.md).
///
/// # Safety
/// The views above must lie inside `a.data` and `b` (`matmul` asserts it for the whole
/// product).
#[inline(always)]
#[allow(clippy::too_many_arguments, clippy::needless_range_loop)]
unsafe fn wide_tile<const MR: usize>(
    i0: usize,
    j: usize,
    k: usize,
    a: Op<'_>,
    b: &[f32],
    ldb: usize,
    c: &mut [f32],
    ldc: usize,
    init: Init<'_>,
) {
    let mut acc = [[0.0f32; NR]; MR];
    for r in 0..MR {
        match init {
            Init::Zero => {}
            Init::Add => acc[r].copy_from_slice(&c[(i0 + r) * ldc + j..(i0 + r) * ldc + j + NR]),
            Init::Bias(bias) => acc[r] = [bias[i0 + r]; NR],
        }
    }
    let ap = a.data.as_ptr().add(i0 * a.rs);
    let bp = b.as_ptr().add(j);
    for p in 0..k {
        let brow = &*(bp.add(p * ldb) as *const [f32; NR]);
        for r in 0..MR {
            let av = *ap.add(r * a.rs + p * a.cs);
            for l in 0..NR {
                acc[r][l] += av * brow[l];
            }
        }
    }
    for r in 0..MR {
        c[(i0 + r) * ldc + j..(i0 + r) * ldc + j + NR].copy_from_slice(&acc[r]);
    }
}

/// Rows of [`narrow`] accumulated side by side: independent dependency chains, so the
/// adds overlap instead of each waiting for the previous one. 4 measured best (8 and 6
/// spill the row pointers to the stack).
const NARROW_ROWS: usize = 4;

/// The columns `cols` of `C (+)= A·B` (fewer than 32: a batch of one observation, or the
/// tail of a long batch). Each element is still `init + Σ_p a[i,p]·b[p,j]` summed in
/// order p = 0, 1, …, exactly as in the tiles, so results do not depend on the batch size
/// or on where a column falls (tested). One forward pass on one observation (an expert
/// query or a greedy learner step) is about twice as fast as with one dependency chain per
/// element (docs/performance.md).
#[inline(always)]
#[allow(clippy::too_many_arguments, clippy::needless_range_loop)]
fn narrow(
    m: usize,
    k: usize,
    cols: std::ops::Range<usize>,
    a: Op<'_>,
    b: &[f32],
    ldb: usize,
    c: &mut [f32],
    ldc: usize,
    init: Init<'_>,
) {
    for jj in cols {
        let mut i = 0;
        while i + NARROW_ROWS <= m {
            let mut acc = [0.0f32; NARROW_ROWS];
            for r in 0..NARROW_ROWS {
                acc[r] = init.start(i + r, c[(i + r) * ldc + jj]);
            }
            if a.cs == 1 {
                // Row-major A (a layer's weights): NARROW_ROWS contiguous rows, bounds checked
                // once, so the loop is loads, multiplies and adds only.
                let rows: [&[f32]; NARROW_ROWS] =
                    std::array::from_fn(|r| &a.data[(i + r) * a.rs..(i + r) * a.rs + k]);
                let bcol = &b[jj..];
                for p in 0..k {
                    let bv = bcol[p * ldb];
                    for r in 0..NARROW_ROWS {
                        acc[r] += rows[r][p] * bv;
                    }
                }
            } else {
                for p in 0..k {
                    let bv = b[p * ldb + jj];
                    for r in 0..NARROW_ROWS {
                        acc[r] += a.data[(i + r) * a.rs + p * a.cs] * bv;
                    }
                }
            }
            for r in 0..NARROW_ROWS {
                c[(i + r) * ldc + jj] = acc[r];
            }
            i += NARROW_ROWS;
        }
        for ii in i..m {
            let mut s = init.start(ii, c[ii * ldc + jj]);
            for p in 0..k {
                s += a.data[ii * a.rs + p * a.cs] * b[p * ldb + jj];
            }
            c[ii * ldc + jj] = s;
        }
    }
}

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
fn dots(m: usize, kk: usize, n: usize, a: &[f32], lda: usize, b: &[f32], ldb: usize, c: &mut [f32], ldc: usize, init: Init<'_>) {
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
unsafe fn dots_avx512(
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
