//! The floors of `docs/architecture.md`, enforced on the code as it is.
//!
//! Every file under `src/` stands on the floor of its top-level module ([`FLOORS`]). A file
//! may import files on its own floor or below, never above, and no files import each other in
//! a loop (a circle), whatever their floors. Test code (`#[cfg(test)]` items) is left out: a
//! module's own tests may reach anything.
//!
//! An import is read from the text as `rustc` would resolve it, well enough for this check:
//! every `use` tree and every path written in code that starts with `crate::`, `super::`,
//! `self::`, `arlpipe::` or a child module, walked module by module to the file that
//! *defines* the last name (following `pub use` re-exports), so `use crate::learn::Agent`
//! is an arrow to the file that defines `Agent`, not to `learn/mod.rs` that re-exports it.
//! Comments and string literals are stripped first.
//!
//! The test has no dependency on the crate: `rustc --edition 2024 --test
//! tests/architecture.rs` builds it alone.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The floors, bottom up: each top-level module of the library (and the binary's `cli`) with
/// its floor. `docs/architecture.md` draws the same table; a test holds them equal.
const FLOORS: &[(&str, u32)] = &[
    ("rng", 1),
    ("fingerprint", 1),
    ("compute", 1),
    ("host", 1),
    ("pybridge", 1),
    ("sim", 2),
    ("bench", 3),
    ("learn", 3),
    ("protocol", 4),
    ("report", 5),
    ("pipeline", 6),
    ("gym", 7),
    ("docs", 7),
    ("cli", 7),
];

/// Which crate a file belongs to: the library (`src/lib.rs` and its modules) or the binary
/// (`src/main.rs` and `src/cli/`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Crate {
    Lib,
    Bin,
}

/// One source file: where it is, which module it is, and its code without comments, string
/// literals and test items.
struct Source {
    path: String,
    krate: Crate,
    module: Vec<String>,
    code: String,
}

fn repo_root() -> PathBuf {
    // Under cargo the manifest dir; run standalone, the working directory (the repo root).
    std::env::var_os("CARGO_MANIFEST_DIR").map(PathBuf::from).unwrap_or_else(|| PathBuf::from("."))
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let mut entries: Vec<_> = std::fs::read_dir(dir).unwrap().flatten().map(|e| e.path()).collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|e| e == "rs") {
            out.push(p);
        }
    }
}

/// `src/learn/arl.rs` → (Lib, [learn, arl]); `src/learn/mod.rs` → (Lib, [learn]);
/// `src/cli/list.rs` → (Bin, [cli, list]); `src/lib.rs` → (Lib, []).
fn module_of(rel: &str) -> (Crate, Vec<String>) {
    let inner = rel.strip_prefix("src/").unwrap().strip_suffix(".rs").unwrap();
    let mut parts: Vec<String> = inner.split('/').map(str::to_string).collect();
    if parts.last().is_some_and(|p| p == "mod") {
        parts.pop();
    }
    match parts.as_slice() {
        [only] if only == "lib" => (Crate::Lib, vec![]),
        [only] if only == "main" => (Crate::Bin, vec![]),
        [first, ..] if first == "cli" => (Crate::Bin, parts),
        _ => (Crate::Lib, parts),
    }
}

