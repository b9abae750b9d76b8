//! Stage keys: what decides that a cached stage output is still the right one.
//!
//! A [`StageKey`] is blake3 over the canonical encoding of a [`KeyRecord`]. The record is
//! written into every cache entry's `manifest.json`, so the key can be re-derived from it
//! (a test checks the round trip) and [`compare`] can explain a cache miss field by field.
//! The key decides freshness; `compare` only explains it (cargo's fingerprint habit).
//!
//! | input | in the key | why |
//! |---|---|---|
//! | `format` ([`KEY_FORMAT`]) | yes | bumped by hand when the key encoding, the derivation of random streams or a stage's output layout changes |
//! | stage kind (`babble`, `init`, `train`, `eval`) | yes | different computations (reports are not stages: they are rendered from the cache after every run) |
//! | resolved parameters (defaults filled in by the runner) | yes | a default that changes re-runs the stage, and `why` can name it |
//! | floats | by their f64 bits | `0.1` and `0.1000000001` differ; no text formatting is involved |
//! | keys of the input stages, in order | yes | a changed upstream stage changes every stage below it |
//! | `code`: the blake3 of every file of the components the stage runs (`crate::fingerprint`) | yes, one entry per file | editing `src/learn/arl/mod.rs` re-runs ARL stages only; dispatch-only files and report-only code (the P/F measures, the fonts) key no stage |
//! | `crates`: the `Cargo.lock` version of every crate those components name (rapier3d, parry3d, matrixmultiply, rand_chacha, polars, zstd, …) **and of every crate these depend on**, transitively by the lock's dependency graph (nalgebra, simba, wide, glam under rapier3d; polars' parquet writer and compressors; ~360 crates for a paper stage) | yes | a new physics engine, SIMD layer or BLAS kernel can change the bytes, wherever it sits in the graph; the lock's graph over-approximates what is linked (other platforms' crates, proc macros), which costs a re-run, never a wrong hit |
//! | that the binary was compiled from those versions | by refusing builds that are not | cargo builds the lock's versions for `build`, `test`, `run`, `install --locked` (it rewrites the lock first when `Cargo.toml` asks for more; `build.rs` re-runs on a changed lock). `cargo install` without `--locked` re-resolves, compiles newer versions (seen: wide 1.7.1 → 1.8.0, serde-saphyr 3.0.0 → 3.1.0) and leaves the lock alone, and no build script can learn which: cargo gives build scripts no dependency versions (`DEP_*` variables come only from crates with a `links` key, to their direct dependents), `cargo metadata` from inside a build reads the same stale lock, and pinning `=` versions of ~360 crates in `Cargo.toml` would freeze `cargo update`. So `build.rs` refuses a build without `Cargo.lock`, and refuses a `cargo install` without `--locked`/`--frozen`, read from the command line of the cargo that runs it (Linux `/proc`; elsewhere unchecked). A build script that cargo does not re-run (a shared `CARGO_TARGET_DIR` that already holds its output) checks nothing: hence README's `cargo install --locked --path .` |
//! | `ARLPIPE_FINGERPRINT_OVERRIDE` (`path-prefix=value,…`, `crate:name=version`) | replaces those entries | tests fake a code or dependency change without editing sources |
//! | the stage's random stream ([`StreamKey`]) | through kind, parameters and inputs | it is derived from those alone, never from code: see below |
//! | the run's number of tasks (`defaults.tasks`), `eval_tasks`, the other seeds and methods of the pipeline | **no** | they add stages but change none: a train stage computes task k the same whether 2 or 4 follow (the ε schedules restart per task; ARL is not told of tasks), so extending a run reuses every stage it has. A train stage's `tasks` is the benchmark's number of tasks, the value the paper's 4-task runs had, so their random streams did not move when the run's count left the key |
//! | pipeline name, method name, grid label, run id | **no** | renaming a method must not re-run it; equal stages of two pipelines share one entry |
//! | file paths, mtimes, host, time, thread count, executor | **no** | a key names what is computed, not where or when |
//! | the engine's own source (`src/pipeline` except the toy benchmark) | **no** | scheduling does not change results; bump `format` when it would |
//!
//! Integers and floats are distinct in the encoding (`2` ≠ `2.0`): runners resolve parameters
//! into their typed configs and back, so a value always has one form.
//!
//! **Random streams.** A stage draws every random number from a generator seeded by its
//! [`StreamKey`]: blake3 over its kind, its resolved parameters (which hold the pipeline seed,
//! the benchmark, the method and the task) and the stream keys of its inputs, recursively.
//! No code fingerprint, input key, path or time enters it, so a pure refactor, which changes
//! keys but not what a stage means, reproduces every output byte for byte, and
//! `arlpipe accept` can carry the cache across it (`pipeline::accept`).

