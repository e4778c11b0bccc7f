//! Where the paper authors' SB3 experts live for tests: `shared/reference/experts/` beside
//! the workspace (never copied into the repo). Shared by the tests of ovi-sb3, ovi-rl and
//! ovi-il through `#[path]`, so the lookup and the skip note are written once.

use std::path::PathBuf;

/// `shared/reference/experts/<file>` if it exists; otherwise prints a note (the test then
/// skips its checks) and returns None.
pub fn reference_expert(file: &str) -> Option<PathBuf> {
    // Every crate sits at <workspace>/crates/<name>, so the path is the same for all.
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/reference/experts")
        .join(file);
    if p.exists() {
        Some(p)
    } else {
        eprintln!("note: {} absent; skipping", p.display());
        None
    }
}