/// The code of a Rust file with comments and the contents of string and char literals
/// removed (a string becomes `""`), so braces and paths can be read from what is left.
fn strip_comments_and_strings(text: &str) -> String {
    let c: Vec<char> = text.chars().collect();
    let mut out = String::with_capacity(text.len());
    let mut i = 0;
    while i < c.len() {
        if c[i] == '/' && c.get(i + 1) == Some(&'/') {
            while i < c.len() && c[i] != '\n' {
                i += 1;
            }
        } else if c[i] == '/' && c.get(i + 1) == Some(&'*') {
            let mut depth = 0;
            while i < c.len() {
                if c[i] == '/' && c.get(i + 1) == Some(&'*') {
                    depth += 1;
                    i += 2;
                } else if c[i] == '*' && c.get(i + 1) == Some(&'/') {
                    depth -= 1;
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    i += 1;
                }
            }
            out.push(' ');
        } else if c[i] == 'r' && (c.get(i + 1) == Some(&'"') || c.get(i + 1) == Some(&'#')) && !ident_char(c.get(i.wrapping_sub(1)).copied()) {
            // r"…" or r#"…"#
            let mut j = i + 1;
            let mut hashes = 0;
            while c.get(j) == Some(&'#') {
                hashes += 1;
                j += 1;
            }
            if c.get(j) != Some(&'"') {
                out.push(c[i]);
                i += 1;
                continue;
            }
            j += 1;
            'raw: while j < c.len() {
                if c[j] == '"' && (0..hashes).all(|h| c.get(j + 1 + h) == Some(&'#')) {
                    j += 1 + hashes;
                    break 'raw;
                }
                j += 1;
            }
            out.push_str("\"\"");
            i = j;
        } else if c[i] == '"' {
            i += 1;
            while i < c.len() && c[i] != '"' {
                i += if c[i] == '\\' { 2 } else { 1 };
            }
            i += 1;
            out.push_str("\"\"");
        } else if c[i] == '\'' {
            // A char literal ('x', '\n', '\u{1F600}') or a lifetime ('a).
            if c.get(i + 1) == Some(&'\\') {
                i += 2;
                while i < c.len() && c[i] != '\'' {
                    i += 1;
                }
                i += 1;
                out.push_str("' '");
            } else if c.get(i + 2) == Some(&'\'') {
                i += 3;
                out.push_str("' '");
            } else {
                out.push('\'');
                i += 1;
            }
        } else {
            out.push(c[i]);
            i += 1;
        }
    }
    out
}

fn ident_char(c: Option<char>) -> bool {
    c.is_some_and(|c| c.is_alphanumeric() || c == '_')
}

/// The index just past the item that starts at `from`: past the `}` that closes its first
/// `{`, or, where `at_semicolon`, past a `;` that comes at depth 0 first.
fn item_end(b: &[u8], from: usize, at_semicolon: bool) -> usize {
    let mut depth = 0usize;
    for (j, &c) in b.iter().enumerate().skip(from) {
        match c {
            b'{' => depth += 1,
            b'}' => {
                depth = depth.saturating_sub(1);
                if depth == 0 {
                    return j + 1;
                }
            }
            b';' if depth == 0 && at_semicolon => return j + 1,
            _ => {}
        }
    }
    b.len()
}

/// `code` without its `#[cfg(test)]` items (a test module, a test-only function or import).
fn without_test_items(code: &str) -> String {
    let b = code.as_bytes();
    let mut out = String::new();
    let mut i = 0;
    while let Some(at) = code[i..].find("#[cfg(test)]") {
        let start = i + at;
        out.push_str(&code[i..start]);
        // The item ends at its first `;` at depth 0, or at the `}` that closes its first `{`.
        i = item_end(b, start + "#[cfg(test)]".len(), true);
    }
    out.push_str(&code[i..]);
    out
}

/// The code of a file split by its inline modules (`mod avx512 { … }`): the path of each
/// (relative to the file's module; empty for the file's own code) with its code, an inner
/// module's body blanked out of the code around it, so `super::` reads as `rustc` reads it.
fn inline_modules(code: &str) -> Vec<(Vec<String>, String)> {
    let b = code.as_bytes();
    let mut out = Vec::new();
    let mut outer = String::with_capacity(code.len());
    let mut i = 0;
    let mut copied = 0;
    while i < b.len() {
        let word_start = i == 0 || !ident_char(code[..i].chars().last());
        if word_start && code[i..].starts_with("mod ") {
            let rest = &code[i + 4..];
            let name: String = rest.trim_start().chars().take_while(|ch| ident_char(Some(*ch))).collect();
            let after = rest.trim_start()[name.len()..].trim_start();
            if !name.is_empty() && after.starts_with('{') {
                let open = code.len() - after.len();
                let j = item_end(b, open, false).saturating_sub(1);
                for (path, text) in inline_modules(&code[open + 1..j.min(b.len())]) {
                    let mut p = vec![name.clone()];
                    p.extend(path);
                    out.push((p, text));
                }
                outer.push_str(&code[copied..open + 1]);
                copied = j.min(b.len());
                i = copied;
                continue;
            }
        }
        i += 1;
    }
    outer.push_str(&code[copied..]);
    out.insert(0, (Vec::new(), outer));
    out
}

