use std::path::PathBuf;

/// Every fallible operation of `ovi-nn` returns this error; messages name the argument,
/// tensor or file at fault.
#[derive(Debug, thiserror::Error)]
pub enum NnError {
    /// An architecture that cannot be built (fewer than two sizes, a zero width, ...).
    #[error("invalid architecture {sizes:?}: {msg}")]
    Architecture { sizes: Vec<usize>, msg: String },
    /// A buffer whose length does not match the shapes it was passed with.
    #[error("{what}: expected length {expected}, got {got}")]
    Length {
        what: &'static str,
        expected: usize,
        got: usize,
    },
    /// An integer label (action, class) outside `0..len`.
    #[error("{what}[{row}] = {index} is out of range 0..{len}")]
    Index {
        what: &'static str,
        row: usize,
        index: usize,
        len: usize,
    },
    /// A numeric argument outside its domain (negative learning rate, beta ≥ 1, ...).
    #[error("invalid {what}: {msg}")]
    Value { what: &'static str, msg: String },
    /// The workspace was built for a different architecture, or backward had no forward.
    #[error("workspace: {0}")]
    Workspace(String),
    /// Reading or writing a weight file failed at the OS level.
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    /// A weight file is not a valid safetensors file or lacks ovi's metadata.
    #[error("{}: {msg}", path.display())]
    Format { path: PathBuf, msg: String },
    /// A tensor in a weight file is missing, misnamed, of the wrong dtype or shape.
    #[error("{}: tensor `{name}`: {msg}", path.display())]
    Tensor {
        path: PathBuf,
        name: String,
        msg: String,
    },
}

pub type Result<T, E = NnError> = std::result::Result<T, E>;

pub(crate) fn check_len(what: &'static str, got: usize, expected: usize) -> Result<()> {
    if got == expected {
        Ok(())
    } else {
        Err(NnError::Length {
            what,
            expected,
            got,
        })
    }
}