use crate::protocol::ParamMap;
use serde_json::Value;
use std::collections::BTreeMap;
use std::fmt;

/// Version of the key encoding and of the stage output layout; part of every key.
pub const KEY_FORMAT: u32 = 2;

/// Environment variable that replaces code fingerprints: `src/learn/arl/mod.rs=x,src/sim=y`.
pub const FINGERPRINT_OVERRIDE_ENV: &str = "ARLPIPE_FINGERPRINT_OVERRIDE";

/// The identity of a stage's result: 32 bytes of blake3, shown as 64 hex digits.
#[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct StageKey(pub [u8; 32]);

impl StageKey {
    /// The 64 hex digits.
    pub fn hex(&self) -> String {
        blake3::Hash::from_bytes(self.0).to_hex().to_string()
    }
    /// The first 8 hex digits, for run ids and messages.
    pub fn short(&self) -> String {
        self.hex()[..8].to_string()
    }
    /// Parses 64 hex digits.
    pub fn from_hex(s: &str) -> Option<StageKey> {
        blake3::Hash::from_hex(s).ok().map(|h| StageKey(*h.as_bytes()))
    }
}

impl fmt::Debug for StageKey {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "StageKey({})", self.short())
    }
}

impl fmt::Display for StageKey {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.hex())
    }
}

/// One input of a stage as its key sees it.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct InputRef {
    /// The input stage's kind.
    pub kind: String,
    /// The input stage's key (hex).
    pub key: String,
}

/// Everything a stage key is computed from (the table at the top of this module).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct KeyRecord {
    /// [`KEY_FORMAT`] when the record was made.
    pub format: u32,
    /// Stage kind: `babble`, `init`, `train` or `eval`.
    pub kind: String,
    /// Resolved parameters.
    pub params: ParamMap,
    /// Input stages, in the order the stage receives them.
    pub inputs: Vec<InputRef>,
    /// Every source file of the components the stage runs → blake3 of its content.
    pub code: BTreeMap<String, String>,
    /// Every dependency those components name → its `Cargo.lock` version(s).
    #[serde(default)]
    pub crates: BTreeMap<String, String>,
}

impl KeyRecord {
    /// The key: blake3 of the canonical encoding.
    pub fn key(&self) -> StageKey {
        let mut h = blake3::Hasher::new();
        h.update(b"arlpipe-stage-key\0");
        h.update(&self.format.to_le_bytes());
        put_str(&mut h, &self.kind);
        put_map(&mut h, &self.params);
        h.update(&(self.inputs.len() as u64).to_le_bytes());
        for i in &self.inputs {
            put_str(&mut h, &i.kind);
            put_str(&mut h, &i.key);
        }
        h.update(&(self.code.len() as u64).to_le_bytes());
        for (c, f) in &self.code {
            put_str(&mut h, c);
            put_str(&mut h, f);
        }
        h.update(&(self.crates.len() as u64).to_le_bytes());
        for (c, v) in &self.crates {
            put_str(&mut h, c);
            put_str(&mut h, v);
        }
        StageKey(*h.finalize().as_bytes())
    }

    /// The stage's [`StreamKey`], given the stream keys of its inputs (in order): what the
    /// stage means, without any code fingerprint or input key.
    pub fn stream(&self, input_streams: &[StreamKey]) -> StreamKey {
        let mut h = blake3::Hasher::new();
        h.update(b"arlpipe-stream\0");
        put_str(&mut h, &self.kind);
        put_map(&mut h, &meaning_of(&self.params));
        h.update(&(input_streams.len() as u64).to_le_bytes());
        for s in input_streams {
            h.update(&s.0);
        }
        StreamKey(*h.finalize().as_bytes())
    }
}