fn read_sources(root: &Path) -> Vec<Source> {
    let mut files = Vec::new();
    rust_files(&root.join("src"), &mut files);
    files
        .iter()
        .map(|p| {
            let rel = p.strip_prefix(root).unwrap().to_string_lossy().replace('\\', "/");
            let (krate, module) = module_of(&rel);
            let text = std::fs::read_to_string(p).unwrap();
            Source { path: rel, krate, module, code: without_test_items(&strip_comments_and_strings(&text)) }
        })
        .collect()
}

/// One `use` tree, expanded: `a::{b, c::{d, e as f}}` → [a::b, a::c::d, a::c::e].
fn expand_use_tree(tree: &str) -> Vec<Vec<String>> {
    fn split_top(s: &str) -> Vec<&str> {
        let (mut parts, mut depth, mut start) = (Vec::new(), 0, 0);
        for (i, ch) in s.char_indices() {
            match ch {
                '{' => depth += 1,
                '}' => depth -= 1,
                ',' if depth == 0 => {
                    parts.push(&s[start..i]);
                    start = i + 1;
                }
                _ => {}
            }
        }
        parts.push(&s[start..]);
        parts
    }
    fn walk(prefix: &[String], tree: &str, out: &mut Vec<Vec<String>>) {
        let tree = tree.trim();
        if tree.is_empty() {
            return;
        }
        if let Some(brace) = tree.find('{') {
            let head = tree[..brace].trim().trim_end_matches("::");
            let inner = &tree[brace + 1..tree.rfind('}').unwrap_or(tree.len())];
            let mut p = prefix.to_vec();
            p.extend(head.split("::").map(|s| s.trim().to_string()).filter(|s| !s.is_empty()));
            for part in split_top(inner) {
                walk(&p, part, out);
            }
            return;
        }
        let tree = tree.split(" as ").next().unwrap().trim();
        let mut p = prefix.to_vec();
        for seg in tree.split("::").map(str::trim) {
            if seg == "self" && !p.is_empty() {
                continue;
            }
            p.push(seg.to_string());
        }
        out.push(p);
    }
    let mut out = Vec::new();
    walk(&[], tree, &mut out);
    out
}

/// Every `use` statement of `code` (its tree, and whether it is a re-export: `pub use`).
fn use_statements(code: &str) -> Vec<(String, bool)> {
    let mut out = Vec::new();
    let mut i = 0;
    while let Some(at) = code[i..].find("use ") {
        let start = i + at;
        i = start + 4;
        if start > 0 && ident_char(code[..start].chars().last()) {
            continue;
        }
        // A statement starts after `;`, `{`, `}`, an attribute's `]` or a visibility
        // (`pub`, `pub(crate)`, `pub(super)`).
        let before = code[..start].trim_end();
        let restricted = before.ends_with(')') && before.rfind("pub(").is_some_and(|p| !before[p..].trim_end_matches(')').contains(')'));
        let is_pub = before.ends_with("pub") && !ident_char(before[..before.len() - 3].chars().last()) || restricted;
        if !(is_pub || matches!(before.chars().last(), None | Some(';' | '{' | '}' | ']'))) {
            continue;
        }
        let Some(end) = code[i..].find(';') else { break };
        let tree = &code[i..i + end];
        if !tree.contains('(') && !tree.contains('=') {
            out.push((tree.split_whitespace().collect::<Vec<_>>().join(" "), is_pub));
        }
        i += end;
    }
    out
}

