//! Writes `OUT_DIR/fingerprints.rs` (see `src/fingerprint.rs`):
//! - `SOURCE_FILES`: every file under `src/` (Rust sources and the other inputs that shape
//!   outputs, such as the report fonts) with the blake3 of its content;
//! - `CRATE_VERSIONS`: every package of `Cargo.lock` with its resolved version(s);
//! - `LOCK_PACKAGES`: every package of `Cargo.lock` (name, version) with the packages it
//!   depends on, and `DIRECT_DEPENDENCIES`, arlpipe's own, so a stage key can name every
//!   crate its code links, not only the ones it names.
//! - the environment variable `ARLPIPE_COMMIT` (the commit, for `--version`; no key holds it).
//!
//! Content only: paths relative to the crate root, no mtimes, so a fresh clone gets the same
//! fingerprints as the checkout it came from.
//!
//! The versions are the lock's, which are the compiled ones whenever cargo builds with this
//! lock (it rewrites the lock first when `Cargo.toml` asks for more, and this script re-runs
//! on a changed lock). `cargo install` without `--locked` re-resolves instead, compiles
//! newer versions and leaves the lock alone, and no build script can see which versions it
//! chose (no environment variable carries them). So this script refuses to build without a
//! `Cargo.lock`, and under a `cargo install` that is not `--locked` or `--frozen` (read from
//! the command line of the cargo process that runs it, on Linux): see `src/pipeline/key.rs`.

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

/// One `[[package]]` of a Cargo.lock.
#[derive(Default)]
struct LockPackage {
    name: String,
    version: String,
    /// The packages it depends on: `"name"`, or `"name version"` where the lock holds
    /// several versions of that name.
    dependencies: Vec<String>,
}

/// Every `[[package]]` of a Cargo.lock, in the file's order.
fn lock_packages(text: &str) -> Vec<LockPackage> {
    let mut out: Vec<LockPackage> = Vec::new();
    let mut in_deps = false;
    for line in text.lines() {
        let line = line.trim();
        if line == "[[package]]" {
            out.push(LockPackage::default());
            in_deps = false;
            continue;
        }
        let Some(p) = out.last_mut() else { continue };
        if in_deps {
            if line.starts_with(']') {
                in_deps = false;
            } else {
                // `"name"`, `"name version"` or `"name version (source)"`
                let dep: Vec<&str> = line.trim_end_matches(',').trim_matches('"').split(' ').take(2).collect();
                if !dep[0].is_empty() {
                    p.dependencies.push(dep.join(" "));
                }
            }
        } else if let Some(v) = line.strip_prefix("name = ") {
            p.name = v.trim_matches('"').to_string();
        } else if let Some(v) = line.strip_prefix("version = ") {
            p.version = v.trim_matches('"').to_string();
        } else if line.starts_with("dependencies = [") {
            in_deps = !line.ends_with(']');
        }
    }
    out.retain(|p| !p.name.is_empty());
    out
}

/// `name → versions` of every package (several versions of one crate joined with `+`, in the
/// lock file's order).
fn lock_versions(packages: &[LockPackage]) -> BTreeMap<String, String> {
    let mut out: BTreeMap<String, String> = BTreeMap::new();
    for p in packages {
        out.entry(p.name.clone())
            .and_modify(|s| {
                s.push('+');
                s.push_str(&p.version)
            })
            .or_insert_with(|| p.version.clone());
    }
    out
}

/// The index in `packages` of a dependency entry (`"name"` or `"name version"`).
fn resolve_dependency(packages: &[LockPackage], dep: &str) -> Option<usize> {
    let (name, version) = dep.split_once(' ').map_or((dep, None), |(n, v)| (n, Some(v)));
    packages.iter().position(|p| p.name == name && version.is_none_or(|v| p.version == v))
}

/// Refuses the build when the cargo process that runs this script is a `cargo install`
/// without `--locked` or `--frozen`: it compiles the versions it resolves afresh, while the
/// stage keys would name the lock's. Where the parent's command line cannot be read (not
/// Linux), nothing is checked.
fn refuse_unlocked_install() {
    let Some(args) = parent_args() else { return };
    let mut words = args.iter().skip(1).filter(|a| !a.starts_with('+'));
    let verb = words.find(|a| !a.starts_with('-'));
    let locked = args.iter().any(|a| a == "--locked" || a == "--frozen");
    if verb.map(String::as_str) == Some("install") && !locked {
        eprintln!(
            "error: arlpipe must be installed with `cargo install --locked --path .`\n\n\
             Without --locked, cargo install resolves the dependencies again and may compile other \
             versions than Cargo.lock names (seen: wide 1.7.1 → 1.8.0), while arlpipe's stage keys \
             name the versions of Cargo.lock: cached results would be taken for the output of code \
             that did not compute them. --locked builds exactly the versions the keys name."
        );
        std::process::exit(1);
    }
}

/// The command line of the parent process (the cargo that runs this build script).
fn parent_args() -> Option<Vec<String>> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let ppid = status.lines().find_map(|l| l.strip_prefix("PPid:"))?.trim().to_string();
    let cmdline = std::fs::read(format!("/proc/{ppid}/cmdline")).ok()?;
    Some(cmdline.split(|b| *b == 0).filter(|a| !a.is_empty()).map(|a| String::from_utf8_lossy(a).into_owned()).collect())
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