/// The parameters that say what a stage means: all of them but the probe's records of what
/// runs in Python (`method.python`, `bench.python`: source digests and versions), which are
/// code like the fingerprints, so an edit of an agent's file re-keys its stages without
/// reseeding them, and `accept` can carry a refactor of it. A native stage's parameters hold
/// no such record: its stream is what it was.
fn meaning_of(params: &ParamMap) -> std::borrow::Cow<'_, ParamMap> {
    let has_record = |k: &str| params.get(k).and_then(|v| v.get("python")).is_some();
    if !has_record("method") && !has_record("bench") {
        return std::borrow::Cow::Borrowed(params);
    }
    let mut meaning = params.clone();
    for k in ["method", "bench"] {
        if let Some(serde_json::Value::Object(m)) = meaning.get_mut(k) {
            m.remove("python");
        }
    }
    std::borrow::Cow::Owned(meaning)
}

/// What a stage means (kind, resolved parameters, and what its inputs mean), as 32 bytes:
/// the seed of the stage's random stream, and how `arlpipe accept` finds the entry of the
/// same stage computed by older code. See the module doc.
#[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct StreamKey(pub [u8; 32]);

impl StreamKey {
    /// The 64 hex digits.
    pub fn hex(&self) -> String {
        blake3::Hash::from_bytes(self.0).to_hex().to_string()
    }
    /// Parses 64 hex digits.
    pub fn from_hex(s: &str) -> Option<StreamKey> {
        blake3::Hash::from_hex(s).ok().map(|h| StreamKey(*h.as_bytes()))
    }
}

impl fmt::Debug for StreamKey {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "StreamKey({})", &self.hex()[..8])
    }
}

fn put_str(h: &mut blake3::Hasher, s: &str) {
    h.update(&(s.len() as u64).to_le_bytes());
    h.update(s.as_bytes());
}

fn put_map(h: &mut blake3::Hasher, m: &ParamMap) {
    h.update(b"o");
    h.update(&(m.len() as u64).to_le_bytes());
    for (k, v) in m {
        put_str(h, k);
        put_value(h, v);
    }
}

/// Canonical, self-delimiting encoding of a JSON value: a type tag, lengths before contents,
/// object keys in sorted order, integers as i64/u64 and floats by their f64 bits.
fn put_value(h: &mut blake3::Hasher, v: &Value) {
    match v {
        Value::Null => {
            h.update(b"n");
        }
        Value::Bool(b) => {
            h.update(if *b { b"t" } else { b"f" });
        }
        Value::Number(n) => {
            if let Some(i) = n.as_i64() {
                h.update(b"i");
                h.update(&i.to_le_bytes());
            } else if let Some(u) = n.as_u64() {
                h.update(b"u");
                h.update(&u.to_le_bytes());
            } else {
                h.update(b"d");
                h.update(&n.as_f64().unwrap_or(f64::NAN).to_bits().to_le_bytes());
            }
        }
        Value::String(s) => {
            h.update(b"s");
            put_str(h, s);
        }
        Value::Array(a) => {
            h.update(b"a");
            h.update(&(a.len() as u64).to_le_bytes());
            for x in a {
                put_value(h, x);
            }
        }
        Value::Object(o) => {
            h.update(b"o");
            h.update(&(o.len() as u64).to_le_bytes());
            let mut keys: Vec<&String> = o.keys().collect();
            keys.sort();
            for k in keys {
                put_str(h, k);
                put_value(h, &o[k]);
            }
        }
    }
}

/// The code side of key records: file hashes and crate versions of this build (or of given
/// tables, in tests), with the overrides of [`FINGERPRINT_OVERRIDE_ENV`] applied.
#[derive(Debug, Clone)]
pub struct Fingerprints {
    files: BTreeMap<String, String>,
    crates: BTreeMap<String, String>,
    /// Whether a component's crates bring the crates they link (`crate::fingerprint::linked_crates`,
    /// this build's lock) or only themselves (tables given without a graph).
    linked: bool,
    /// Crates whose version an override or [`Fingerprints::set_crate`] replaced.
    replaced: std::collections::BTreeSet<String>,
}

impl Default for Fingerprints {
    /// This build's tables, without overrides.
    fn default() -> Fingerprints {
        let mut fp = Fingerprints::from_tables(crate::fingerprint::SOURCE_FILES, crate::fingerprint::CRATE_VERSIONS);
        fp.linked = true;
        fp
    }
}

