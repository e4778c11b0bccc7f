//! Runtime CPU dispatch for the element-wise loops and small kernels, plus vectorizable
//! `exp` / `ln`.
//!
//! The code is written once as plain loops; [`multiversion!`] compiles it three times
//! (AVX-512F, AVX2, baseline SSE2) and picks the best the CPU has. No FMA is enabled and
//! the loops fix their own accumulation order, so all three builds perform the same IEEE
//! operations in the same order: results are bit-identical whatever the CPU's vector width.

/// Defines `fn name(args) -> ret { body }` with AVX-512F / AVX2 / baseline builds.
macro_rules! multiversion {
    ($(#[$m:meta])* $vis:vis fn $name:ident($($arg:ident : $ty:ty),* $(,)?) $(-> $ret:ty)? $body:block) => {
        $(#[$m])*
        #[allow(clippy::too_many_arguments)]
        $vis fn $name($($arg: $ty),*) $(-> $ret)? {
            #[inline(always)]
            #[allow(clippy::too_many_arguments)]
            fn inner($($arg: $ty),*) $(-> $ret)? $body
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx512f")]
                #[allow(clippy::too_many_arguments)]
                unsafe fn v512($($arg: $ty),*) $(-> $ret)? { inner($($arg),*) }
                #[target_feature(enable = "avx2")]
                #[allow(clippy::too_many_arguments)]
                unsafe fn v256($($arg: $ty),*) $(-> $ret)? { inner($($arg),*) }
                match $crate::simd::level() {
                    // SAFETY: `level` reports AVX-512F only if the CPU supports it.
                    3 => return unsafe { v512($($arg),*) },
                    // SAFETY: `level` reports AVX2 only if the CPU supports it.
                    2 => return unsafe { v256($($arg),*) },
                    _ => {}
                }
            }
            inner($($arg),*)
        }
    };
}
pub(crate) use multiversion;

/// The instruction set the kernels use: 3 = AVX-512F, 2 = AVX2, 1 = baseline. The best the
/// CPU has, unless `OVI_SIMD` (`avx512`, `avx2`, `sse2`) asks for a lower one (results
/// are the same bits whichever is used; only speed differs). Read once per process.
#[cfg(target_arch = "x86_64")]
pub(crate) fn level() -> u8 {
    use std::sync::OnceLock;
    static LEVEL: OnceLock<u8> = OnceLock::new();
    *LEVEL.get_or_init(|| {
        let best = if std::arch::is_x86_feature_detected!("avx512f") {
            3
        } else if std::arch::is_x86_feature_detected!("avx2") {
            2
        } else {
            1
        };
        let asked = match std::env::var("OVI_SIMD").as_deref() {
            Ok("avx512") => 3,
            Ok("avx2") => 2,
            Ok("sse2") => 1,
            _ => 3,
        };
        best.min(asked)
    })
}

/// e^x for x ≤ 0 or moderate x, in f32, branch-free (Cephes `expf`): x = n·ln2 + r,
/// a degree-5 polynomial for e^r, 2^n from the exponent bits. Relative error < 2e-7 on
/// [−87, 88]; inputs below −87.3 give ~1e-38 rather than 0 (harmless in a softmax).
#[allow(clippy::manual_clamp, clippy::excessive_precision)]
#[inline(always)]
pub(crate) fn exp_f32(x: f32) -> f32 {
    const LOG2E: f32 = std::f32::consts::LOG2_E;
    const C1: f32 = 0.693_359_4;
    const C2: f32 = -2.121_944_4e-4;
    const MAGIC: f32 = 12_582_912.0; // 1.5·2^23: adding it rounds to an integer
    let x = if x > 88.0 {
        88.0
    } else if x < -87.3 {
        -87.3
    } else {
        x
    };
    let t = x * LOG2E + MAGIC;
    let n_bits = t.to_bits().wrapping_sub(MAGIC.to_bits()); // n as i32 bits
    let fx = t - MAGIC;
    let r = x - fx * C1 - fx * C2;
    let z = r * r;
    let p = ((((1.987_569_2e-4 * r + 1.398_2e-3) * r + 8.333_452e-3) * r + 4.166_579_6e-2) * r
        + 1.666_666_5e-1)
        * r
        + 5.000_000_1e-1;
    let y = p * z + r + 1.0;
    let scale = f32::from_bits(n_bits.wrapping_add(127) << 23);
    y * scale
}

/// ln x for finite x > 0, branch-free (Cephes `logf`). Relative error < 2e-7 on normal
/// inputs; the softmax only calls it with sums in [1, classes].
#[allow(clippy::excessive_precision)]
#[inline(always)]
pub(crate) fn ln_f32(x: f32) -> f32 {
    const SQRTHF: f32 = std::f32::consts::FRAC_1_SQRT_2;
    let bits = x.to_bits();
    let mut e = ((bits >> 23) & 0xff) as i32 - 126;
    let m = f32::from_bits((bits & 0x007f_ffff) | 0x3f00_0000); // in [0.5, 1)
    let small = m < SQRTHF;
    e -= small as i32;
    let v = if small { m + m - 1.0 } else { m - 1.0 };
    let z = v * v;
    let mut y = ((((((((7.037_683_6e-2 * v - 1.151_461e-1) * v + 1.167_699_9e-1) * v - 1.242_014_1e-1)
        * v
        + 1.424_932_3e-1)
        * v
        - 1.666_805_8e-1)
        * v
        + 2.000_071_4e-1)
        * v
        - 2.499_999_4e-1)
        * v
        + 3.333_333_1e-1)
        * v
        * z;
    let ef = e as f32;
    y += -2.121_944_4e-4 * ef;
    y += -0.5 * z;
    v + y + 0.693_359_4 * ef
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exp_and_ln_accuracy() {
        let mut worst = 0.0f64;
        let mut x = -87.0f64;
        while x < 88.0 {
            let got = exp_f32(x as f32) as f64;
            let want = (x as f32 as f64).exp();
            worst = worst.max(((got - want) / want).abs());
            x += 0.0123;
        }
        assert!(worst < 3e-7, "exp rel error {worst}");
        assert_eq!(exp_f32(0.0), 1.0);
        let mut worst = 0.0f64;
        let mut x = 1e-30f64;
        while x < 1e30 {
            let got = ln_f32(x as f32) as f64;
            let want = (x as f32 as f64).ln();
            worst = worst.max((got - want).abs() / want.abs().max(1.0));
            x *= 1.0137;
        }
        assert!(worst < 3e-7, "ln error {worst}");
        assert_eq!(ln_f32(1.0), 0.0);
    }
}
