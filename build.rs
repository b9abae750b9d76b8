//! Hashes every source file under `src/` into `OUT_DIR/fingerprints.rs` (see
//! `src/fingerprint.rs`). Content only: paths relative to the crate root, no mtimes, so a
//! fresh clone gets the same fingerprints as the checkout it came from.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

fn collect(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    for entry in entries.flatten() {
        let path = entry.path();
        if path.is_dir() {
            collect(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

fn main() {
    let root = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").unwrap());
    let mut files = Vec::new();
    collect(&root.join("src"), &mut files);
    let mut rows: Vec<(String, String)> = files
        .iter()
        .map(|p| {
            let rel = p.strip_prefix(&root).unwrap().to_string_lossy().replace('\\', "/");
            let bytes = std::fs::read(p).unwrap();
            (rel, blake3::hash(&bytes).to_hex().to_string())
        })
        .collect();
    rows.sort();
    let mut code = String::from(
        "/// Every source file under `src/` with the blake3 of its content, in path order.\n\
         pub const SOURCE_FILES: &[(&str, &str)] = &[\n",
    );
    for (path, hash) in &rows {
        writeln!(code, "    ({path:?}, {hash:?}),").unwrap();
    }
    code.push_str("];\n");
    let out = PathBuf::from(std::env::var("OUT_DIR").unwrap()).join("fingerprints.rs");
    std::fs::write(out, code).unwrap();
    println!("cargo:rerun-if-changed=src");
    for (path, _) in &rows {
        println!("cargo:rerun-if-changed={path}");
    }
}