impl Fingerprints {
    /// Fingerprints of this build, with the overrides of the environment.
    pub fn from_env() -> Fingerprints {
        let mut fp = Fingerprints::default();
        if let Ok(s) = std::env::var(FINGERPRINT_OVERRIDE_ENV) {
            fp.apply_overrides(&s);
        }
        fp
    }

    /// Fingerprints of given `(path, blake3)` and `(crate, version)` tables, without a
    /// dependency graph (a stage then keys the crates its components name, only).
    pub fn from_tables(files: &[(&str, &str)], crates: &[(&str, &str)]) -> Fingerprints {
        Fingerprints {
            files: files.iter().map(|(p, h)| (p.to_string(), h.to_string())).collect(),
            crates: crates.iter().map(|(n, v)| (n.to_string(), v.to_string())).collect(),
            linked: false,
            replaced: Default::default(),
        }
    }

    /// Applies `prefix=value,…` (every file under the path prefix gets hash `override:value`)
    /// and `crate:name=version` (that crate gets the version).
    pub fn apply_overrides(&mut self, spec: &str) {
        for part in spec.split(',').filter(|p| !p.is_empty()) {
            let Some((k, v)) = part.split_once('=') else { continue };
            let (k, v) = (k.trim(), v.trim());
            if let Some(name) = k.strip_prefix("crate:") {
                self.set_crate(name, v);
            } else {
                for (path, hash) in self.files.iter_mut() {
                    if path.starts_with(k) {
                        *hash = format!("override:{v}");
                    }
                }
            }
        }
    }

    /// Sets the hash of one file (adding it when new), as an edit would.
    pub fn set_file(&mut self, path: &str, hash: &str) {
        self.files.insert(path.to_string(), hash.to_string());
    }

    /// Sets the version of one crate, as a `cargo update` would.
    pub fn set_crate(&mut self, name: &str, version: &str) {
        self.crates.insert(name.to_string(), version.to_string());
        self.replaced.insert(name.to_string());
    }

    /// The `code` and `crates` of a key record for a stage that runs `components`: their
    /// files, and the crates they name with every crate these depend on (transitively).
    /// A file or crate missing from the tables keys as `(missing)` (the completeness test of
    /// `crate::fingerprint` keeps that from happening in a real build).
    pub fn record_of(&self, components: &[&crate::fingerprint::Component]) -> (BTreeMap<String, String>, BTreeMap<String, String>) {
        let missing = || "(missing)".to_string();
        let mut code = BTreeMap::new();
        for c in components {
            for s in c.sources {
                code.insert(s.to_string(), self.files.get(*s).cloned().unwrap_or_else(missing));
            }
        }
        let roots: Vec<&str> = components.iter().flat_map(|c| c.crates.iter().copied()).collect();
        // Named crates first (a named crate the lock lacks keys as `(missing)`), then what
        // they link, at the versions reached.
        let mut crates: BTreeMap<String, String> =
            roots.iter().map(|k| (k.to_string(), self.crates.get(*k).cloned().unwrap_or_else(missing))).collect();
        if self.linked {
            for (k, version) in crate::fingerprint::linked_crates(&roots) {
                crates.insert(k.to_string(), version);
            }
        }
        for k in &self.replaced {
            if let Some(v) = crates.get_mut(k) {
                v.clone_from(&self.crates[k]);
            }
        }
        (code, crates)
    }

    /// blake3 over the files under the path `prefix` (for the fingerprints a report quotes).
    pub fn get(&self, prefix: &str) -> String {
        let mut h = blake3::Hasher::new();
        for (p, hash) in self.files.iter().filter(|(p, _)| p.starts_with(prefix)) {
            put_str(&mut h, p);
            put_str(&mut h, hash);
        }
        h.finalize().to_hex().to_string()
    }
}