/// Paths written in code (not in `use` statements) that start with `crate::`, `super::`,
/// `self::` or `arlpipe::`.
fn code_paths(code: &str, roots: &[&str]) -> Vec<Vec<String>> {
    let mut out = Vec::new();
    let c: Vec<char> = code.chars().collect();
    let mut i = 0;
    while i < c.len() {
        if ident_char(Some(c[i])) && !ident_char(if i == 0 { None } else { Some(c[i - 1]) }) && !(i > 0 && c[i - 1] == ':') {
            let mut j = i;
            let mut segs = Vec::new();
            loop {
                let s = j;
                while j < c.len() && ident_char(Some(c[j])) {
                    j += 1;
                }
                segs.push(c[s..j].iter().collect::<String>());
                if j + 2 < c.len() && c[j] == ':' && c[j + 1] == ':' && ident_char(Some(c[j + 2])) {
                    j += 2;
                } else {
                    break;
                }
            }
            if segs.len() > 1 && roots.contains(&segs[0].as_str()) {
                out.push(segs);
            }
            i = j.max(i + 1);
        } else {
            i += 1;
        }
    }
    out
}

/// The module tree of both crates and what each file defines and re-exports.
struct Tree {
    /// (crate, module path) → file.
    files: BTreeMap<(Crate, Vec<String>), String>,
    /// file → names its code defines.
    defines: BTreeMap<String, BTreeSet<String>>,
    /// file → name → the path it re-exports (`pub use a::b::Name`).
    reexports: BTreeMap<String, BTreeMap<String, Vec<String>>>,
}

impl Tree {
    fn new(sources: &[Source]) -> Tree {
        let mut files = BTreeMap::new();
        let mut defines = BTreeMap::new();
        let mut reexports = BTreeMap::new();
        for s in sources {
            for (inner, _) in inline_modules(&s.code) {
                let mut m = s.module.clone();
                m.extend(inner);
                files.insert((s.krate, m), s.path.clone());
            }
            let mut names = BTreeSet::new();
            let words: Vec<&str> = s.code.split(|ch: char| !ident_char(Some(ch)) && ch != '!').filter(|w| !w.is_empty()).collect();
            for w in words.windows(2) {
                if matches!(w[0], "fn" | "struct" | "enum" | "trait" | "const" | "static" | "type" | "union" | "macro_rules!" | "mod") {
                    names.insert(w[1].to_string());
                }
            }
            defines.insert(s.path.clone(), names);
            let mut re = BTreeMap::new();
            for (tree, is_pub) in inline_modules(&s.code).into_iter().flat_map(|(_, c)| use_statements(&c)) {
                if is_pub {
                    for p in expand_use_tree(&tree) {
                        let alias = tree_alias(&tree, &p);
                        re.insert(alias, p);
                    }
                }
            }
            reexports.insert(s.path.clone(), re);
        }
        Tree { files, defines, reexports }
    }

    fn is_module(&self, krate: Crate, module: &[String]) -> bool {
        self.files.contains_key(&(krate, module.to_vec()))
    }

    /// The file that defines what `path` names, as written in module `from` of `krate`;
    /// `None` for a path outside both crates (std, another crate).
    fn resolve(&self, krate: Crate, from: &[String], path: &[String], depth: usize) -> Option<String> {
        if depth > 8 || path.is_empty() {
            return None;
        }
        let (krate, mut cur, rest) = anchor(krate, from, path);
        if cur == from && rest.len() == path.len() {
            // A bare first segment: a child module of `from` (`use config::X`), else a path of
            // another crate (std, serde).
            let mut child = cur.clone();
            child.push(path[0].clone());
            if !self.is_module(krate, &child) {
                return None;
            }
        }
        for (k, seg) in rest.iter().enumerate() {
            let mut child = cur.clone();
            child.push(seg.clone());
            if self.is_module(krate, &child) {
                cur = child;
                continue;
            }
            let file = self.files.get(&(krate, cur.clone()))?.clone();
            if self.defines[&file].contains(seg) {
                return Some(file);
            }
            if let Some(target) = self.reexports[&file].get(seg) {
                let mut p = target.clone();
                p.extend(rest[k + 1..].iter().cloned());
                return self.resolve(krate, &cur, &p, depth + 1).or(Some(file));
            }
            return Some(file);
        }
        self.files.get(&(krate, cur)).cloned()
    }
}

