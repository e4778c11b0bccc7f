//! Times C[m×n] = A[m×k]·B[k×n] (f32, one thread) for the shapes of one
//! training step of a [4→w→w→2] MLP at batch 1430, with each candidate crate
//! and a plain hand-written loop. Run: `cargo run --release` in this folder.
//! The results that chose ovi-nn's products are in docs/performance.md.
use std::hint::black_box;
use std::time::Instant;

#[derive(Clone, Copy)]
struct View {
    rs: isize,
    cs: isize,
}

fn hand(m: usize, k: usize, n: usize, a: &[f32], av: View, b: &[f32], bv: View, c: &mut [f32]) {
    // c row-major [m×n]; loop order i, p, j (j innermost, contiguous in c).
    c.fill(0.0);
    for i in 0..m {
        let crow = &mut c[i * n..(i + 1) * n];
        for p in 0..k {
            let x = a[(i as isize * av.rs + p as isize * av.cs) as usize];
            for (j, cj) in crow.iter_mut().enumerate() {
                *cj += x * b[(p as isize * bv.rs + j as isize * bv.cs) as usize];
            }
        }
    }
}

fn mm(m: usize, k: usize, n: usize, a: &[f32], av: View, b: &[f32], bv: View, c: &mut [f32]) {
    unsafe {
        matrixmultiply::sgemm(
            m,
            k,
            n,
            1.0,
            a.as_ptr(),
            av.rs,
            av.cs,
            b.as_ptr(),
            bv.rs,
            bv.cs,
            0.0,
            c.as_mut_ptr(),
            n as isize,
            1,
        )
    }
}

fn gm(m: usize, k: usize, n: usize, a: &[f32], av: View, b: &[f32], bv: View, c: &mut [f32]) {
    unsafe {
        gemm::gemm(
            m,
            n,
            k,
            c.as_mut_ptr(),
            1,
            n as isize,
            false,
            a.as_ptr(),
            av.cs,
            av.rs,
            b.as_ptr(),
            bv.cs,
            bv.rs,
            0.0f32,
            1.0f32,
            false,
            false,
            false,
            gemm::Parallelism::None,
        )
    }
}

fn fa(m: usize, k: usize, n: usize, a: &[f32], av: View, b: &[f32], bv: View, c: &mut [f32]) {
    unsafe {
        let a = faer::MatRef::<f32>::from_raw_parts(a.as_ptr(), m, k, av.rs, av.cs);
        let b = faer::MatRef::<f32>::from_raw_parts(b.as_ptr(), k, n, bv.rs, bv.cs);
        let c = faer::MatMut::<f32>::from_raw_parts_mut(c.as_mut_ptr(), m, n, n as isize, 1);
        faer::linalg::matmul::matmul(c, faer::Accum::Replace, a, b, 1.0f32, faer::Par::Seq);
    }
}