/// Why a stage is not taken from the cache: one human sentence each (cargo's `DirtyReason`).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
#[serde(tag = "reason", rename_all = "snake_case")]
pub enum StaleReason {
    /// No cached stage of this kind and place exists.
    New,
    /// A parameter differs from the closest cached stage (`path` like `method.chi`).
    ParamChanged {
        /// Dotted path of the parameter.
        path: String,
        /// Its value in the cached stage (`None`: absent there).
        old: Option<Value>,
        /// Its value now (`None`: absent now).
        new: Option<Value>,
    },
    /// A source file the stage runs differs (or was added or removed).
    CodeChanged {
        /// The file, e.g. `src/learn/arl/mod.rs`.
        file: String,
    },
    /// A dependency's version differs.
    CrateChanged {
        /// The crate.
        name: String,
        /// Its version in the cached stage (`None`: not a dependency there).
        old: Option<String>,
        /// Its version now.
        new: Option<String>,
    },
    /// An input stage's key differs (something upstream changed).
    InputChanged {
        /// The input's kind.
        kind: String,
        /// Short key of the cached stage's input.
        old: String,
        /// Short key of the input now.
        new: String,
    },
    /// The key format changed ([`KEY_FORMAT`]).
    FormatChanged {
        /// The cached record's format.
        old: u32,
        /// The current format.
        new: u32,
    },
    /// The cached entry failed its digest check and is recomputed.
    Corrupt {
        /// What did not match.
        detail: String,
    },
    /// `--force` named it.
    Forced,
}

fn show_opt(v: &Option<Value>) -> String {
    match v {
        None => "(absent)".into(),
        Some(v) => super::spec::show_value(v),
    }
}

impl fmt::Display for StaleReason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            StaleReason::New => f.write_str("new"),
            StaleReason::ParamChanged { path, old, new } => {
                write!(f, "params changed: {path} {} → {}", show_opt(old), show_opt(new))
            }
            StaleReason::CodeChanged { file } => write!(f, "code of {file} changed"),
            StaleReason::CrateChanged { name, old, new } => {
                let v = |x: &Option<String>| x.clone().unwrap_or_else(|| "(none)".into());
                write!(f, "dependency {name} changed: {} → {}", v(old), v(new))
            }
            StaleReason::InputChanged { kind, old, new } => write!(f, "input changed: {kind} {old} → {new}"),
            StaleReason::FormatChanged { old, new } => write!(f, "key format changed: {old} → {new}"),
            StaleReason::Corrupt { detail } => write!(f, "cached entry corrupt ({detail})"),
            StaleReason::Forced => f.write_str("forced"),
        }
    }
}

/// Every difference between a cached record `old` and the record `new`, code first, then
/// parameters (leaf by leaf), then inputs. Empty when the two have the same key.
pub fn compare(old: &KeyRecord, new: &KeyRecord) -> Vec<StaleReason> {
    let mut out = Vec::new();
    if old.format != new.format {
        out.push(StaleReason::FormatChanged { old: old.format, new: new.format });
    }
    let comps: std::collections::BTreeSet<&String> = old.code.keys().chain(new.code.keys()).collect();
    for c in comps {
        if old.code.get(c) != new.code.get(c) {
            out.push(StaleReason::CodeChanged { file: c.clone() });
        }
    }
    let crates: std::collections::BTreeSet<&String> = old.crates.keys().chain(new.crates.keys()).collect();
    for c in crates {
        if old.crates.get(c) != new.crates.get(c) {
            out.push(StaleReason::CrateChanged { name: c.clone(), old: old.crates.get(c).cloned(), new: new.crates.get(c).cloned() });
        }
    }
    let old_p = Value::Object(old.params.clone().into_iter().collect());
    let new_p = Value::Object(new.params.clone().into_iter().collect());
    diff_values("", Some(&old_p), Some(&new_p), &mut out);
    let n = old.inputs.len().max(new.inputs.len());
    for i in 0..n {
        let (o, nw) = (old.inputs.get(i), new.inputs.get(i));
        if o != nw {
            let kind = nw.or(o).map(|x| x.kind.clone()).unwrap_or_default();
            let short = |x: Option<&InputRef>| x.map(|x| x.key.chars().take(8).collect()).unwrap_or_else(|| "(none)".into());
            out.push(StaleReason::InputChanged { kind, old: short(o), new: short(nw) });
        }
    }
    out
}

