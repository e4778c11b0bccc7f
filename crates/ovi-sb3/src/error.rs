//! The one error type of this crate. Every variant names the file, archive entry,
//! field or tensor it is about, so a user can see what in their zip is wrong.

use thiserror::Error;

/// Why an SB3 zip could not be read.
#[derive(Debug, Error)]
pub enum Sb3Error {
    /// The file could not be read from disk.
    #[error("cannot read {path}: {source}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
    /// The outer SB3 zip or the inner `policy.pth` zip is not a readable zip archive.
    #[error("{archive}: not a readable zip archive: {source}")]
    Zip {
        archive: String,
        #[source]
        source: zip::result::ZipError,
    },
    /// A required entry is absent from an archive.
    #[error("{archive}: missing entry `{entry}`")]
    MissingEntry { archive: String, entry: String },
    /// The `data` entry is not valid JSON.
    #[error("`data` is not valid JSON: {0}")]
    Json(#[from] serde_json::Error),
    /// A field of the `data` JSON is missing or has an unexpected form.
    #[error("`data` field `{field}`: {msg}")]
    Field { field: String, msg: String },
    /// The pickle stream (`data.pkl` or a `:serialized:` value) is malformed or uses
    /// something outside the subset `torch.save` emits.
    #[error("{entry}: pickle error at byte {offset}: {msg}")]
    Pickle {
        entry: String,
        offset: usize,
        msg: String,
    },
    /// A tensor could not be materialised (dtype, bounds, strides).
    #[error("{archive}: tensor `{name}`: {msg}")]
    Tensor {
        archive: String,
        name: String,
        msg: String,
    },
    /// The state dict does not have a layout this crate knows (missing or extra
    /// parameters, inconsistent shapes).
    #[error("unknown tensor layout: {0}")]
    Layout(String),
    /// A valid SB3 model of a kind this crate does not import (e.g. SAC, CnnPolicy, Box actions).
    #[error("unsupported model: {0}")]
    Unsupported(String),
}

pub type Result<T> = std::result::Result<T, Sb3Error>;
