//! Seeded random streams. Every run derives its streams from `(seed, key…)`, never from a
//! shared generator, so results do not depend on scheduling or thread count.

use rand_chacha::ChaCha8Rng;
use rand_core::{Rng, SeedableRng};

/// A deterministic random stream (ChaCha8).
#[derive(Clone, Debug)]
pub struct SimRng(ChaCha8Rng);

impl SimRng {
    pub fn new(seed: u64) -> Self {
        SimRng(ChaCha8Rng::seed_from_u64(seed))
    }

    /// An independent stream for `(seed, key)`: the key words are mixed with SplitMix64 so
    /// that neighbouring keys give unrelated streams.
    pub fn derive(seed: u64, key: &[u64]) -> Self {
        let mut h = splitmix64(seed ^ 0x6f76_6921_0000_0001);
        for &k in key {
            h = splitmix64(h ^ splitmix64(k.wrapping_add(0x9e37_79b9_7f4a_7c15)));
        }
        SimRng::new(h)
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0.next_u64()
    }

    /// Uniform in [0, 1) with 53 random bits.
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform integer in `0..n` (`n > 0`), unbiased (Lemire's method).
    pub fn below(&mut self, n: usize) -> usize {
        debug_assert!(n > 0);
        let n = n as u64;
        loop {
            let m = (self.next_u64() as u128) * (n as u128);
            let low = m as u64;
            if low >= n.wrapping_neg() % n {
                return (m >> 64) as usize;
            }
        }
    }

    /// Index drawn from the probability vector `p` (sums to 1 up to rounding; the last
    /// positive entry absorbs the rounding error).
    pub fn categorical(&mut self, p: &[f64]) -> usize {
        let u = self.uniform();
        let mut acc = 0.0;
        let mut last = 0;
        for (i, &pi) in p.iter().enumerate() {
            if pi > 0.0 {
                acc += pi;
                last = i;
                if u < acc {
                    return i;
                }
            }
        }
        last
    }

    /// Index drawn from a sparse distribution given as `(index, prob)` pairs.
    pub fn categorical_sparse(&mut self, p: &[(u32, f64)]) -> usize {
        let u = self.uniform();
        let mut acc = 0.0;
        let mut last = 0;
        for &(i, pi) in p {
            if pi > 0.0 {
                acc += pi;
                last = i as usize;
                if u < acc {
                    return i as usize;
                }
            }
        }
        last
    }

    /// A fair coin.
    pub fn bernoulli(&mut self, p: f64) -> bool {
        self.uniform() < p
    }
}

fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn derive_is_deterministic_and_key_sensitive() {
        let a = SimRng::derive(7, &[1, 2]).next_u64();
        assert_eq!(a, SimRng::derive(7, &[1, 2]).next_u64());
        assert_ne!(a, SimRng::derive(7, &[2, 1]).next_u64());
        assert_ne!(a, SimRng::derive(8, &[1, 2]).next_u64());
    }

    #[test]
    fn categorical_frequencies() {
        let mut r = SimRng::new(3);
        let p = [0.2, 0.0, 0.5, 0.3];
        let mut c = [0usize; 4];
        for _ in 0..100_000 {
            c[r.categorical(&p)] += 1;
        }
        assert_eq!(c[1], 0);
        for i in [0, 2, 3] {
            let f = c[i] as f64 / 1e5;
            assert!((f - p[i]).abs() < 0.01, "{i}: {f}");
        }
        let mut b = [0usize; 3];
        for _ in 0..30_000 {
            b[r.below(3)] += 1;
        }
        assert!(b.iter().all(|&x| (x as f64 / 3e4 - 1.0 / 3.0).abs() < 0.02));
    }
}
