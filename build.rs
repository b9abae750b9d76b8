//! Writes `OUT_DIR/fingerprints.rs` (see `src/fingerprint.rs`):
//! - `SOURCE_FILES`: every file under `src/` (Rust sources and the other inputs that shape
//!   outputs, such as the report fonts) with the blake3 of its content;
//! - `CRATE_VERSIONS`: every package of `Cargo.lock` with its resolved version(s).
//!
//! Content only: paths relative to the crate root, no mtimes, so a fresh clone gets the same
//! fingerprints as the checkout it came from.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

fn collect(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    for entry in entries.flatten() {
        let path = entry.path();
        if path.is_dir() {
            collect(&path, out);
        } else {
            out.push(path);
        }
    }
}

/// `name → versions` of every `[[package]]` of a Cargo.lock (several versions of one crate
/// are joined with `+`, in the lock file's order).
fn lock_versions(text: &str) -> BTreeMap<String, String> {
    let mut out: BTreeMap<String, String> = BTreeMap::new();
    let mut name: Option<String> = None;
    for line in text.lines() {
        let line = line.trim();
        if line == "[[package]]" {
            name = None;
        } else if let Some(v) = line.strip_prefix("name = ") {
            name = Some(v.trim_matches('"').to_string());
        } else if let (Some(v), Some(n)) = (line.strip_prefix("version = "), name.take()) {
            let v = v.trim_matches('"');
            out.entry(n).and_modify(|s| {
                s.push('+');
                s.push_str(v)
            }).or_insert_with(|| v.to_string());
        }
    }
    out
}

/// The documented fields of `pub struct NAME` in `source`: (serde name, doc text), in
/// declaration order. The doc comment of a config field is its documentation everywhere:
/// `arlpipe list` prints these.
fn field_docs(source: &str, name: &str) -> Vec<(String, String)> {
    let mut out = Vec::new();
    let Some(start) = source.find(&format!("pub struct {name} {{")) else { return out };
    let (mut doc, mut rename): (Vec<String>, Option<String>) = (Vec::new(), None);
    for line in source[start..].lines().skip(1) {
        let t = line.trim();
        if t == "}" {
            break;
        }
        if let Some(d) = t.strip_prefix("///") {
            doc.push(d.trim().to_string());
        } else if let Some(r) = t.strip_prefix("#[serde(rename = \"") {
            rename = r.split('"').next().map(str::to_string);
        } else if let Some(f) = t.strip_prefix("pub ") {
            let field = f.split(':').next().unwrap_or("").trim().to_string();
            out.push((rename.take().unwrap_or(field), doc.join(" ")));
            doc.clear();
        }
    }
    out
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
        "/// Every file under `src/` with the blake3 of its content, in path order.\n\
         pub const SOURCE_FILES: &[(&str, &str)] = &[\n",
    );
    for (path, hash) in &rows {
        writeln!(code, "    ({path:?}, {hash:?}),").unwrap();
    }
    code.push_str("];\n");
    let lock = std::fs::read_to_string(root.join("Cargo.lock")).unwrap_or_default();
    code.push_str("/// Every package of `Cargo.lock` with its resolved version(s), in name order.\n");
    code.push_str("pub const CRATE_VERSIONS: &[(&str, &str)] = &[\n");
    for (name, version) in lock_versions(&lock) {
        writeln!(code, "    ({name:?}, {version:?}),").unwrap();
    }
    code.push_str("];\n");
    let mut docs = String::from("/// The documented parameters of each config: (config, parameter, doc comment).\n");
    docs.push_str("pub const PARAM_DOCS: &[(&str, &str, &str)] = &[\n");
    for (file, name) in [("src/learn/dqn.rs", "DqnConfig"), ("src/learn/arl.rs", "ArlConfig"), ("src/bench/config.rs", "BenchConfig")] {
        let source = std::fs::read_to_string(root.join(file)).unwrap_or_default();
        for (field, doc) in field_docs(&source, name) {
            writeln!(docs, "    ({name:?}, {field:?}, {doc:?}),").unwrap();
        }
    }
    docs.push_str("];\n");
    std::fs::write(PathBuf::from(std::env::var("OUT_DIR").unwrap()).join("param_docs.rs"), docs).unwrap();
    let out = PathBuf::from(std::env::var("OUT_DIR").unwrap()).join("fingerprints.rs");
    std::fs::write(out, code).unwrap();
    println!("cargo:rerun-if-changed=src");
    println!("cargo:rerun-if-changed=Cargo.lock");
    for (path, _) in &rows {
        println!("cargo:rerun-if-changed={path}");
    }
}
