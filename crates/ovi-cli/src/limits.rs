//! The CLI's limits on sizes, and clap value parsers that enforce them, so that a zero or a
//! size that cannot fit is refused at parse time with the flag's name and the limit — before
//! anything is allocated or run.

/// `ovi run --n-traj`: the offline dataset collects N expert trajectories up front (up to
/// ~1000 steps each), so 10,000 keeps it within a few hundred MB. The paper's largest N is 100s.
pub const MAX_N_TRAJ: usize = 10_000;
/// Evaluation episodes (`expert eval --episodes`, `--eval-episodes`): one float per episode.
pub const MAX_EPISODES: usize = 1_000_000;
/// Parallel environments (`env bench --num-envs`, `expert train --n-envs`).
pub const MAX_NUM_ENVS: usize = 4096;
/// `env bench --steps`: at ~10^7 steps/s, 10^12 is a day; more cannot finish.
pub const MAX_BENCH_STEPS: u64 = 1_000_000_000_000;
/// `expert train --steps`.
pub const MAX_TRAIN_STEPS: u64 = 10_000_000_000;
/// PPO's rollout buffer holds n_envs × n_steps transitions; 2^24 keeps it within a few GB.
pub const MAX_ROLLOUT: usize = 1 << 24;
/// Minibatch size, epochs and steps per rollout.
pub const MAX_BATCH: usize = 1 << 20;
/// `--discretize N`: N action bins.
pub const MAX_BINS: usize = 1024;
/// `--jobs`: worker threads.
pub const MAX_JOBS: usize = 1024;
/// `reproduce --seeds`.
pub const MAX_SEEDS: usize = 10_000;
/// `reproduce --repetitions` (tabular reproductions; the paper's is 500).
pub const MAX_REPETITIONS: usize = 1_000_000;
/// `tabular run --k` and `--tau-e` (the defaults are 10 to 500): τ_E demonstrations are held in
/// memory, H pairs each, so 10^6 keeps them within a few hundred MB.
pub const MAX_ITERATIONS: usize = 1_000_000;
/// `tabular instance` sizes (`--states`, `--actions`, `--horizon`, `--n`, `--x`,
/// `--class-size`, `--variant`): an instance is dense, H × S × A × S floats.
pub const MAX_INSTANCE_SIZE: usize = 10_000;
/// `tabular instance random`: H × S × A × max(S, class size) entries, 10^8 (under 1 GB).
pub const MAX_INSTANCE_CELLS: usize = 100_000_000;

fn parse_u64(s: &str) -> Result<u64, String> {
    s.trim()
        .parse::<u64>()
        .map_err(|_| format!("expected a whole number ≥ 0, got {s:?}"))
}

fn check(v: u64, min: u64, max: u64) -> Result<u64, String> {
    if v < min {
        Err(format!("must be at least {min}"))
    } else if v > max {
        Err(format!("must be at most {max} (the limit)"))
    } else {
        Ok(v)
    }
}

/// A `usize` in `MIN..=MAX`.
pub fn usize_in<const MIN: usize, const MAX: usize>(s: &str) -> Result<usize, String> {
    check(parse_u64(s)?, MIN as u64, MAX as u64).map(|v| v as usize)
}

/// A `u64` in `MIN..=MAX`.
pub fn u64_in<const MIN: u64, const MAX: u64>(s: &str) -> Result<u64, String> {
    check(parse_u64(s)?, MIN, MAX)
}

/// A finite float.
pub fn finite(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(v) => Err(format!("must be finite, got {v}")),
        Err(_) => Err(format!("expected a number, got {s:?}")),
    }
}

/// A finite `f32`.
pub fn finite_f32(s: &str) -> Result<f32, String> {
    let v = finite(s)?;
    if v.abs() > f32::MAX as f64 {
        return Err(format!("{v} does not fit in a 32-bit float"));
    }
    Ok(v as f32)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bounds_and_garbage() {
        assert_eq!(usize_in::<1, 10>("3"), Ok(3));
        assert!(usize_in::<1, 10>("0").unwrap_err().contains("at least 1"));
        assert!(usize_in::<1, 10>("11").unwrap_err().contains("at most 10"));
        assert!(usize_in::<1, 10>("-1").is_err());
        assert!(u64_in::<1, 10>("99999999999999999999999").is_err());
        assert!(finite("nan").is_err());
        assert!(finite_f32("1e39").is_err());
    }
}
