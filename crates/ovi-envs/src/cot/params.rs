//! Parameters of the chain-of-thought tasks: `key=value` pairs, parsed and range-checked.
//!
//! The token-level MDP of sec:llm_tradeoff (ovi-paper.tex L836–L851) leaves the prompt
//! distribution, the vocabulary Σ, the horizon H and the verifier to the implementer, so
//! every task here takes them as parameters. A parameter set is a list of `(key, value)`
//! pairs ([`parse_params`] reads `"horizon=8,vocab=4"`); each task's params struct reads the
//! keys it knows with [`Reader`], and anything else — an unknown key, a repeated key, a value
//! that is not an integer, a value out of range — is an [`EnvError::Invalid`] whose message
//! names the parameter. Ranges are bounded so that no parameter can make an environment
//! allocate more than a few kilobytes (the enumeration of [`super::tabular`] has its own cap).

use super::{Shape, MAX_HORIZON, MAX_PROMPT_LEN, MAX_PROMPT_VOCAB, MAX_REWARD_CLASS, MAX_VOCAB};
use crate::EnvError;

/// Reads `"k1=v1,k2=v2"` (whitespace around keys and values ignored; an empty string is
/// no parameters) into pairs. A piece without `=`, or with an empty key, is an error.
pub fn parse_params(s: &str) -> Result<Vec<(String, String)>, EnvError> {
    let mut out = Vec::new();
    for piece in s.split(',') {
        let piece = piece.trim();
        if piece.is_empty() {
            continue;
        }
        let (k, v) = piece
            .split_once('=')
            .ok_or_else(|| EnvError::Invalid(format!("parameter {piece:?} is not of the form key=value")))?;
        let (k, v) = (k.trim(), v.trim());
        if k.is_empty() {
            return Err(EnvError::Invalid(format!("parameter {piece:?} has an empty key")));
        }
        out.push((k.to_string(), v.to_string()));
    }
    Ok(out)
}

/// Reads one task's parameters out of `(key, value)` pairs, remembering which keys it
/// used, so that [`Reader::finish`] can refuse the rest.
pub struct Reader<'a> {
    id: &'static str,
    pairs: &'a [(String, String)],
    used: Vec<bool>,
}

impl<'a> Reader<'a> {
    /// Refuses a key given twice.
    pub fn new(id: &'static str, pairs: &'a [(String, String)]) -> Result<Self, EnvError> {
        for (i, (k, _)) in pairs.iter().enumerate() {
            if pairs[..i].iter().any(|(k2, _)| k2 == k) {
                return Err(EnvError::Invalid(format!("{id}: parameter `{k}` is given twice")));
            }
        }
        Ok(Reader {
            id,
            pairs,
            used: vec![false; pairs.len()],
        })
    }

    fn raw(&mut self, key: &str) -> Option<&'a str> {
        let i = self.pairs.iter().position(|(k, _)| k == key)?;
        self.used[i] = true;
        Some(self.pairs[i].1.as_str())
    }

    /// A non-negative integer (decimal), or `default` when absent.
    pub fn usize(&mut self, key: &str, default: usize) -> Result<usize, EnvError> {
        match self.raw(key) {
            None => Ok(default),
            Some(v) => v.parse::<usize>().map_err(|_| {
                EnvError::Invalid(format!(
                    "{}: parameter `{key}`: {v:?} is not a non-negative integer",
                    self.id
                ))
            }),
        }
    }

    /// A `u64` in decimal or `0x` hexadecimal, or `default` when absent.
    pub fn u64(&mut self, key: &str, default: u64) -> Result<u64, EnvError> {
        match self.raw(key) {
            None => Ok(default),
            Some(v) => {
                let parsed = match v.strip_prefix("0x").or_else(|| v.strip_prefix("0X")) {
                    Some(hex) => u64::from_str_radix(hex, 16),
                    None => v.parse::<u64>(),
                };
                parsed.map_err(|_| {
                    EnvError::Invalid(format!(
                        "{}: parameter `{key}`: {v:?} is not a 64-bit unsigned integer (decimal or 0x hex)",
                        self.id
                    ))
                })
            }
        }
    }

    /// Refuses every key not read, listing the known ones.
    pub fn finish(self, known: &[&str]) -> Result<(), EnvError> {
        match self.used.iter().position(|u| !u) {
            None => Ok(()),
            Some(i) => Err(EnvError::Invalid(format!(
                "{}: unknown parameter `{}` (known: {})",
                self.id,
                self.pairs[i].0,
                known.join(", ")
            ))),
        }
    }
}

/// `Err` naming `name` unless `lo <= value <= hi`.
pub fn check_range(id: &str, name: &str, value: usize, lo: usize, hi: usize) -> Result<(), EnvError> {
    if (lo..=hi).contains(&value) {
        Ok(())
    } else {
        Err(EnvError::Invalid(format!(
            "{id}: parameter `{name}` must be in {lo}..={hi}, got {value}"
        )))
    }
}

/// The keys the prompt-and-response tasks (CoT-ManyAnswers, CoT-Search) share: the token
/// layout and the key of the expert's hash or of the verifier. The defaults are each task's.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PromptParams {
    /// `horizon`: H, tokens per response (1..=32).
    pub horizon: usize,
    /// `vocab`: |Σ| (2..=16).
    pub vocab: usize,
    /// `prompt_len`: prompt digits (1..=32).
    pub prompt_len: usize,
    /// `prompt_vocab`: prompt alphabet (2..=16).
    pub prompt_vocab: usize,
    /// `key`: any u64, decimal or 0x hex.
    pub key: u64,
}

