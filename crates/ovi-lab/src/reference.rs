//! The paper's reference files — the authors' SB3 experts and their normalized-returns
//! table — in a directory the caller names (the CLI passes its documented default). No
//! path is written into the library, so what it reads does not depend on where it runs.

use std::path::{Path, PathBuf};

/// A directory laid out like the paper's reference material:
/// `experts/ppo_CartPole_v1.zip`, `experts/ppo_Acrobot_v1.zip`, `paper-normalized-returns.csv`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Reference {
    pub dir: PathBuf,
}

impl Reference {
    pub fn new(dir: impl Into<PathBuf>) -> Reference {
        Reference { dir: dir.into() }
    }

    /// The authors' SB3 expert for `env_id` (CartPole-v1, Acrobot-v1), if the file is there.
    pub fn sb3_expert(&self, env_id: &str) -> Option<PathBuf> {
        let file = match env_id {
            "CartPole-v1" => "ppo_CartPole_v1.zip",
            "Acrobot-v1" => "ppo_Acrobot_v1.zip",
            _ => return None,
        };
        Some(self.dir.join("experts").join(file)).filter(|p| p.exists())
    }

    /// The paper's table of normalized returns (`--compare` schema), if the file is there.
    pub fn normalized_returns(&self) -> Option<PathBuf> {
        Some(self.dir.join("paper-normalized-returns.csv")).filter(|p| p.exists())
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }
}
