//! Everything the CLI prints to stdout goes through here: a write to a closed pipe
//! (`ovi tabular instance --list | head -1`) ends the command quietly with status 0 instead
//! of the panic `println!` gives on `EPIPE`. Rust ignores SIGPIPE, so the write returns
//! `ErrorKind::BrokenPipe`; [`print`] turns it into [`StdoutClosed`], which `main` recognizes.

use std::io::Write;

/// stdout was closed by the reader; nothing more can be said, and nothing went wrong.
#[derive(Debug)]
pub struct StdoutClosed;

impl std::fmt::Display for StdoutClosed {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("stdout closed")
    }
}

impl std::error::Error for StdoutClosed {}

/// Writes `text` to stdout and flushes; a broken pipe becomes [`StdoutClosed`].
pub fn print(text: &str) -> anyhow::Result<()> {
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Err(StdoutClosed.into()),
        Err(e) => Err(anyhow::Error::new(e).context("writing to stdout")),
    }
}

/// [`print`] with a final newline.
pub fn println(line: &str) -> anyhow::Result<()> {
    let mut s = String::with_capacity(line.len() + 1);
    s.push_str(line);
    s.push('\n');
    print(&s)
}

/// The error as one line: its causes joined by ": ", leaving out a cause whose text the
/// message already carries (a library error that displays `"{path}: {source}"` and also
/// returns `source` as its cause would otherwise print it twice, "X: X"), and line breaks
/// folded (a TOML parser's multi-line excerpt becomes one line).
pub fn one_line(e: &anyhow::Error) -> String {
    let mut msg = String::new();
    for cause in e.chain() {
        let text = cause.to_string();
        let text = text.trim();
        if text.is_empty() || msg.contains(text) {
            continue;
        }
        if !msg.is_empty() {
            msg.push_str(": ");
        }
        msg.push_str(text);
    }
    // A source excerpt ("  |", "2 | a =", "  |    ^") keeps only its quoted source line
    // (it names the key); the position is in the line above it ("at line 2, column 3").
    let mut parts: Vec<String> = Vec::new();
    for l in msg.lines() {
        let rest = l.trim_start_matches(|c: char| c.is_ascii_digit() || c == ' ');
        if let Some(src) = rest.strip_prefix('|') {
            let numbered = l.trim_start().starts_with(|c: char| c.is_ascii_digit());
            if numbered && !src.trim().is_empty() {
                parts.push(format!("`{}`", src.trim()));
            }
            continue;
        }
        let l = l.trim().trim_end_matches(':');
        if !l.is_empty() {
            parts.push(l.to_string());
        }
    }
    // "expert a.bin: a.bin: bad header" (a message quoting its cause's path, which repeats
    // it): a part that the part before it ends with is dropped.
    let mut kept: Vec<&str> = Vec::new();
    for part in parts.iter().flat_map(|p| p.split(": ")) {
        if kept.last().is_some_and(|prev: &&str| prev.ends_with(part)) {
            continue;
        }
        kept.push(part);
    }
    kept.join(": ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug)]
    struct WithPath(std::io::Error);
    impl std::fmt::Display for WithPath {
        fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            write!(f, "a.json: {}", self.0)
        }
    }
    impl std::error::Error for WithPath {
        fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
            Some(&self.0)
        }
    }

    #[test]
    fn a_cause_already_in_the_message_is_printed_once() {
        let io = std::io::Error::new(std::io::ErrorKind::NotFound, "No such file");
        let e = anyhow::Error::new(WithPath(io)).context("loading the MDP");
        assert_eq!(one_line(&e), "loading the MDP: a.json: No such file");
    }

    #[test]
    fn a_path_quoted_twice_is_printed_once() {
        let e = anyhow::anyhow!("/t/a.bin: not a safetensors file").context("--expert /t/a.bin");
        assert_eq!(one_line(&e), "--expert /t/a.bin: not a safetensors file");
        let e = anyhow::anyhow!("expert /t/a.bin: /t/a.bin: header too large");
        assert_eq!(one_line(&e), "expert /t/a.bin: header too large");
    }

    #[test]
    fn line_breaks_are_folded() {
        let e = anyhow::anyhow!(
            "x.toml: TOML parse error at line 2, column 3\n  |\n2 | a =\n  |    ^\nexpected value"
        );
        assert_eq!(
            one_line(&e),
            "x.toml: TOML parse error at line 2, column 3: `a =`: expected value"
        );
    }
}
