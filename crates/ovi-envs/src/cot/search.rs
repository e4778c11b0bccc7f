//! `CoT-Search-v0`: a verifier whose sequence-level argmax over `Σ^H` is found only by
//! enumeration, while a process verifier (`Q^E`) exists because the expert knows the answer —
//! the computational claim of sec:llm_tradeoff (ovi-paper.tex L836–L851, L846–L848).
//!
//! # The task
//! The prompt is `prompt_len` digits `x_l ∈ 0..prompt_vocab`. For each prompt there are
//! `answers` accepted responses `t_j(x) ∈ Σ^H`, `j < answers`, the outputs of a keyed
//! pseudo-random function: `t_j(x)_h` is the `h`-th output of a [`super::splitmix64`] stream
//! started from [`super::hash_state`]`(key, j, x, [])`, modulo `vocab`. The outcome verifier is
//! `r(x, y) = 1{y = t_j(x) for some j}` (so the accepted set is pseudo-random, with density
//! `≈ answers / vocab^H`).
//!
//! # Why it is built this way (the claim it measures)
//! - *Sequence level.* A learner that treats the response as one action (MUWU; Joshi et al.,
//!   L844–L846) must compute `argmax_{y ∈ Σ^H} r̂(x, y)` for members `r̂` of its reward
//!   class. Each member is a needle: `r̂(x, y) = 0` on every non-accepted `y` and says nothing
//!   about where the accepted ones are, so with black-box access to `r̂` the argmax costs
//!   `vocab^H` evaluations in the worst case and `≈ vocab^H / (answers + 1)` on average (a
//!   greedy per-token search fails on almost every prompt; the tests measure both).
//! - *Token level.* The expert knows `t_j(x)`, so the process verifier
//!   `Q^E_h(x_h, a) = 1{prefix · a starts some t_j(x)}` exists; OVI makes H local argmax /
//!   softmax steps over Σ (`H · vocab` evaluations of a `Q`), the decomposition of L848.
//! - The representational price (L850) is explicit: `Q^E` is as pseudo-random as `r`, so the
//!   value class must be indexed like the reward class. Each member `r_i` of `R` has its own
//!   process verifier `Q_i` ([`CotTask::member_good_tokens`]), so `|Q| = |R|` and the classes
//!   differ only in what their argmax costs.
//!
//! With `answers = 1` (the default) the good token is unique on the expert's path and all
//! [`super::CotExpert`]s coincide there; with more answers they choose among the targets'
//! next tokens as documented on the kinds.
//!
//! # Reward class (for the sequence-level baseline)
//! Member `i` (of `reward_class`) is the verifier under the key `k_v` with
//! `v = (i − true_member) mod |R|`: `k_0 = key`, `k_v = splitmix64(key ^ v · 0x9E37_79B9_7F4A_7C15)`
//! for `v > 0`. Member `true_member` is the true verifier.

use super::params::{check_range, pairs, PromptParams, Reader, RewardClassParams};
use super::{hash_state, splitmix64, CotTask, Shape, MAX_HORIZON, MAX_REWARD_CLASS};
use crate::EnvError;

/// The registered id.
pub const ID: &str = "CoT-Search-v0";
/// Default horizon (the registry's `max_episode_steps`).
pub const DEFAULT_HORIZON: usize = 6;
/// Largest `answers`.
pub const MAX_ANSWERS: usize = 16;

const TAG_TARGET: u64 = 0x7a67;

/// Parameters of [`Search`]; keys as in [`SearchParams::KEYS`]. Defaults: `horizon` 6, `vocab`
/// 4, `prompt_len` 4, `prompt_vocab` 4, `key` 0xc0de_5ea2 (the verifier's key), `answers` 1,
/// `reward_class` 16, `true_member` 7 mod `reward_class`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SearchParams {
    /// The token layout and the verifier's key.
    pub prompt: PromptParams,
    /// `answers`: accepted responses per prompt (1..=16; duplicates collapse).
    pub answers: usize,
    /// The sequence-level baseline's reward class.
    pub class: RewardClassParams,
}

