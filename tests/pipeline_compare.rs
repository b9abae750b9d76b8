//! Through the binary on tiny toy pipelines: command-line overrides share the cache with
//! the same configuration written in a file, and `compare` puts pipelines side by side.

mod common;

use common::*;

/// A one-seed toy pipeline named `name`, `sum` at learning rate `lr`.
fn tiny(name: &str, lr: &str) -> String {
    format!(
        "name: {name}\nbenchmarks: [toy]\nseeds: [1]\ndefaults: {{tasks: 2, task_steps: 10, eval_episodes: 2}}\n\
         methods:\n  sum:\n    kind: toy_sum\n    params: {{lr: {lr}}}\n"
    )
}

#[test]
fn a_run_with_overrides_reuses_the_cache_of_the_same_file_written_out() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    let written = write(dir.path(), "b.yaml", &tiny("t", "0.3"));
    let base = write(dir.path(), "a.yaml", &tiny("t", "0.1"));
    let first = arlpipe(&cache, &["run", &written], &[]);
    assert_eq!(first.code, 0, "{}", first.stderr);
    let over = arlpipe(&cache, &["run", &base, "methods.sum.params.lr=0.3"], &[]);
    assert_eq!(over.code, 0, "{}", over.stderr);
    assert!(over.stdout.contains("0 to run"), "same configuration, same keys: {}", over.stdout);
    let bad = arlpipe(&cache, &["plan", &base, "methods.sum.params.lr=abc"], &[]);
    assert_eq!(bad.code, 2);
    assert!(bad.stderr.starts_with("error: override 1 'methods.sum.params.lr=abc': method `sum` on benchmark `toy`"), "{}", bad.stderr);
}

#[test]
fn compare_prints_the_pf_rows_of_each_pipeline_and_marks_what_is_not_cached_missing() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    let a = write(dir.path(), "a.yaml", &tiny("first", "0.1"));
    let b = write(dir.path(), "b.yaml", &tiny("second", "0.2"));
    assert_eq!(arlpipe(&cache, &["run", &a], &[]).code, 0);
    let out = dir.path().join("cmp");
    let c = arlpipe(&cache, &["compare", &a, &b, "--out", out.to_str().unwrap()], &[]);
    assert_eq!(c.code, 0, "{}", c.stderr);
    let row = |label: &str| c.stdout.lines().find(|l| l.contains(label)).unwrap_or_else(|| panic!("no {label} row: {}", c.stdout)).to_string();
    assert!(!row("first/sum").contains("missing"), "{}", c.stdout);
    assert!(row("second/sum").contains("missing"), "b never ran: {}", c.stdout);
    let md = std::fs::read_to_string(out.join("compare.md")).unwrap();
    assert!(c.stdout.starts_with(&md), "the printed table is the Markdown file");
    let csv = std::fs::read_to_string(out.join("compare.csv")).unwrap();
    assert!(csv.contains("first/sum") && csv.contains("second/sum"), "{csv}");
    assert!(arlpipe(&cache, &["plan", &b], &[]).stdout.contains("to run"), "compare computed nothing");
}