/// The name a `use` path brings into scope: its last segment, or its `as` alias.
fn tree_alias(tree: &str, path: &[String]) -> String {
    let last = path.last().cloned().unwrap_or_default();
    let needle = format!("{last} as ");
    match tree.find(&needle) {
        Some(at) => tree[at + needle.len()..].split(|ch: char| !ident_char(Some(ch))).next().unwrap_or(&last).to_string(),
        None => last,
    }
}

/// Every import arrow between two files: (importer, imported) → the names taken.
fn arrows(sources: &[Source]) -> BTreeMap<(String, String), BTreeSet<String>> {
    let tree = Tree::new(sources);
    let mut out: BTreeMap<(String, String), BTreeSet<String>> = BTreeMap::new();
    for s in sources {
        for (inner, code) in inline_modules(&s.code) {
            let mut module = s.module.clone();
            module.extend(inner);
            let names_a_module = |p: &[String]| {
                let (krate, mut m, rest) = anchor(s.krate, &module, p);
                m.extend(rest.iter().cloned());
                tree.is_module(krate, &m)
            };
            let mut paths: Vec<Vec<String>> = Vec::new();
            let mut module_aliases: Vec<(String, Vec<String>)> = Vec::new();
            for (tree_text, _) in use_statements(&code) {
                for p in expand_use_tree(&tree_text) {
                    // `use crate::compute::cores;` takes nothing yet: what is written after
                    // `threads::` in the code does.
                    if p.last().is_some_and(|l| l != "*") && names_a_module(&p) {
                        module_aliases.push((tree_alias(&tree_text, &p), p));
                    } else {
                        paths.push(p);
                    }
                }
            }
            let mut roots: Vec<&str> = vec!["crate", "super", "self", "arlpipe"];
            roots.extend(module_aliases.iter().map(|(a, _)| a.as_str()));
            let child_modules: Vec<String> = tree
                .files
                .keys()
                .filter(|(k, m)| *k == s.krate && m.len() == module.len() + 1 && m.starts_with(&module))
                .map(|(_, m)| m.last().unwrap().clone())
                .collect();
            roots.extend(child_modules.iter().map(String::as_str));
            for p in code_paths(&code, &roots) {
                match module_aliases.iter().find(|(a, _)| *a == p[0]) {
                    Some((_, full)) => {
                        let mut q = full.clone();
                        q.extend(p[1..].iter().cloned());
                        paths.push(q);
                    }
                    None => paths.push(p),
                }
            }
            for p in paths.iter().filter(|p| !names_a_module(p)) {
                if let Some(target) = tree.resolve(s.krate, &module, p, 0)
                    && target != s.path
                {
                    out.entry((s.path.clone(), target)).or_default().insert(p.last().unwrap().clone());
                }
            }
        }
    }
    out
}

/// Where `path`, written in module `from` of `krate`, starts: the crate and module its
/// `crate::`, `arlpipe::`, `self::` or `super::` prefix names (else `from` itself), and the
/// segments after the prefix.
fn anchor<'p>(krate: Crate, from: &[String], path: &'p [String]) -> (Crate, Vec<String>, &'p [String]) {
    let mut cur = from.to_vec();
    match path.first().map(String::as_str) {
        Some("crate") => (krate, Vec::new(), &path[1..]),
        Some("arlpipe") => (Crate::Lib, Vec::new(), &path[1..]),
        Some("self") => (krate, cur, &path[1..]),
        Some("super") => {
            let supers = path.iter().take_while(|s| *s == "super").count();
            cur.truncate(cur.len().saturating_sub(supers));
            (krate, cur, &path[supers..])
        }
        _ => (krate, cur, path),
    }
}

/// The floor of a file: its top-level module's (`None` for `lib.rs` and `main.rs`, which only
/// declare modules and stand above them all).
fn floor_of(path: &str) -> Option<u32> {
    let (_, module) = module_of(path);
    let top = module.first()?;
    Some(FLOORS.iter().find(|(m, _)| m == top).unwrap_or_else(|| panic!("{path}: module `{top}` stands on no floor: add it to FLOORS here and to docs/architecture.md")).1)
}