impl Default for SearchParams {
    fn default() -> Self {
        SearchParams {
            prompt: PromptParams {
                horizon: DEFAULT_HORIZON,
                vocab: 4,
                prompt_len: 4,
                prompt_vocab: 4,
                key: 0xc0de_5ea2,
            },
            answers: 1,
            class: RewardClassParams {
                reward_class: 16,
                true_member: 7,
            },
        }
    }
}

impl SearchParams {
    pub const KEYS: &'static [&'static str] = &[
        "horizon",
        "vocab",
        "prompt_len",
        "prompt_vocab",
        "key",
        "answers",
        "reward_class",
        "true_member",
    ];

    /// The defaults overridden by `pairs`, validated.
    pub fn from_pairs(pairs: &[(String, String)]) -> Result<Self, EnvError> {
        let d = Self::default();
        let mut r = Reader::new(ID, pairs)?;
        let p = SearchParams {
            prompt: PromptParams::read(&mut r, &d.prompt)?,
            answers: r.usize("answers", d.answers)?,
            class: RewardClassParams::read(&mut r, d.class.reward_class, d.class.true_member)?,
        };
        r.finish(Self::KEYS)?;
        p.validate()?;
        Ok(p)
    }

    pub fn validate(&self) -> Result<(), EnvError> {
        self.prompt.validate(ID)?;
        check_range(ID, "answers", self.answers, 1, MAX_ANSWERS)?;
        self.class.validate(ID, MAX_REWARD_CLASS)
    }

    pub fn to_pairs(&self) -> Vec<(String, String)> {
        let answers = std::iter::once(self.answers.to_string());
        pairs(
            Self::KEYS,
            self.prompt
                .values()
                .into_iter()
                .chain(answers)
                .chain(self.class.values()),
        )
    }
}

/// The search task (module doc).
#[derive(Debug, Clone, Default)]
pub struct Search {
    p: SearchParams,
}

impl Search {
    pub fn new(p: SearchParams) -> Result<Self, EnvError> {
        p.validate()?;
        Ok(Search { p })
    }

    pub fn params(&self) -> &SearchParams {
        &self.p
    }

    /// The verifier key of reward-class member `i`.
    pub fn member_key(&self, i: usize) -> u64 {
        let v = self.p.class.offset(i) as u64;
        if v == 0 {
            self.p.prompt.key
        } else {
            splitmix64(self.p.prompt.key ^ v.wrapping_mul(0x9E37_79B9_7F4A_7C15))
        }
    }

    /// Accepted response `j` of prompt `x` under verifier key `key`, into `out` (length H).
    pub fn target(&self, key: u64, x: &[usize], j: usize, out: &mut [usize]) {
        let mut h = hash_state(key, TAG_TARGET ^ ((j as u64) << 16), x, &[]);
        for t in out.iter_mut() {
            h = splitmix64(h);
            *t = (h % self.p.prompt.vocab as u64) as usize;
        }
    }

    fn accepts_with(&self, key: u64, x: &[usize], y: &[usize]) -> bool {
        let mut t = [0usize; MAX_HORIZON];
        let t = &mut t[..self.p.prompt.horizon];
        (0..self.p.answers).any(|j| {
            self.target(key, x, j, t);
            t == y
        })
    }

    fn good_with(&self, key: u64, x: &[usize], prefix: &[usize], good: &mut [bool]) {
        good.fill(false);
        let mut t = [0usize; MAX_HORIZON];
        let t = &mut t[..self.p.prompt.horizon];
        for j in 0..self.p.answers {
            self.target(key, x, j, t);
            if t[..prefix.len()] == *prefix {
                good[t[prefix.len()]] = true;
            }
        }
    }
}

impl CotTask for Search {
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
        self.accepts_with(self.p.prompt.key, x, y)
    }

    fn good_tokens(&self, x: &[usize], prefix: &[usize], good: &mut [bool]) {
        self.good_with(self.p.prompt.key, x, prefix, good)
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
        self.accepts_with(self.member_key(i), x, y)
    }

    fn member_good_tokens(&self, i: usize, x: &[usize], prefix: &[usize], good: &mut [bool]) {
        self.good_with(self.member_key(i), x, prefix, good)
    }
}
