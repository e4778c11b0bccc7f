//! The four learners by name. One case rule everywhere: names are matched without regard to
//! case (`ovi`, `OVI`, `DAgger`), and written in lower case in records and specs.

use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::fmt;
use std::str::FromStr;

/// The learning algorithms of the paper's Gym experiments.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Algo {
    /// Stationary neural OVI (`alg:approximateOVI`), interactive.
    Ovi,
    /// SPOIL, offline (the offline instance of the same Q/policy steps).
    Spoil,
    /// Behavioural cloning, offline.
    Bc,
    /// DAgger with a decaying expert mixture, interactive.
    Dagger,
}

impl Algo {
    pub const ALL: [Algo; 4] = [Algo::Ovi, Algo::Spoil, Algo::Bc, Algo::Dagger];

    /// The name in records, specs and flags.
    pub fn name(self) -> &'static str {
        match self {
            Algo::Ovi => "ovi",
            Algo::Spoil => "spoil",
            Algo::Bc => "bc",
            Algo::Dagger => "dagger",
        }
    }

    /// The label the paper and `paper-normalized-returns.csv` use.
    pub fn paper_name(self) -> &'static str {
        match self {
            Algo::Ovi => "OVI",
            Algo::Spoil => "SPOIL",
            Algo::Bc => "BC",
            Algo::Dagger => "DAgger",
        }
    }

    /// `name` without regard to case; `None` if it is none of the four.
    pub fn parse(name: &str) -> Option<Algo> {
        Algo::ALL
            .into_iter()
            .find(|a| a.name().eq_ignore_ascii_case(name))
    }

    /// Interactive algorithms query the expert along learner roll-outs.
    pub fn interactive(self) -> bool {
        matches!(self, Algo::Ovi | Algo::Dagger)
    }
}

/// The error of [`Algo::from_str`]: the name given and the choices.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("unknown algorithm {0:?} (choose ovi, spoil, bc or dagger)")]
pub struct UnknownAlgo(pub String);

impl FromStr for Algo {
    type Err = UnknownAlgo;
    fn from_str(s: &str) -> Result<Algo, UnknownAlgo> {
        Algo::parse(s).ok_or_else(|| UnknownAlgo(s.to_string()))
    }
}

impl fmt::Display for Algo {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl Serialize for Algo {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

impl<'de> Deserialize<'de> for Algo {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Algo, D::Error> {
        let s = String::deserialize(d)?;
        s.parse().map_err(serde::de::Error::custom)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_parse_without_regard_to_case_and_print_in_lower_case() {
        for a in Algo::ALL {
            assert_eq!(a.name().parse::<Algo>(), Ok(a));
            assert_eq!(a.paper_name().parse::<Algo>(), Ok(a));
            assert_eq!(a.name().to_uppercase().parse::<Algo>(), Ok(a));
            assert_eq!(serde_json::to_string(&a).unwrap(), format!("\"{}\"", a.name()));
            let back: Algo = serde_json::from_str(&format!("\"{}\"", a.paper_name())).unwrap();
            assert_eq!(back, a);
        }
        let e = "q-ovi".parse::<Algo>().unwrap_err().to_string();
        assert!(
            e.contains("\"q-ovi\"") && e.contains("ovi, spoil, bc or dagger"),
            "{e}"
        );
    }
}
