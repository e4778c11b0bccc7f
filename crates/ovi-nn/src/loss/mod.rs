//! Losses as "value + gradient with respect to the network output", plus softmax helpers.
//!
//! Every loss takes the row-major network output `[n × a]`, returns the scalar loss (summed
//! in f64, reduced by the mean over rows as PyTorch's default `reduction='mean'`), and
//! OVERWRITES `grad` (same shape) with dL/d(output), ready for [`crate::Mlp::backward`].
//! None allocates. Shapes and labels are checked; violations are [`NnError`]s.
//! [`cross_entropy_soft_grad`] is the one gradient-only variant (same gradient bits, no
//! loss value), for the hot loop that discards it.

mod cross_entropy;
mod ovi_linear;
mod ppo;
mod softmax;
mod td;

pub use cross_entropy::*;
pub use ovi_linear::*;
pub use ppo::*;
pub use softmax::*;
pub use td::*;

use crate::error::{check_len, NnError, Result};

fn check_shape(what: &'static str, out: &[f32], n: usize, a: usize, grad: &[f32]) -> Result<()> {
    if a == 0 {
        return Err(NnError::Value {
            what,
            msg: "zero output columns".into(),
        });
    }
    check_len(what, out.len(), n * a)?;
    check_len("grad", grad.len(), n * a)
}

fn check_index(what: &'static str, row: usize, index: usize, len: usize) -> Result<()> {
    if index < len {
        Ok(())
    } else {
        Err(NnError::Index {
            what,
            row,
            index,
            len,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::softmax::{softmax_into, BLOCK};
    use super::*;

    /// The blocked soft cross-entropy equals the row-by-row computation bit for bit, for
    /// the specialized class counts and a generic one, across a partial last block.
    #[test]
    fn soft_cross_entropy_blocks_match_rows() {
        for a in [2usize, 3, 4, 11] {
            let n = 2 * BLOCK + 7;
            let z: Vec<f32> = (0..n * a)
                .map(|i| ((i * 7919 % 997) as f32) * 0.37 - 150.0)
                .collect();
            let mut t: Vec<f32> = (0..n * a).map(|i| ((i * 31 % 13) as f32) + 0.5).collect();
            for row in t.chunks_exact_mut(a) {
                let s: f32 = row.iter().sum();
                row.iter_mut().for_each(|v| *v /= s);
            }
            let mut g = vec![0.0f32; n * a];
            let loss = cross_entropy_soft(&z, n, a, &t, &mut g).unwrap();
            let inv_n = 1.0 / n as f32;
            let (mut want, mut total) = (vec![0.0f32; n * a], 0.0f64);
            for ((zr, gr), tr) in z
                .chunks_exact(a)
                .zip(want.chunks_exact_mut(a))
                .zip(t.chunks_exact(a))
            {
                let (max, lse) = softmax_into(zr, gr);
                let mut psum = 0.0f32;
                for (&pk, &zk) in tr.iter().zip(zr) {
                    total -= (pk * (zk - max - lse)) as f64;
                    psum += pk;
                }
                for (gk, &pk) in gr.iter_mut().zip(tr) {
                    *gk = (psum * *gk - pk) * inv_n;
                }
            }
            let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&g), bits(&want), "gradient, a = {a}");
            assert_eq!(loss, (total / n as f64) as f32, "a = {a}");
            let mut g_only = vec![0.0f32; n * a];
            cross_entropy_soft_grad(&z, n, a, &t, &mut g_only).unwrap();
            assert_eq!(bits(&g_only), bits(&want), "gradient-only, a = {a}");
            // The blocked `softmax` equals the row-by-row one bit for bit.
            let (mut p, mut p_rows) = (vec![0.0f32; n * a], vec![0.0f32; n * a]);
            softmax(&z, a, &mut p).unwrap();
            for (zr, pr) in z.chunks_exact(a).zip(p_rows.chunks_exact_mut(a)) {
                softmax_into(zr, pr);
            }
            assert_eq!(bits(&p), bits(&p_rows), "softmax, a = {a}");
        }
    }

    #[test]
    fn helpers() {
        let z = [1.0f32, 3.0, 2.0];
        let mut p = [0.0; 3];
        softmax_row(&z, &mut p).unwrap();
        assert!((p.iter().sum::<f32>() - 1.0).abs() < 1e-6);
        let mut lp = [0.0; 3];
        log_softmax_row(&z, &mut lp).unwrap();
        for (a, b) in p.iter().zip(lp) {
            assert!((a.ln() - b).abs() < 1e-6);
        }
        assert_eq!(argmax(&z), 1);
        assert_eq!(argmax(&[2.0, 2.0]), 0);
        assert_eq!(argmax(&[f32::NAN, 1.0]), 1);
        // Inverse CDF: u below p0 → 0, just above p0+p1 → 2.
        assert_eq!(sample_from_logits(&z, 0.0), 0);
        assert_eq!(sample_from_logits(&z, (p[0] as f64) * 0.999), 0);
        assert_eq!(sample_from_logits(&z, (p[0] + p[1]) as f64 * 1.0001), 2);
        assert_eq!(sample_from_logits(&z, 0.999_999_999), 2);
        assert_eq!(sample_from_logits(&[0.0, f32::NEG_INFINITY], 0.9999999), 0);
    }

    #[test]
    fn errors_name_the_argument() {
        let mut g = [0.0; 4];
        let e = cross_entropy(&[0.0; 4], 2, 2, &[0, 2], &mut g).unwrap_err();
        assert_eq!(e.to_string(), "cross_entropy targets[1] = 2 is out of range 0..2");
        let e = cross_entropy(&[0.0; 4], 2, 2, &[0], &mut g).unwrap_err();
        assert!(e.to_string().contains("cross_entropy targets"), "{e}");
        assert!(ppo_clipped(&[0.0; 4], 2, 2, &[0, 1], &[0.0; 2], &[0.0; 2], -0.1, 0.0, &mut g).is_err());
    }

    #[test]
    fn sampling_frequencies_match_softmax() {
        let z = [0.5f32, -1.0, 1.5, 0.0];
        let mut p = [0.0; 4];
        softmax_row(&z, &mut p).unwrap();
        let mut counts = [0usize; 4];
        let m = 100_000;
        for i in 0..m {
            counts[sample_from_logits(&z, (i as f64 + 0.5) / m as f64)] += 1;
        }
        for k in 0..4 {
            assert!((counts[k] as f64 / m as f64 - p[k] as f64).abs() < 1e-4);
        }
    }
}