/// Feature-major hand kernels: every activation is stored as [features × batch],
/// so each product is a sum of contiguous axpys or dots over the batch axis.
fn fm_axpy(m: usize, k: usize, n: usize, a: &[f32], b: &[f32], c: &mut [f32]) {
    // C[m×n] = A[m×k]·B[k×n], A row-major (tiny), B, C row-major over the batch.
    for i in 0..m {
        let crow = &mut c[i * n..(i + 1) * n];
        crow.fill(0.0);
        for p in 0..k {
            let x = a[i * k + p];
            let brow = &b[p * n..(p + 1) * n];
            for (cj, bj) in crow.iter_mut().zip(brow) {
                *cj += x * bj;
            }
        }
    }
}
fn fm_dot(m: usize, kk: usize, n: usize, a: &[f32], b: &[f32], c: &mut [f32]) {
    // C[m×n] = A[m×kk]·Bᵀ where B is [n×kk]: dots of contiguous rows, 8 lanes.
    for i in 0..m {
        for j in 0..n {
            let ar = &a[i * kk..(i + 1) * kk];
            let br = &b[j * kk..(j + 1) * kk];
            let mut acc = [0.0f32; 8];
            let (ac, at) = ar.split_at(kk / 8 * 8);
            let (bc, bt) = br.split_at(kk / 8 * 8);
            for (x, y) in ac.chunks_exact(8).zip(bc.chunks_exact(8)) {
                for l in 0..8 {
                    acc[l] += x[l] * y[l];
                }
            }
            let mut s: f32 = acc.iter().sum();
            for (x, y) in at.iter().zip(bt) {
                s += x * y;
            }
            c[i * n + j] = s;
        }
    }
}
fn fm_table(batch: usize) {
    let fill = |len: usize| -> Vec<f32> {
        (0..len)
            .map(|i| ((i * 7919 % 1000) as f32) * 1e-3 - 0.5)
            .collect()
    };
    println!("\nfeature-major layout (activations [features×batch])");
    println!(
        "{:<34} {:>9} {:>9} {:>9} {:>9} {:>9}   (µs per product)",
        "shape", "hand", "mmul", "gemm", "faer", "ovi-nn"
    );
    let rm = |cols: usize| View {
        rs: cols as isize,
        cs: 1,
    };
    let tr = |cols: usize| View {
        rs: 1,
        cs: cols as isize,
    };
    for w in [2usize, 8, 16, 64] {
        // (label, m, k, n, A view, B view, hand kind) — 0 axpy, 1 dot
        let cases: Vec<(String, usize, usize, usize, View, View, u8)> = vec![
            (
                format!("fwd W1[{w}x4]·Xt[4x{batch}]"),
                w,
                4,
                batch,
                rm(4),
                rm(batch),
                0,
            ),
            (
                format!("fwd W2[{w}x{w}]·Ht[{w}x{batch}]"),
                w,
                w,
                batch,
                rm(w),
                rm(batch),
                0,
            ),
            (
                format!("fwd W3[2x{w}]·Ht[{w}x{batch}]"),
                2,
                w,
                batch,
                rm(w),
                rm(batch),
                0,
            ),
            (
                format!("dW2 dYt[{w}x{batch}]·Ht^T"),
                w,
                batch,
                w,
                rm(batch),
                tr(batch),
                1,
            ),
            (
                format!("dW1 dYt[{w}x{batch}]·Xt^T"),
                w,
                batch,
                4,
                rm(batch),
                tr(batch),
                1,
            ),
            (
                format!("dW3 dYt[2x{batch}]·Ht^T"),
                2,
                batch,
                w,
                rm(batch),
                tr(batch),
                1,
            ),
            (
                format!("dXt W3^T[{w}x2]·dYt[2x{batch}]"),
                w,
                2,
                batch,
                tr(w),
                rm(batch),
                2,
            ),
            (
                format!("dXt W2^T[{w}x{w}]·dYt"),
                w,
                w,
                batch,
                tr(w),
                rm(batch),
                2,
            ),
        ];
        for (label, m, k, n, av, bv, kind) in cases {
            let a = fill(m * k);
            let b = fill(k * n);
            let mut row = format!("{label:<34}");
            let mut sums = vec![];
            let hand_f: F = match kind {
                0 => |m, k, n, a, _, b, _, c| fm_axpy(m, k, n, a, b, c),
                1 => |m, k, n, a, _, b, _, c| fm_dot(m, k, n, a, b, c),
                _ => |m, k, n, a, _, b, _, c| {
                    // A is the transpose of a row-major [k×m] matrix: materialize it (tiny).
                    let mut at = vec![0.0; m * k];
                    for i in 0..m {
                        for p in 0..k {
                            at[i * k + p] = a[p * m + i];
                        }
                    }
                    fm_axpy(m, k, n, &at, b, c)
                },
            };
            for f in [hand_f, mm as F, gm as F, fa as F, ovi as F] {
                let (us, s) = time(f, m, k, n, &a, av, &b, bv);
                sums.push(s);
                row += &format!(" {us:>9.2}");
            }
            let ok = sums
                .iter()
                .all(|s| (s - sums[0]).abs() <= 1e-3 * sums[0].abs().max(1.0));
            println!("{row}   {}", if ok { "" } else { "MISMATCH" });
        }
    }
}

