//! The `A·B` kernel along the batch (forward and input-gradient products with a small
//! dimension): register tiles, a zero-padded vector tile for the batch tail, and independent
//! chains for narrow products.

use super::{Init, Op};
use crate::simd::multiversion;

const NR: usize = 32;

multiversion! {
/// `C[m×n] (+)= A[m×k]·B[k×n]` with B, C row-major and n long: register tiles of
/// 4 (AVX-512) or 2 rows × 32 columns, A's entries broadcast; the last `n mod 32` columns
/// go to [`padded_tail`] or [`narrow`].
pub(super) fn wide(m: usize, k: usize, n: usize, a: Op<'_>, b: &[f32], ldb: usize, c: &mut [f32], ldc: usize, init: Init<'_>) {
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
