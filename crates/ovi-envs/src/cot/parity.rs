//! `CoT-Parity-v0`: a compositional chain of thought in which every intermediate token decides
//! the answer — running sums modulo `modulus` (running parities for the default 2), in the
//! token-level MDP of sec:llm_tradeoff (ovi-paper.tex L836–L851).
//!
//! # The task
//! The prompt is `horizon` digits `x_1..x_H ∈ 0..modulus`; `Σ = 0..modulus`. The correct chain
//! of thought writes the running sums `c_h = (x_1 + … + x_h) mod modulus`, and its last token
//! `c_H` is the answer (the parity of the prompt for modulus 2). The verifier **checks the
//! whole chain**: `r(x, y) = 1{y_h = c_h for every h}`, so exactly one response per prompt is
//! correct and a wrong intermediate token is fatal.
//!
//! The expert follows its own chain: it writes `y_h = (y_{h−1} + x_h) mod modulus`
//! (`y_0 = 0`), reading only the previous token and one prompt digit. On correct prefixes this
//! is `c_h`, the only good token, so every [`super::CotExpert`] writes it (there is one
//! correct answer, hence no choice among correct answers for the kinds to differ on); on a
//! prefix that already went wrong no correct response is reachable and every kind writes the
//! same chain-following token ([`CotTask::fallback_token`]). So the three kinds are one
//! expert, and it is the local rule at every state.
//!
//! # Why it is built this way (the claim it measures)
//! This is the control for [`super::many_answers`]: both representations are small.
//! - The expert's policy reads two positions (`y_{h−1}`, `x_h`): policy realizability holds in
//!   a small class, and BC / SFT should do as well as OVI.
//! - `Q^E_h(x_h, a) = 1{y_j = y_{j−1} + x_j for all j < h} · 1{a = y_{h−1} + x_h}` is a
//!   conjunction of local checks — a process verifier a small network (or a causal
//!   transformer) represents. Checking the chain is what makes it local: with an answer-only
//!   verifier, `Q^E_h` of the chain-following expert would be `1{a = c_h(x)}`, which needs the
//!   whole prefix parity of the prompt — the "stronger representational requirement" of L850
//!   without its payoff.
//! - Without the chain, the answer is the full parity of the prompt, the classic target a
//!   small network cannot learn from (prompt, answer) pairs alone: CoT supervision (or the
//!   process verifier) turns it into H local steps (L848).
//! - The sequence-level view (L846) faces a needle: one accepted response among `|Σ|^H`.
//!
//! # Reward class (for the sequence-level baseline)
//! Member `i` (of `reward_class ≤ 2^H`) checks the running sums over a subset of the prompt
//! positions: `y_h = Σ_{l ≤ h, l ∈ M_v} x_l mod modulus` for every `h`, with
//! `v = (i − true_member) mod |R|` and mask `M_v = all positions XOR v` (bit `l` of `v` drops
//! or adds position `l + 1`). Member `true_member` (mask = all positions) is the true verifier.

use super::params::{check_range, pairs, Reader, RewardClassParams};
use super::{CotTask, Shape, MAX_HORIZON, MAX_REWARD_CLASS, MAX_VOCAB};
use crate::EnvError;

/// The registered id.
pub const ID: &str = "CoT-Parity-v0";
/// Default horizon (the registry's `max_episode_steps`).
pub const DEFAULT_HORIZON: usize = 8;

/// Parameters of [`Parity`]; keys as in [`ParityParams::KEYS`]. Defaults: `horizon` 8,
/// `modulus` 2, `reward_class` 8 (2^horizon below horizon 3), `true_member` 5 mod
/// `reward_class`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ParityParams {
    /// `horizon`: H = prompt length = chain length (1..=32).
    pub horizon: usize,
    /// `modulus`: the sums are taken modulo this; also |Σ| and the prompt alphabet (2..=16).
    pub modulus: usize,
    /// The sequence-level baseline's reward class (at most 2^horizon members).
    pub class: RewardClassParams,
}

impl Default for ParityParams {
    fn default() -> Self {
        ParityParams {
            horizon: DEFAULT_HORIZON,
            modulus: 2,
            class: RewardClassParams {
                reward_class: 8,
                true_member: 5,
            },
        }
    }
}