/// The commit the binary is built from, for `--version`: `git rev-parse --short HEAD`, with
/// `-dirty` where tracked files differ from it, or `unknown` outside a git checkout (a
/// source tarball). Prints the `rerun-if-changed` lines that keep it current: HEAD, the ref
/// it names, the packed refs and the index (which changes on `git add` and every commit).
/// The commit is no input of any stage key: keys hash the sources themselves.
fn commit(root: &Path) -> String {
    let git = |args: &[&str]| {
        std::process::Command::new("git")
            .args(args)
            .current_dir(root)
            .output()
            .ok()
            .filter(|o| o.status.success())
            .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
    };
    let Some(hash) = git(&["rev-parse", "--short", "HEAD"]) else { return "unknown".into() };
    // A worktree's HEAD and index are in its own git dir; branches and packed refs in the
    // common one.
    let abs = |p: String| if Path::new(&p).is_absolute() { PathBuf::from(p) } else { root.join(p) };
    let (dir, common) = (git(&["rev-parse", "--git-dir"]).map(abs), git(&["rev-parse", "--git-common-dir"]).map(abs));
    let mut watched: Vec<PathBuf> = Vec::new();
    if let Some(dir) = &dir {
        watched.extend([dir.join("HEAD"), dir.join("index")]);
    }
    if let Some(common) = &common {
        watched.push(common.join("packed-refs"));
        if let Some(head) = git(&["symbolic-ref", "-q", "HEAD"]) {
            watched.push(common.join(head));
        }
    }
    // (`--no-optional-locks` below: a plain `git status` may rewrite the index, which would
    // re-run this script on the next build.) A path that does not exist would make cargo re-run this script on every build.
    for p in watched.iter().filter(|p| p.exists()) {
        println!("cargo:rerun-if-changed={}", p.display());
    }
    let dirty = git(&["--no-optional-locks", "status", "--porcelain", "--untracked-files=no"]).is_some_and(|s| !s.is_empty());
    if dirty { format!("{hash}-dirty") } else { hash }
}

fn main() {
    refuse_unlocked_install();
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
    let lock = match std::fs::read_to_string(root.join("Cargo.lock")) {
        Ok(text) => text,
        Err(e) => {
            eprintln!(
                "error: cannot read {}: {e}\n\nStage keys name the dependency versions of Cargo.lock; \
                 without it they cannot say which code computed a result. Build from a checkout \
                 that has it (`cargo install --locked --path .`).",
                root.join("Cargo.lock").display()
            );
            std::process::exit(1);
        }
    };
    let packages = lock_packages(&lock);
    code.push_str("/// Every package of `Cargo.lock` with its resolved version(s), in name order.\n");
    code.push_str("pub const CRATE_VERSIONS: &[(&str, &str)] = &[\n");
    for (name, version) in lock_versions(&packages) {
        writeln!(code, "    ({name:?}, {version:?}),").unwrap();
    }
    code.push_str("];\n");
    code.push_str("/// Every package of `Cargo.lock`: name, version, the indices here of the packages it depends on; in the lock's order (by name, then version).\n");
    code.push_str("pub const LOCK_PACKAGES: &[(&str, &str, &[usize])] = &[\n");
    let index = |dep: &str| resolve_dependency(&packages, dep).unwrap_or_else(|| panic!("Cargo.lock names dependency `{dep}`, which it does not list"));
    for p in &packages {
        let deps: Vec<usize> = p.dependencies.iter().map(|d| index(d)).collect();
        writeln!(code, "    ({:?}, {:?}, &{deps:?}),", p.name, p.version).unwrap();
    }
    code.push_str("];\n");
    let own = std::env::var("CARGO_PKG_NAME").unwrap();
    let direct: Vec<usize> =
        packages.iter().filter(|p| p.name == own).flat_map(|p| p.dependencies.iter().map(|d| index(d))).collect();
    code.push_str("/// The packages (indices into `LOCK_PACKAGES`) arlpipe itself depends on.\n");
    writeln!(code, "pub const DIRECT_DEPENDENCIES: &[usize] = &{direct:?};").unwrap();
    let mut docs = String::from("/// The documented parameters of each config: (config, parameter, doc comment).\n");
    docs.push_str("pub const PARAM_DOCS: &[(&str, &str, &str)] = &[\n");
    for (file, name) in [("src/learn/dqn.rs", "DqnConfig"), ("src/learn/arl/config.rs", "ArlConfig"), ("src/bench/config.rs", "BenchConfig"), ("src/learn/python/config.rs", "PythonConfig")] {
        let source = std::fs::read_to_string(root.join(file)).unwrap_or_default();
        for (field, doc) in field_docs(&source, name) {
            writeln!(docs, "    ({name:?}, {field:?}, {doc:?}),").unwrap();
        }
    }
    docs.push_str("];\n");
    std::fs::write(PathBuf::from(std::env::var("OUT_DIR").unwrap()).join("param_docs.rs"), docs).unwrap();
    let out = PathBuf::from(std::env::var("OUT_DIR").unwrap()).join("fingerprints.rs");
    std::fs::write(out, code).unwrap();
    println!("cargo:rustc-env=ARLPIPE_COMMIT={}", commit(&root));
    println!("cargo:rerun-if-changed=src");
    println!("cargo:rerun-if-changed=Cargo.lock");
    for (path, _) in &rows {
        println!("cargo:rerun-if-changed={path}");
    }
}
