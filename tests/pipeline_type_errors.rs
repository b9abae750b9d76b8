//! A value of the wrong type in a pipeline file is named by its key, with what the key takes
//! (an example) and what the file holds, at the value's line and column; a key given twice
//! and a grid value listed twice are errors in the same words.

use arlpipe::pipeline::Pipeline;

/// The error of a pipeline whose `defaults:` line is `defaults` (line 4).
fn with_defaults(defaults: &str) -> String {
    let text = format!("name: t\nbenchmarks: [toy]\nseeds: [1]\n{defaults}\nmethods: {{s: {{kind: toy_sum}}}}\n");
    Pipeline::parse("t.yaml", &text).unwrap_err().to_string()
}

#[test]
fn a_negative_task_steps_says_a_whole_number_is_expected() {
    assert_eq!(
        with_defaults("defaults: {tasks: 2, task_steps: -500}"),
        "t.yaml:4:34: task_steps: expected a whole number ≥ 1 such as 5000, found -500"
    );
}

#[test]
fn a_quoted_task_steps_says_a_whole_number_is_expected() {
    let e = with_defaults("defaults:\n  task_steps: \"500\"");
    assert_eq!(e, "t.yaml:5:15: task_steps: expected a whole number ≥ 1 such as 5000, found \"500\"");
}

#[test]
fn an_exponent_task_steps_says_a_whole_number_is_expected() {
    assert_eq!(with_defaults("defaults: {task_steps: 5e2}"), "t.yaml:4:24: task_steps: expected a whole number ≥ 1 such as 5000, found 5e2");
}

#[test]
fn a_decimal_eval_episodes_says_a_whole_number_is_expected() {
    assert_eq!(
        with_defaults("defaults: {eval_episodes: 500.0}"),
        "t.yaml:4:27: eval_episodes: expected a whole number ≥ 1 such as 25, found 500.0"
    );
}

#[test]
fn a_single_seed_says_a_list_is_expected() {
    let e = Pipeline::parse("t.yaml", "name: t\nbenchmarks: [toy]\nseeds: 1\nmethods: {s: {kind: toy_sum}}\n").unwrap_err().to_string();
    assert_eq!(e, "t.yaml:3:8: seeds: expected a list such as [1, 2], found 1");
}

#[test]
fn a_negative_seed_in_a_list_names_the_seeds() {
    let e = Pipeline::parse("t.yaml", "name: t\nbenchmarks: [toy]\nseeds: [1, -2]\nmethods: {s: {kind: toy_sum}}\n").unwrap_err().to_string();
    assert_eq!(e, "t.yaml:3:12: seeds: expected a whole number ≥ 0 such as 1 (each seed), found -2");
}

#[test]
fn a_single_benchmark_says_a_list_is_expected() {
    let e = Pipeline::parse("t.yaml", "name: t\nbenchmarks: toy\nseeds: [1]\nmethods: {s: {kind: toy_sum}}\n").unwrap_err().to_string();
    assert_eq!(e, "t.yaml:2:13: benchmarks: expected a list such as [po, lf], found toy");
}

#[test]
fn defaults_given_as_a_number_say_a_mapping_is_expected() {
    assert_eq!(
        with_defaults("defaults: 5"),
        "t.yaml:4:11: defaults: expected a mapping such as {tasks: 4, task_steps: 5000}, found 5"
    );
}

#[test]
fn a_key_given_twice_is_an_error_at_the_second() {
    let e = with_defaults("defaults:\n  tasks: 2\n  tasks: 3");
    assert!(e.starts_with("t.yaml:6:3: `tasks` is given twice in the same mapping: give each key once"), "{e}");
    assert!(!e.contains("DuplicateKeyPolicy"), "{e}");
}

#[test]
fn a_grid_value_listed_twice_is_an_error_like_a_seed_listed_twice() {
    let text = "name: t\nbenchmarks: [toy]\nseeds: [1]\nmethods:\n  s:\n    kind: toy_sum\n    grid: {lr: [0.2, 0.1, 0.2]}\n";
    let e = Pipeline::parse("t.yaml", text).unwrap_err().to_string();
    assert_eq!(e, "t.yaml:7:16: method `s`: grid axis `lr` lists 0.2 twice");
    let seeds = Pipeline::parse("t.yaml", &text.replace("seeds: [1]", "seeds: [1, 1]")).unwrap_err().to_string();
    assert!(seeds.ends_with("seed 1 is listed twice"), "{seeds}");
}

/// In a zip group a value may repeat on one axis (C 2500 for two values of chi, as
/// `pipelines/ablation-chi.yaml` has it); only a whole point given twice is an error.
#[test]
fn zipped_axes_may_repeat_a_value_but_not_a_point() {
    let text = "name: t\nbenchmarks: [toy]\nseeds: [1]\nmethods:\n  s:\n    kind: toy_sum\n    grid: {lr: [0.1, 0.2, 0.3], babble_steps: [5, 5, 9]}\n    zip: [[lr, babble_steps]]\n";
    let p = Pipeline::parse("t.yaml", text).unwrap();
    assert_eq!(p.methods.len(), 3, "three zipped points");
    let e = Pipeline::parse("t.yaml", &text.replace("[0.1, 0.2, 0.3]", "[0.1, 0.1, 0.3]")).unwrap_err().to_string();
    assert!(e.contains("zipped grid axes give the point lr = 0.1, babble_steps = 5 twice (positions 1 and 2)"), "{e}");
}
