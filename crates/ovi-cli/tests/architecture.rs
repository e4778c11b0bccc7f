//! ARCHITECTURE.md stays true: it names every crate under crates/ and no crate that is not there.

#[test]
fn architecture_names_exactly_the_crates() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let doc = std::fs::read_to_string(root.join("ARCHITECTURE.md")).unwrap();
    let mut crates: Vec<String> = std::fs::read_dir(root.join("crates"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    crates.sort();
    for c in &crates {
        assert!(
            doc.contains(&format!("{c}/")),
            "ARCHITECTURE.md does not list crates/{c}/"
        );
    }
    for word in doc.split(|ch: char| !(ch.is_alphanumeric() || ch == '-')) {
        if word.starts_with("ovi-") && word.len() > 4 && !word.ends_with("-v1") {
            assert!(
                crates.iter().any(|c| c == word),
                "ARCHITECTURE.md names {word}, which is not a crate"
            );
        }
    }
}
