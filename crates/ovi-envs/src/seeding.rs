//! numpy-compatible random numbers: `SeedSequence`, `PCG64` and `Generator` draws.
//!
//! Gymnasium seeds every environment with
//! `np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed)))`
//! (`gymnasium.utils.seeding.np_random`). To give bit-for-bit the same episodes we
//! reproduce that chain exactly:
//!
//! - [`SeedSequence`]: numpy's entropy-pool hashing (pool size 4, 32-bit words) for an
//!   integer entropy and an empty spawn key, and `generate_state`.
//! - [`Pcg64`]: PCG XSL-RR 128/64 (the `setseq` variant), seeded as numpy's
//!   `PCG64(SeedSequence)` does from four `u64` words: `state = w0 << 64 | w1`,
//!   `inc = w2 << 64 | w3`. numpy *steps before* producing each output, so we do too.
//! - [`NpRandom`]: the `Generator` methods the environments use
//!   (`random`, `uniform`), with numpy's `next_double = (u64 >> 11) * 2^-53`.
//!
//! Golden values in the tests below were produced by numpy 2.4.

/// numpy's `SeedSequence` constants (`numpy/random/bit_generator.pyx`).
const INIT_A: u32 = 0x43b0_d7e5;
const MULT_A: u32 = 0x931e_8875;
const INIT_B: u32 = 0x8b51_f9dd;
const MULT_B: u32 = 0x58f3_8ded;
const MIX_MULT_L: u32 = 0xca01_f9dd;
const MIX_MULT_R: u32 = 0x4973_f715;
const XSHIFT: u32 = 16;
const POOL_SIZE: usize = 4;

/// numpy's `SeedSequence(entropy)` for a non-negative integer entropy and no spawn key.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SeedSequence {
    pool: [u32; POOL_SIZE],
}

fn hashmix(value: u32, hash_const: &mut u32) -> u32 {
    let mut v = value ^ *hash_const;
    *hash_const = hash_const.wrapping_mul(MULT_A);
    v = v.wrapping_mul(*hash_const);
    v ^ (v >> XSHIFT)
}

fn mix(x: u32, y: u32) -> u32 {
    let r = MIX_MULT_L
        .wrapping_mul(x)
        .wrapping_sub(MIX_MULT_R.wrapping_mul(y));
    r ^ (r >> XSHIFT)
}

impl SeedSequence {
    /// `SeedSequence(entropy)`. numpy splits the integer into little-endian 32-bit
    /// words (`0` becomes the single word `[0]`).
    pub fn new(entropy: u128) -> Self {
        let mut words = Vec::with_capacity(4);
        let mut n = entropy;
        if n == 0 {
            words.push(0u32);
        }
        while n > 0 {
            words.push((n & 0xffff_ffff) as u32);
            n >>= 32;
        }
        let mut pool = [0u32; POOL_SIZE];
        let mut hash_const = INIT_A;
        for (i, slot) in pool.iter_mut().enumerate() {
            let w = words.get(i).copied().unwrap_or(0);
            *slot = hashmix(w, &mut hash_const);
        }
        for i_src in 0..POOL_SIZE {
            for i_dst in 0..POOL_SIZE {
                if i_src != i_dst {
                    let h = hashmix(pool[i_src], &mut hash_const);
                    pool[i_dst] = mix(pool[i_dst], h);
                }
            }
        }
        for &w in words.iter().skip(POOL_SIZE) {
            for slot in pool.iter_mut() {
                let h = hashmix(w, &mut hash_const);
                *slot = mix(*slot, h);
            }
        }
        SeedSequence { pool }
    }

    /// The mixed entropy pool (numpy's `SeedSequence.pool`).
    pub fn pool(&self) -> [u32; POOL_SIZE] {
        self.pool
    }

    /// `generate_state(n_words, dtype=np.uint32)`.
    pub fn generate_state_u32(&self, n_words: usize) -> Vec<u32> {
        let mut hash_const = INIT_B;
        (0..n_words)
            .map(|i| {
                let mut v = self.pool[i % POOL_SIZE] ^ hash_const;
                hash_const = hash_const.wrapping_mul(MULT_B);
                v = v.wrapping_mul(hash_const);
                v ^ (v >> XSHIFT)
            })
            .collect()
    }

    /// `generate_state(n_words, dtype=np.uint64)`: pairs of 32-bit words viewed as
    /// little-endian `u64`s.
    pub fn generate_state_u64(&self, n_words: usize) -> Vec<u64> {
        self.generate_state_u32(2 * n_words)
            .chunks_exact(2)
            .map(|c| (c[0] as u64) | ((c[1] as u64) << 32))
            .collect()
    }
}

const PCG_MULT: u128 = 0x2360_ed05_1fc6_5da4_4385_df64_9fcc_f645;

/// numpy's `PCG64` bit generator (PCG XSL-RR 128/64).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Pcg64 {
    state: u128,
    inc: u128,
}

impl Pcg64 {
    /// `pcg_setseq_128_srandom_r(initstate, initseq)` as in numpy's `pcg64.h`.
    pub fn from_state_seq(initstate: u128, initseq: u128) -> Self {
        let mut g = Pcg64 {
            state: 0,
            inc: (initseq << 1) | 1,
        };
        g.step();
        g.state = g.state.wrapping_add(initstate);
        g.step();
        g
    }

