//! `CoT-ManyAnswers-v0`: many correct responses, an expert that picks one by a rule no small
//! network represents, and a process verifier that a small network does represent — the
//! paper's ex:QfromPI ("learning to answer from correct demonstrations, with H > 1",
//! ovi-paper.tex L699–L701, built in sec:Qisweaker1 L2017–L2043) in token space, inside the
//! token-level MDP of sec:llm_tradeoff (L836–L851).
//!
//! # The task
//! The prompt is `prompt_len` digits `x_l ∈ 0..prompt_vocab`; its *target* is their sum
//! `S(x) = Σ_l x_l`. A response `y ∈ Σ^H`, `Σ = 0..vocab`, is correct iff its tokens sum to the
//! target: `r(x, y) = 1{Σ_h y_h = S(x)}`. Parameters are validated so that
//! `prompt_len · (prompt_vocab − 1) ≤ horizon · (vocab − 1)`: every prompt has correct
//! responses (usually very many: with the defaults, up to 580 of the 4096 responses).
//!
//! # Why it is built this way (the claim it measures)
//! - *Q^E is simple.* Before step `h` (prefix of `h − 1` tokens with sum `s`), a token `a`
//!   keeps a correct response reachable iff `0 ≤ S(x) − s − a ≤ (vocab − 1)(H − h)` (the
//!   remaining `H − h` tokens can add anything in that range). `S(x)`, `s` and `H − h + 1`
//!   (the number of empty response positions) are *linear* functions of the one-hot
//!   observation, so `Q^E_h(x_h, a) = 1{a ∈ G(x_h)}` is a conjunction of two integer
//!   thresholds of linear features: a ReLU network with `4·vocab` units, then `vocab`, computes
//!   it exactly, for every key, horizon and prompt length (the tests build that network).
//!   So `Q^E`-realizability (asp:q-expert-realizability) holds in a small class.
//! - *The expert's policy is not.* The [`super::CotExpert::Deterministic`] expert writes
//!   `G[hash_key(x, y_{<h}) mod |G|]`: a keyed pseudo-random function of the whole prompt and
//!   prefix. Two states with the same `(S, s, h)` — the only features `Q^E` needs — get
//!   different expert tokens, so a policy class realizing the expert (ass:policy-realizability)
//!   must contain a pseudo-random function (one per `key`), while the class built from
//!   supports (sec:Qisweaker1) has one member for all keys. This is the separation OVI
//!   exploits: it only has to find a `Q` under which the expert's tokens are greedy, and BC /
//!   SFT has to fit the hash. Expected outcome: OVI beats BC at small learner widths; the
//!   [`super::CotExpert::Uniform`] expert is the control (its policy is as simple as `Q^E`).
//! - Every expert kind is statewise optimal (it keeps the answer reachable from every state
//!   where it is reachable), which lem:pifirstrelaxed (L2070) needs for the relaxed
//!   realizability of the support indicator; here the indicator is `Q^E` itself.
//!
//! # Reward class (for the sequence-level baseline)
//! Member `i` of `R` (`reward_class` members) accepts `Σ_h y_h = S(x) + c_v` with
//! `v = (i − true_member) mod |R|` and offsets `c_0 = 0, c_1 = +1, c_2 = −1, c_3 = +2, …`:
//! member `true_member` is the true verifier. Members whose target is out of reach accept
//! nothing on that prompt.

use super::params::{pairs, PromptParams, Reader, RewardClassParams};
use super::{CotTask, Shape, MAX_REWARD_CLASS};
use crate::EnvError;

/// The registered id.
pub const ID: &str = "CoT-ManyAnswers-v0";
/// Default horizon (the registry's `max_episode_steps`).
pub const DEFAULT_HORIZON: usize = 6;

/// Parameters of [`ManyAnswers`]; keys as in [`ManyAnswersParams::KEYS`]. Defaults: `horizon`
/// 6, `vocab` 4, `prompt_len` 4, `prompt_vocab` 4, `key` 0x5eed_c07a (the expert's hash key),
/// `reward_class` 8, `true_member` 3 mod `reward_class`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ManyAnswersParams {
    /// The token layout and the expert's hash key.
    pub prompt: PromptParams,
    /// The sequence-level baseline's reward class.
    pub class: RewardClassParams,
}

impl Default for ManyAnswersParams {
    fn default() -> Self {
        ManyAnswersParams {
            prompt: PromptParams {
                horizon: DEFAULT_HORIZON,
                vocab: 4,
                prompt_len: 4,
                prompt_vocab: 4,
                key: 0x5eed_c07a,
            },
            class: RewardClassParams {
                reward_class: 8,
                true_member: 3,
            },
        }
    }
}