fn diff_values(path: &str, old: Option<&Value>, new: Option<&Value>, out: &mut Vec<StaleReason>) {
    match (old, new) {
        (Some(Value::Object(a)), Some(Value::Object(b))) => {
            let keys: std::collections::BTreeSet<&String> = a.keys().chain(b.keys()).collect();
            for k in keys {
                let p = if path.is_empty() { k.clone() } else { format!("{path}.{k}") };
                diff_values(&p, a.get(k), b.get(k), out);
            }
        }
        (a, b) if !same_value(a, b) => out.push(StaleReason::ParamChanged {
            path: path.to_string(),
            old: a.cloned(),
            new: b.cloned(),
        }),
        _ => {}
    }
}

/// Equality as the key sees it (floats by bits, integers and floats distinct).
fn same_value(a: Option<&Value>, b: Option<&Value>) -> bool {
    match (a, b) {
        (Some(x), Some(y)) => {
            let enc = |v: &Value| {
                let mut h = blake3::Hasher::new();
                put_value(&mut h, v);
                h.finalize()
            };
            enc(x) == enc(y)
        }
        (None, None) => true,
        _ => false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn record(chi: Value) -> KeyRecord {
        let mut params = ParamMap::new();
        params.insert("method".into(), json!({"chi": chi, "K": 324}));
        params.insert("seed".into(), json!(1));
        KeyRecord {
            format: KEY_FORMAT,
            kind: "train".into(),
            params,
            inputs: vec![InputRef { kind: "init".into(), key: "ab".repeat(32) }],
            code: [("src/learn/arl/mod.rs".to_string(), "f1".to_string())].into_iter().collect(),
            crates: [("matrixmultiply".to_string(), "0.3.11".to_string())].into_iter().collect(),
        }
    }

    #[test]
    fn record_round_trips_through_json_to_the_same_key() {
        let r = record(json!(0.1));
        let text = serde_json::to_string_pretty(&r).unwrap();
        let back: KeyRecord = serde_json::from_str(&text).unwrap();
        assert_eq!(back, r);
        assert_eq!(back.key(), r.key());
        assert_eq!(StageKey::from_hex(&r.key().hex()), Some(r.key()));
    }

    #[test]
    fn every_key_input_changes_the_key() {
        let base = record(json!(0.1));
        let k = base.key();
        assert_ne!(record(json!(0.2)).key(), k);
        assert_ne!(record(json!(1)).key(), record(json!(1.0)).key(), "int and float are distinct");
        let mut r = base.clone();
        r.kind = "eval".into();
        assert_ne!(r.key(), k);
        let mut r = base.clone();
        r.inputs[0].key = "cd".repeat(32);
        assert_ne!(r.key(), k);
        let mut r = base.clone();
        r.code.insert("src/learn/arl/mod.rs".into(), "f2".into());
        assert_ne!(r.key(), k);
        let mut r = base.clone();
        r.crates.insert("matrixmultiply".into(), "0.3.12".into());
        assert_ne!(r.key(), k);
        let mut r = base.clone();
        r.format += 1;
        assert_ne!(r.key(), k);
    }

    #[test]
    fn the_stream_depends_on_meaning_only() {
        let base = record(json!(0.1));
        let s = base.stream(&[]);
        let mut r = base.clone();
        r.code.insert("src/learn/arl/mod.rs".into(), "f2".into());
        r.crates.insert("matrixmultiply".into(), "9".into());
        r.inputs[0].key = "cd".repeat(32);
        r.format += 1;
        assert_eq!(r.stream(&[]), s, "code, crates, input keys and format leave the stream alone");
        assert_ne!(record(json!(0.2)).stream(&[]), s, "a parameter changes it");
        assert_ne!(base.stream(&[StreamKey([1; 32])]), base.stream(&[StreamKey([2; 32])]), "so do the inputs' streams");
        let mut r = base.clone();
        r.kind = "eval".into();
        assert_ne!(r.stream(&[]), s);
    }

    #[test]
    fn compare_names_each_changed_field() {
        let old = record(json!(0.1));
        let mut new = record(json!(0.2));
        new.code.insert("src/learn/arl/mod.rs".into(), "f2".into());
        let reasons = compare(&old, &new);
        assert_eq!(reasons.len(), 2);
        assert_eq!(reasons[0].to_string(), "code of src/learn/arl/mod.rs changed");
        assert_eq!(reasons[1].to_string(), "params changed: method.chi 0.1 → 0.2");
        assert!(compare(&old, &old).is_empty());
    }
}
