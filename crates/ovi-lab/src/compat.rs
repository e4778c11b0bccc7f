//! Stand-in for `ovi_il::IlConfig::validate`, which is landing on main with the ovi-il
//! rework (the one place config values are checked). An inherent method takes precedence
//! over this trait's, so once it lands callers use it unchanged; then delete this module
//! and its imports. The checks are the ones the sweep spec used to make itself.

use ovi_il::{IlConfig, IlError};

/// `IlConfig::validate(&self) -> Result<(), IlError>`, as it will be on main.
pub trait ValidateIlConfig {
    /// Checks every field, naming the first bad one (`field `ovi.q_lr`: …`).
    fn validate(&self) -> Result<(), IlError>;
}

fn bad(field: &str, msg: impl std::fmt::Display) -> IlError {
    IlError::Invalid(format!("field `{field}`: {msg}"))
}

impl ValidateIlConfig for IlConfig {
    fn validate(&self) -> Result<(), IlError> {
        let c = &self.common;
        if c.eval_episodes == 0 {
            return Err(bad("common.eval_episodes", "must be ≥ 1"));
        }
        if c.hidden_layers == 0 {
            return Err(bad("common.hidden_layers", "must be ≥ 1"));
        }
        if c.subsample == Some(0) {
            return Err(bad("common.subsample", "must be ≥ 1"));
        }
        if c.offline_trajectories == Some(0) {
            return Err(bad("common.offline_trajectories", "must be ≥ 1"));
        }
        let lr = |f: &str, v: f64| {
            if v > 0.0 && v.is_finite() {
                Ok(())
            } else {
                Err(bad(f, format!("learning rate {v} must be > 0")))
            }
        };
        let eta = |f: &str, v: f32| {
            if v.is_finite() {
                Ok(())
            } else {
                Err(bad(f, "must be finite"))
            }
        };
        lr("ovi.q_lr", self.ovi.q_lr)?;
        lr("ovi.policy_lr", self.ovi.policy_lr)?;
        lr("spoil.q_lr", self.spoil.q_lr)?;
        lr("spoil.policy_lr", self.spoil.policy_lr)?;
        lr("bc.lr", self.bc.lr)?;
        lr("dagger.lr", self.dagger.lr)?;
        eta("ovi.eta", self.ovi.eta)?;
        eta("spoil.eta", self.spoil.eta)?;
        if !(0.0..=1.0).contains(&self.ovi.learner_fraction) {
            return Err(bad("ovi.learner_fraction", "must be in [0, 1]"));
        }
        if !(0.0..=1.0).contains(&self.dagger.alpha) {
            return Err(bad("dagger.alpha", "must be in [0, 1]"));
        }
        Ok(())
    }
}