/// The files that import each other in a loop: every strongly connected component of more
/// than one file (Tarjan's algorithm).
fn circles(arrows: &BTreeMap<(String, String), BTreeSet<String>>) -> Vec<Vec<String>> {
    let nodes: BTreeSet<&String> = arrows.keys().flat_map(|(a, b)| [a, b]).collect();
    let nodes: Vec<&String> = nodes.into_iter().collect();
    let index_of: BTreeMap<&String, usize> = nodes.iter().enumerate().map(|(i, n)| (*n, i)).collect();
    let mut next: Vec<Vec<usize>> = vec![Vec::new(); nodes.len()];
    for (a, b) in arrows.keys() {
        next[index_of[a]].push(index_of[b]);
    }
    struct State {
        index: Vec<Option<usize>>,
        low: Vec<usize>,
        on_stack: Vec<bool>,
        stack: Vec<usize>,
        counter: usize,
        out: Vec<Vec<usize>>,
    }
    fn visit(v: usize, next: &[Vec<usize>], st: &mut State) {
        st.index[v] = Some(st.counter);
        st.low[v] = st.counter;
        st.counter += 1;
        st.stack.push(v);
        st.on_stack[v] = true;
        for &w in &next[v] {
            match st.index[w] {
                None => {
                    visit(w, next, st);
                    st.low[v] = st.low[v].min(st.low[w]);
                }
                Some(iw) if st.on_stack[w] => st.low[v] = st.low[v].min(iw),
                _ => {}
            }
        }
        if Some(st.low[v]) == st.index[v] {
            let mut comp = Vec::new();
            while let Some(w) = st.stack.pop() {
                st.on_stack[w] = false;
                comp.push(w);
                if w == v {
                    break;
                }
            }
            if comp.len() > 1 {
                st.out.push(comp);
            }
        }
    }
    let n = nodes.len();
    let mut st = State { index: vec![None; n], low: vec![0; n], on_stack: vec![false; n], stack: Vec::new(), counter: 0, out: Vec::new() };
    for v in 0..n {
        if st.index[v].is_none() {
            visit(v, &next, &mut st);
        }
    }
    let mut out: Vec<Vec<String>> = st.out.iter().map(|c| {
        let mut names: Vec<String> = c.iter().map(|&i| nodes[i].clone()).collect();
        names.sort();
        names
    }).collect();
    out.sort();
    out
}

#[test]
fn no_file_imports_a_file_on_a_floor_above_its_own() {
    let sources = read_sources(&repo_root());
    let mut upward = Vec::new();
    for ((from, to), names) in arrows(&sources) {
        if let (Some(f), Some(t)) = (floor_of(&from), floor_of(&to))
            && t > f
        {
            upward.push(format!("{from} (floor {f}) imports {to} (floor {t}): {}", names.into_iter().collect::<Vec<_>>().join(", ")));
        }
    }
    assert!(upward.is_empty(), "imports that run up the floors of docs/architecture.md:\n{}", upward.join("\n"));
}

#[test]
fn no_files_import_each_other_in_a_circle() {
    let sources = read_sources(&repo_root());
    let arrows = arrows(&sources);
    let found = circles(&arrows);
    let text: Vec<String> = found
        .iter()
        .map(|c| {
            let ties: Vec<String> = arrows
                .iter()
                .filter(|((a, b), _)| c.contains(a) && c.contains(b))
                .map(|((a, b), n)| format!("    {a} -> {b}: {}", n.iter().cloned().collect::<Vec<_>>().join(", ")))
                .collect();
            format!("circle of {} files:\n{}", c.len(), ties.join("\n"))
        })
        .collect();
    assert!(found.is_empty(), "files that import each other:\n{}", text.join("\n"));
}