impl ManyAnswersParams {
    pub const KEYS: &'static [&'static str] = &[
        "horizon",
        "vocab",
        "prompt_len",
        "prompt_vocab",
        "key",
        "reward_class",
        "true_member",
    ];

    /// The defaults overridden by `pairs`, validated.
    pub fn from_pairs(pairs: &[(String, String)]) -> Result<Self, EnvError> {
        let d = Self::default();
        let mut r = Reader::new(ID, pairs)?;
        let p = ManyAnswersParams {
            prompt: PromptParams::read(&mut r, &d.prompt)?,
            class: RewardClassParams::read(&mut r, d.class.reward_class, d.class.true_member)?,
        };
        r.finish(Self::KEYS)?;
        p.validate()?;
        Ok(p)
    }

    pub fn validate(&self) -> Result<(), EnvError> {
        self.prompt.validate(ID)?;
        self.class.validate(ID, MAX_REWARD_CLASS)?;
        let PromptParams {
            horizon,
            vocab,
            prompt_len,
            prompt_vocab,
            ..
        } = self.prompt;
        let max_target = prompt_len * (prompt_vocab - 1);
        let max_sum = horizon * (vocab - 1);
        if max_target > max_sum {
            return Err(EnvError::Invalid(format!(
                "{ID}: parameter `prompt_len`: targets up to prompt_len·(prompt_vocab−1) = {max_target} \
                 exceed the largest response sum horizon·(vocab−1) = {max_sum}, so some prompts \
                 would have no correct response"
            )));
        }
        Ok(())
    }

    pub fn to_pairs(&self) -> Vec<(String, String)> {
        pairs(
            Self::KEYS,
            self.prompt.values().into_iter().chain(self.class.values()),
        )
    }
}

/// The many-answers task (module doc).
#[derive(Debug, Clone, Default)]
pub struct ManyAnswers {
    p: ManyAnswersParams,
}

impl ManyAnswers {
    pub fn new(p: ManyAnswersParams) -> Result<Self, EnvError> {
        p.validate()?;
        Ok(ManyAnswers { p })
    }

    pub fn params(&self) -> &ManyAnswersParams {
        &self.p
    }

    /// `S(x) = Σ_l x_l`.
    pub fn target(x: &[usize]) -> usize {
        x.iter().sum()
    }

    /// `good[a]`: whether `prefix · a` can still be completed to a sum of exactly `target`.
    fn good_for_target(&self, target: i64, prefix: &[usize], good: &mut [bool]) {
        let left = target - prefix.iter().sum::<usize>() as i64;
        let rest = ((self.p.prompt.horizon - prefix.len() - 1) * (self.p.prompt.vocab - 1)) as i64;
        for (a, g) in good.iter_mut().enumerate() {
            *g = (0..=rest).contains(&(left - a as i64));
        }
    }

    /// The offset `c_v` of variant `v` of the reward class: 0, +1, −1, +2, −2, …
    pub fn member_offset(&self, i: usize) -> i64 {
        let v = self.p.class.offset(i);
        let m = v.div_ceil(2) as i64;
        if v % 2 == 1 {
            m
        } else {
            -m
        }
    }
}

impl CotTask for ManyAnswers {
    fn id(&self) -> &'static str {
        ID
    }

    fn shape(&self) -> Shape {
        self.p.prompt.shape()
    }

    fn params(&self) -> Vec<(String, String)> {
        self.p.to_pairs()
    }

    fn accepts(&self, x: &[usize], y: &[usize]) -> bool {
        y.iter().sum::<usize>() == Self::target(x)
    }

    fn good_tokens(&self, x: &[usize], prefix: &[usize], good: &mut [bool]) {
        self.good_for_target(Self::target(x) as i64, prefix, good)
    }

    fn expert_key(&self) -> u64 {
        self.p.prompt.key
    }

    fn reward_class_size(&self) -> usize {
        self.p.class.reward_class
    }

    fn true_member(&self) -> usize {
        self.p.class.true_member
    }

    fn member_accepts(&self, i: usize, x: &[usize], y: &[usize]) -> bool {
        y.iter().sum::<usize>() as i64 == Self::target(x) as i64 + self.member_offset(i)
    }

    fn member_good_tokens(&self, i: usize, x: &[usize], prefix: &[usize], good: &mut [bool]) {
        self.good_for_target(Self::target(x) as i64 + self.member_offset(i), prefix, good)
    }
}