impl PromptParams {
    /// The keys, in their canonical order (first in an env name's parameters).
    pub const KEYS: [&'static str; 5] = ["horizon", "vocab", "prompt_len", "prompt_vocab", "key"];

    /// `defaults` overridden by the keys `r` holds.
    pub fn read(r: &mut Reader, defaults: &PromptParams) -> Result<Self, EnvError> {
        Ok(PromptParams {
            horizon: r.usize("horizon", defaults.horizon)?,
            vocab: r.usize("vocab", defaults.vocab)?,
            prompt_len: r.usize("prompt_len", defaults.prompt_len)?,
            prompt_vocab: r.usize("prompt_vocab", defaults.prompt_vocab)?,
            key: r.u64("key", defaults.key)?,
        })
    }

    pub fn validate(&self, id: &str) -> Result<(), EnvError> {
        check_range(id, "horizon", self.horizon, 1, MAX_HORIZON)?;
        check_range(id, "vocab", self.vocab, 2, MAX_VOCAB)?;
        check_range(id, "prompt_len", self.prompt_len, 1, MAX_PROMPT_LEN)?;
        check_range(id, "prompt_vocab", self.prompt_vocab, 2, MAX_PROMPT_VOCAB)
    }

    /// The values of [`Self::KEYS`], as [`Reader`] reads them back.
    pub fn values(&self) -> [String; 5] {
        [
            self.horizon.to_string(),
            self.vocab.to_string(),
            self.prompt_len.to_string(),
            self.prompt_vocab.to_string(),
            format!("{:#x}", self.key),
        ]
    }

    pub fn shape(&self) -> Shape {
        Shape {
            horizon: self.horizon,
            vocab: self.vocab,
            prompt_len: self.prompt_len,
            prompt_vocab: self.prompt_vocab,
        }
    }
}

/// The reward class R of the sequence-level baseline, which every task takes: its size and
/// the index of the true verifier in it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RewardClassParams {
    /// `reward_class`: |R| (1..=1024, or fewer where the task has fewer distinct members).
    pub reward_class: usize,
    /// `true_member`: the true verifier's index (< reward_class).
    pub true_member: usize,
}

impl RewardClassParams {
    /// The keys, in their canonical order (last in an env name's parameters).
    pub const KEYS: [&'static str; 2] = ["reward_class", "true_member"];

    /// The class size (default `size`) and the true member; the latter's default is
    /// `true_member` modulo the size read, so that setting `reward_class` alone stays valid.
    pub fn read(r: &mut Reader, size: usize, true_member: usize) -> Result<Self, EnvError> {
        let reward_class = r.usize("reward_class", size)?;
        let true_member = r.usize("true_member", true_member % reward_class.max(1))?;
        Ok(RewardClassParams {
            reward_class,
            true_member,
        })
    }

    /// `largest` caps the class below [`MAX_REWARD_CLASS`] for a task with fewer members.
    pub fn validate(&self, id: &str, largest: usize) -> Result<(), EnvError> {
        check_range(
            id,
            "reward_class",
            self.reward_class,
            1,
            largest.min(MAX_REWARD_CLASS),
        )?;
        check_range(id, "true_member", self.true_member, 0, self.reward_class - 1)
    }

    pub fn values(&self) -> [String; 2] {
        [self.reward_class.to_string(), self.true_member.to_string()]
    }

    /// `v = (i − true_member) mod |R|`: how far member `i` is from the true verifier (0 for
    /// the true one); each task maps `v` to its variant of the verifier.
    pub fn offset(&self, i: usize) -> usize {
        let n = self.reward_class;
        (i + n - self.true_member) % n
    }
}

/// `keys` paired with `values` (the canonical order of an env name's parameters).
pub fn pairs(keys: &[&str], values: impl IntoIterator<Item = String>) -> Vec<(String, String)> {
    let out: Vec<(String, String)> = keys.iter().map(|k| k.to_string()).zip(values).collect();
    debug_assert_eq!(out.len(), keys.len());
    out
}

/// Formats pairs back as `"k1=v1,k2=v2"` (what [`parse_params`] reads).
pub fn format_params(pairs: &[(String, String)]) -> String {
    pairs
        .iter()
        .map(|(k, v)| format!("{k}={v}"))
        .collect::<Vec<_>>()
        .join(",")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parse_and_read() {
        let p = parse_params(" horizon = 8, vocab=4 ,").unwrap();
        assert_eq!(
            p,
            vec![("horizon".into(), "8".into()), ("vocab".into(), "4".into())]
        );
        assert_eq!(format_params(&p), "horizon=8,vocab=4");
        assert!(parse_params("").unwrap().is_empty());
        assert!(parse_params("horizon")
            .unwrap_err()
            .to_string()
            .contains("horizon"));
        assert!(parse_params("=3").is_err());
        let mut r = Reader::new("T", &p).unwrap();
        assert_eq!(r.usize("horizon", 1).unwrap(), 8);
        assert_eq!(r.usize("prompt_len", 3).unwrap(), 3);
        let e = r.finish(&["horizon"]).unwrap_err().to_string();
        assert!(e.contains("unknown parameter `vocab`"), "{e}");
        let k = parse_params("key=0x1f,bad=x").unwrap();
        let mut r = Reader::new("T", &k).unwrap();
        assert_eq!(r.u64("key", 0).unwrap(), 31);
        assert!(r.usize("bad", 0).unwrap_err().to_string().contains("`bad`"));
        let d = parse_params("a=1,a=2").unwrap();
        assert!(Reader::new("T", &d)
            .err()
            .unwrap()
            .to_string()
            .contains("`a` is given twice"));
        assert!(check_range("T", "vocab", 1, 2, 16)
            .unwrap_err()
            .to_string()
            .contains("`vocab`"));
    }
}