#[test]
fn the_floors_of_docs_architecture_md_are_the_floors_enforced_here() {
    let doc = std::fs::read_to_string(repo_root().join("docs/architecture.md")).expect("docs/architecture.md");
    // Its table of floors: `| N | `module`, `module` | … |`.
    let mut documented: BTreeMap<String, u32> = BTreeMap::new();
    for line in doc.lines().filter(|l| l.starts_with("| ")) {
        let cells: Vec<&str> = line.split('|').map(str::trim).collect();
        let Some(floor) = cells.get(1).and_then(|c| c.parse::<u32>().ok()) else { continue };
        for m in cells[2].split(',').map(|m| m.trim().trim_matches('`').trim_end_matches(".rs").trim_end_matches('/')) {
            documented.insert(m.to_string(), floor);
        }
    }
    let enforced: BTreeMap<String, u32> = FLOORS.iter().map(|(m, f)| (m.to_string(), *f)).collect();
    assert_eq!(documented, enforced, "docs/architecture.md's floors against this test's FLOORS");
    // Every top-level module stands on a floor.
    for s in read_sources(&repo_root()) {
        floor_of(&s.path);
    }
}

#[test]
fn the_reader_finds_arrows_through_use_trees_reexports_and_paths_in_code() {
    let file = |path: &str, code: &str| {
        let (krate, module) = module_of(path);
        Source { path: path.into(), krate, module, code: without_test_items(&strip_comments_and_strings(code)) }
    };
    let sources = vec![
        file("src/lib.rs", "pub mod a; pub mod b;"),
        file("src/a/mod.rs", "mod x; pub use x::Thing;\n pub fn helper() {}"),
        file("src/a/x.rs", "pub struct Thing; // use crate::b::Nope;\n"),
        file("src/b.rs", "use crate::a::{Thing, self};\nfn f() { let s = \"crate::b::Nope\"; a::helper(); }\n#[cfg(test)]\nmod tests { use crate::c::Z; }"),
        file("src/c.rs", "fn g() -> crate::b::B { todo!() }\npub struct Z;"),
    ];
    let found = arrows(&sources);
    let pairs: BTreeSet<(&str, &str)> = found.keys().map(|(a, b)| (a.as_str(), b.as_str())).collect();
    let expected: BTreeSet<(&str, &str)> =
        [("src/a/mod.rs", "src/a/x.rs"), ("src/b.rs", "src/a/x.rs"), ("src/b.rs", "src/a/mod.rs"), ("src/c.rs", "src/b.rs")].into_iter().collect();
    assert_eq!(pairs, expected);
    let mut loop_ = sources;
    loop_.push(file("src/d.rs", "use crate::e::E; pub struct D;"));
    loop_.push(file("src/e.rs", "use crate::d::D; pub struct E;"));
    assert_eq!(circles(&arrows(&loop_)), vec![vec!["src/d.rs".to_string(), "src/e.rs".to_string()]]);
}

#[test]
fn every_unsafe_fn_says_what_its_caller_must_uphold() {
    // clippy's `missing_safety_doc` covers public functions only; this covers every one (the
    // blocks are clippy's `undocumented_unsafe_blocks`, on in `src/lib.rs` and `src/main.rs`).
    let root = repo_root();
    let mut files = Vec::new();
    rust_files(&root.join("src"), &mut files);
    rust_files(&root.join("python/src"), &mut files);
    let mut missing = Vec::new();
    for p in &files {
        let text = std::fs::read_to_string(p).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        for (i, line) in lines.iter().enumerate() {
            let code = line.split("//").next().unwrap_or("");
            if !code.contains("unsafe fn ") {
                continue;
            }
            let doc: Vec<&str> = lines[..i].iter().rev().take_while(|l| l.trim_start().starts_with("///") || l.trim_start().starts_with("#[")).copied().collect();
            if !doc.iter().any(|l| l.contains("# Safety")) {
                missing.push(format!("{}:{}: {}", p.strip_prefix(&root).unwrap().display(), i + 1, line.trim()));
            }
        }
    }
    assert!(missing.is_empty(), "unsafe fns without a `# Safety` section in their doc:\n{}", missing.join("\n"));
}