impl ParityParams {
    pub const KEYS: &'static [&'static str] = &["horizon", "modulus", "reward_class", "true_member"];

    /// The defaults overridden by `pairs`, validated.
    pub fn from_pairs(pairs: &[(String, String)]) -> Result<Self, EnvError> {
        let d = Self::default();
        let mut r = Reader::new(ID, pairs)?;
        let horizon = r.usize("horizon", d.horizon)?;
        // There are only 2^horizon masks: below horizon 3 the default class is all of them.
        let class_default = if horizon < 3 {
            1 << horizon
        } else {
            d.class.reward_class
        };
        let p = ParityParams {
            horizon,
            modulus: r.usize("modulus", d.modulus)?,
            class: RewardClassParams::read(&mut r, class_default, d.class.true_member)?,
        };
        r.finish(Self::KEYS)?;
        p.validate()?;
        Ok(p)
    }

    pub fn validate(&self) -> Result<(), EnvError> {
        check_range(ID, "horizon", self.horizon, 1, MAX_HORIZON)?;
        check_range(ID, "modulus", self.modulus, 2, MAX_VOCAB)?;
        // 2^horizon distinct masks (horizon ≤ 32, so the shift fits).
        let masks = (1u64 << self.horizon).min(MAX_REWARD_CLASS as u64) as usize;
        self.class.validate(ID, masks)
    }

    pub fn to_pairs(&self) -> Vec<(String, String)> {
        let own = [self.horizon.to_string(), self.modulus.to_string()];
        pairs(Self::KEYS, own.into_iter().chain(self.class.values()))
    }
}

/// The running-sum task (module doc).
#[derive(Debug, Clone, Default)]
pub struct Parity {
    p: ParityParams,
}

impl Parity {
    pub fn new(p: ParityParams) -> Result<Self, EnvError> {
        p.validate()?;
        Ok(Parity { p })
    }

    pub fn params(&self) -> &ParityParams {
        &self.p
    }

    /// The mask of member `i` (bit `l` set: position `l + 1` is summed).
    pub fn member_mask(&self, i: usize) -> u64 {
        let v = self.p.class.offset(i) as u64;
        ((1u64 << self.p.horizon) - 1) ^ v
    }

    /// The one good token after a correct masked chain (none after a wrong one).
    fn good_for_mask(&self, mask: u64, x: &[usize], prefix: &[usize], good: &mut [bool]) {
        good.fill(false);
        if self.chain_ok(mask, x, prefix) {
            let last = prefix.last().copied().unwrap_or(0);
            let h = prefix.len();
            let add = if (mask >> h) & 1 == 1 { x[h] } else { 0 };
            good[(last + add) % self.p.modulus] = true;
        }
    }

    /// Whether `y` (any length ≤ H) is the running-sum chain over the positions in `mask`.
    fn chain_ok(&self, mask: u64, x: &[usize], y: &[usize]) -> bool {
        let m = self.p.modulus;
        let mut c = 0;
        for (l, &t) in y.iter().enumerate() {
            if (mask >> l) & 1 == 1 {
                c = (c + x[l]) % m;
            }
            if t != c {
                return false;
            }
        }
        true
    }
}

impl CotTask for Parity {
    fn id(&self) -> &'static str {
        ID
    }

    fn shape(&self) -> Shape {
        Shape {
            horizon: self.p.horizon,
            vocab: self.p.modulus,
            prompt_len: self.p.horizon,
            prompt_vocab: self.p.modulus,
        }
    }

    fn params(&self) -> Vec<(String, String)> {
        self.p.to_pairs()
    }

    fn accepts(&self, x: &[usize], y: &[usize]) -> bool {
        self.chain_ok(u64::MAX, x, y)
    }

    fn good_tokens(&self, x: &[usize], prefix: &[usize], good: &mut [bool]) {
        self.good_for_mask(u64::MAX, x, prefix, good)
    }

    /// The expert has no key: its policy is the local chain rule.
    fn expert_key(&self) -> u64 {
        0
    }

    /// The chain-following token `(y_{h−1} + x_h) mod modulus`, also where the chain is wrong.
    fn fallback_token(&self, x: &[usize], prefix: &[usize]) -> usize {
        let last = prefix.last().copied().unwrap_or(0);
        (last + x[prefix.len()]) % self.p.modulus
    }

    fn reward_class_size(&self) -> usize {
        self.p.class.reward_class
    }

    fn true_member(&self) -> usize {
        self.p.class.true_member
    }

    fn member_accepts(&self, i: usize, x: &[usize], y: &[usize]) -> bool {
        self.chain_ok(self.member_mask(i), x, y)
    }

    fn member_good_tokens(&self, i: usize, x: &[usize], prefix: &[usize], good: &mut [bool]) {
        self.good_for_mask(self.member_mask(i), x, prefix, good)
    }
}
