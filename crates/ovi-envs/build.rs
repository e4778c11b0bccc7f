//! Compiles the vendored Box2D 2.3.1 (see box2d/README.md) and its small C interface
//! with the system C++ compiler. No CMake needed.

use std::path::{Path, PathBuf};

fn cpp_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let mut entries: Vec<_> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("reading {}: {e}", dir.display()))
        .map(|e| e.expect("directory entry").path())
        .collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            cpp_files(&p, out);
        } else if p.extension().is_some_and(|e| e == "cpp") {
            out.push(p);
        }
    }
}

fn main() {
    let root = Path::new("box2d");
    let mut files = Vec::new();
    cpp_files(&root.join("Box2D"), &mut files);
    files.push(root.join("ovi_box2d.cpp"));
    cc::Build::new()
        .cpp(true)
        .include(root)
        .files(&files)
        .define("NDEBUG", None)
        // Bit-exact parity with pybox2d needs plain IEEE single precision: never fuse
        // a*b+c into an FMA, whatever CPU features the target enables.
        .flag_if_supported("-ffp-contract=off")
        .flag_if_supported("-fno-fast-math")
        .warnings(false)
        .compile("ovi_box2d");
    println!("cargo:rerun-if-changed=box2d");
}