/// The rows of README's "Layout" table: (folder, the backticked names of its row).
fn layout_rows() -> Vec<(String, Vec<String>)> {
    let readme = std::fs::read_to_string(repo_root().join("README.md")).unwrap();
    let start = readme.find("\n## Layout\n").expect("README has a `## Layout` section");
    let section = &readme[start + 1..];
    let section = &section[..section[3..].find("\n## ").map_or(section.len(), |e| e + 3)];
    let mut rows = Vec::new();
    for line in section.lines().filter(|l| l.starts_with("| `")) {
        let cells: Vec<&str> = line.split('|').map(str::trim).collect();
        let folder = cells[1].trim_matches('`').to_string();
        let names: Vec<String> = line.split('`').skip(1).step_by(2).skip(1).map(str::to_string).collect();
        rows.push((folder, names));
    }
    rows
}

#[test]
fn readme_layout_names_every_file_and_only_files_that_exist() {
    let root = repo_root();
    let rows = layout_rows();
    let row = |folder: &str| rows.iter().find(|(f, _)| f == folder).unwrap_or_else(|| panic!("README Layout has no row for `{folder}`"));
    let mut missing = Vec::new();
    // Every file under src/, in the row of its deepest listed folder, by its path from there.
    let mut all = Vec::new();
    fn every_file(dir: &Path, out: &mut Vec<PathBuf>) {
        for e in std::fs::read_dir(dir).unwrap().flatten() {
            if e.path().is_dir() { every_file(&e.path(), out) } else { out.push(e.path()) }
        }
    }
    every_file(&root.join("src"), &mut all);
    for p in &all {
        let rel = p.strip_prefix(&root).unwrap().to_string_lossy().replace('\\', "/");
        let (folder, names) = rows.iter().filter(|(f, _)| f.starts_with("src/") && rel.starts_with(f.as_str())).max_by_key(|(f, _)| f.len()).unwrap();
        let name = &rel[folder.len()..];
        if !names.iter().any(|n| n == name) {
            missing.push(rel.clone());
        }
    }
    // Every entry of pipelines/, scripts/ and docs/: a file by its name, a folder as `name/` or
    // by a path under it.
    for folder in ["pipelines/", "scripts/", "docs/"] {
        let (_, names) = row(folder);
        for e in std::fs::read_dir(root.join(folder)).unwrap().flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            let named = if e.path().is_dir() { names.iter().any(|n| n.starts_with(&format!("{name}/"))) } else { names.contains(&name) };
            if !named {
                missing.push(format!("{folder}{name}"));
            }
        }
    }
    assert!(missing.is_empty(), "files the README's Layout table does not name (add them to the row of their folder): {missing:?}");
    // And every file name it gives exists.
    let looks_like_a_file = |n: &str| n.ends_with('/') || [".rs", ".yaml", ".md", ".sh", ".py", ".ttf", ".txt"].iter().any(|e| n.ends_with(e));
    let mut stale = Vec::new();
    for (folder, names) in rows.iter().filter(|(f, _)| f.starts_with("src/") || ["pipelines/", "scripts/", "docs/"].contains(&f.as_str())) {
        for n in names.iter().filter(|n| looks_like_a_file(n) && !n.contains(' ')) {
            if !root.join(folder).join(n).exists() {
                stale.push(format!("{folder}{n}"));
            }
        }
    }
    assert!(stale.is_empty(), "the README's Layout table names files that do not exist: {stale:?}");
}

#[test]
fn readme_extending_names_files_that_exist() {
    let readme = std::fs::read_to_string(repo_root().join("README.md")).unwrap();
    let start = readme.find("\n## Extending arlpipe\n").expect("README has `## Extending arlpipe`");
    let section = &readme[start + 1..];
    let section = &section[..section[3..].find("\n## ").map_or(section.len(), |e| e + 3)];
    let stale: Vec<&str> = section
        .split('`')
        .skip(1)
        .step_by(2)
        .filter(|n| (n.starts_with("src/") || n.starts_with("docs/") || n.starts_with("tests/") || *n == "build.rs") && !n.contains('<') && !n.contains(' '))
        .filter(|n| !repo_root().join(n).exists())
        .collect();
    assert!(stale.is_empty(), "README's Extending section names files that do not exist: {stale:?}");
}