fn ovi(m: usize, k: usize, n: usize, a: &[f32], av: View, b: &[f32], bv: View, c: &mut [f32]) {
    ovi_nn::matmul_for_bench(
        m,
        k,
        n,
        a,
        (av.rs as usize, av.cs as usize),
        b,
        (bv.rs as usize, bv.cs as usize),
        c,
        n,
        false,
    )
}

type F = fn(usize, usize, usize, &[f32], View, &[f32], View, &mut [f32]);

fn time(
    f: F,
    m: usize,
    k: usize,
    n: usize,
    a: &[f32],
    av: View,
    b: &[f32],
    bv: View,
) -> (f64, f32) {
    let mut c = vec![0.0f32; m * n];
    for _ in 0..20 {
        f(m, k, n, a, av, b, bv, &mut c);
    }
    let reps = (2_000_000_000 / (m * k * n * 2 + 20_000)).clamp(50, 200_000);
    let t = Instant::now();
    for _ in 0..reps {
        f(m, k, n, black_box(a), av, black_box(b), bv, &mut c);
        black_box(&mut c);
    }
    (
        t.elapsed().as_secs_f64() * 1e6 / reps as f64,
        c.iter().sum(),
    )
}

fn main() {
    let batch = 1430;
    let fill = |len: usize| -> Vec<f32> {
        (0..len)
            .map(|i| ((i * 7919 % 1000) as f32) * 1e-3 - 0.5)
            .collect()
    };
    println!(
        "{:<34} {:>9} {:>9} {:>9} {:>9}   (µs per product)",
        "shape", "hand", "mmul", "gemm", "faer"
    );
    fm_table(batch);
    println!("\nrow-major layout (activations [batch×features])");
    for w in [2usize, 8, 64] {
        // (label, m, k, n, A view, B view) with A, B stored as the engine stores them.
        let rm = |cols: usize| View {
            rs: cols as isize,
            cs: 1,
        };
        let tr = |cols: usize| View {
            rs: 1,
            cs: cols as isize,
        };
        let cases: Vec<(String, usize, usize, usize, View, View)> = vec![
            (
                format!("fwd X[{batch}x4]·W1ᵀ[4x{w}]"),
                batch,
                4,
                w,
                rm(4),
                tr(4),
            ),
            (
                format!("fwd H[{batch}x{w}]·W2ᵀ[{w}x{w}]"),
                batch,
                w,
                w,
                rm(w),
                tr(w),
            ),
            (
                format!("fwd H[{batch}x{w}]·W3ᵀ[{w}x2]"),
                batch,
                w,
                2,
                rm(w),
                tr(w),
            ),
            (
                format!("dW2 dYᵀ[{w}x{batch}]·H[{batch}x{w}]"),
                w,
                batch,
                w,
                tr(w),
                rm(w),
            ),
            (
                format!("dW1 dYᵀ[{w}x{batch}]·X[{batch}x4]"),
                w,
                batch,
                4,
                tr(w),
                rm(4),
            ),
            (
                format!("dX dY[{batch}x2]·W3[2x{w}]"),
                batch,
                2,
                w,
                rm(2),
                rm(w),
            ),
            (
                format!("dX dY[{batch}x{w}]·W2[{w}x{w}]"),
                batch,
                w,
                w,
                rm(w),
                rm(w),
            ),
        ];
        for (label, m, k, n, av, bv) in cases {
            let a = fill(m * k);
            let b = fill(k * n);
            let mut row = format!("{label:<34}");
            let mut sums = vec![];
            for f in [hand as F, mm as F, gm as F, fa as F] {
                let (us, s) = time(f, m, k, n, &a, av, &b, bv);
                sums.push(s);
                row += &format!(" {us:>9.2}");
            }
            let ok = sums
                .iter()
                .all(|s| (s - sums[0]).abs() <= 1e-3 * sums[0].abs().max(1.0));
            println!("{row}   {}", if ok { "" } else { "MISMATCH" });
        }
    }
}