    /// `np.random.PCG64(seed_seq)`.
    pub fn from_seed_sequence(ss: &SeedSequence) -> Self {
        let w = ss.generate_state_u64(4);
        let initstate = ((w[0] as u128) << 64) | w[1] as u128;
        let initseq = ((w[2] as u128) << 64) | w[3] as u128;
        Self::from_state_seq(initstate, initseq)
    }

    #[inline]
    fn step(&mut self) {
        self.state = self.state.wrapping_mul(PCG_MULT).wrapping_add(self.inc);
    }

    /// `next_uint64`: numpy steps first, then outputs XSL-RR of the new state.
    #[inline]
    pub fn next_u64(&mut self) -> u64 {
        self.step();
        let s = self.state;
        let xored = ((s >> 64) as u64) ^ (s as u64);
        let rot = (s >> 122) as u32;
        xored.rotate_right(rot)
    }
}

/// Gymnasium's `env.np_random`: a numpy `Generator` over `PCG64`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NpRandom {
    bitgen: Pcg64,
}

impl NpRandom {
    /// `gymnasium.utils.seeding.np_random(seed)`.
    pub fn from_seed(seed: u64) -> Self {
        NpRandom {
            bitgen: Pcg64::from_seed_sequence(&SeedSequence::new(seed as u128)),
        }
    }

    /// Raw 64-bit draw (`bit_generator.random_raw()`).
    #[inline]
    pub fn next_u64(&mut self) -> u64 {
        self.bitgen.next_u64()
    }

    /// `Generator.random()`: a double in `[0, 1)` with 53 random bits.
    #[inline]
    pub fn random(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / 9_007_199_254_740_992.0)
    }

    /// `Generator.uniform(low, high)`: numpy computes `low + (high - low) * random()`.
    #[inline]
    pub fn uniform(&mut self, low: f64, high: f64) -> f64 {
        let range = high - low;
        low + range * self.random()
    }

    /// `Generator.uniform(low, high, size=n)` for scalar bounds.
    pub fn uniform_n(&mut self, low: f64, high: f64, n: usize) -> Vec<f64> {
        (0..n).map(|_| self.uniform(low, high)).collect()
    }

    /// A uniformly random index in `0..n` (Lemire's nearly-divisionless method on 64-bit
    /// draws). Used for random actions in benchmarks; it does not claim to reproduce
    /// numpy's `integers`, which no environment here needs.
    pub fn below(&mut self, n: u64) -> u64 {
        debug_assert!(n > 0);
        let mut m = (self.next_u64() as u128) * (n as u128);
        let mut lo = m as u64;
        if lo < n {
            let t = n.wrapping_neg() % n;
            while lo < t {
                m = (self.next_u64() as u128) * (n as u128);
                lo = m as u64;
            }
        }
        (m >> 64) as u64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    // Golden values from numpy 2.4.6:
    //   ss = np.random.SeedSequence(s); ss.pool; ss.generate_state(4, np.uint64)
    //   g = np.random.Generator(np.random.PCG64(ss)); g.bit_generator.random_raw(3)
    //   g = np.random.Generator(np.random.PCG64(np.random.SeedSequence(s))); g.random(2)
    include!("seeding_golden.rs");

    #[test]
    fn seed_sequence_pool_and_state_match_numpy() {
        for g in GOLDEN {
            let ss = SeedSequence::new(g.seed);
            assert_eq!(ss.pool(), g.pool, "pool, seed {}", g.seed);
            assert_eq!(ss.generate_state_u64(4), g.state.to_vec(), "seed {}", g.seed);
        }
    }

    #[test]
    fn pcg64_raw_and_random_match_numpy() {
        for g in GOLDEN {
            let mut bg = Pcg64::from_seed_sequence(&SeedSequence::new(g.seed));
            let raw: Vec<u64> = (0..3).map(|_| bg.next_u64()).collect();
            assert_eq!(raw, g.raw.to_vec(), "raw, seed {}", g.seed);
            let mut r = NpRandom {
                bitgen: Pcg64::from_seed_sequence(&SeedSequence::new(g.seed)),
            };
            let d: Vec<u64> = (0..2).map(|_| r.random().to_bits()).collect();
            assert_eq!(d, g.random_bits.to_vec(), "random, seed {}", g.seed);
        }
    }

    #[test]
    fn uniform_matches_numpy() {
        for g in GOLDEN {
            if g.seed > u64::MAX as u128 {
                continue;
            }
            let mut r = NpRandom::from_seed(g.seed as u64);
            let u: Vec<u64> = r.uniform_n(-0.05, 0.05, 4).iter().map(|x| x.to_bits()).collect();
            assert_eq!(u, g.uniform_bits.to_vec(), "uniform, seed {}", g.seed);
        }
    }

    #[test]
    fn below_is_in_range_and_covers() {
        let mut r = NpRandom::from_seed(1);
        let mut seen = [0usize; 3];
        for _ in 0..3000 {
            seen[r.below(3) as usize] += 1;
        }
        assert!(seen.iter().all(|&c| c > 800), "{seen:?}");
    }
}
