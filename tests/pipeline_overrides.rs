//! Command-line overrides (`path.to.key=value`) through the library: they change the
//! document before it is checked, key their stages as the same file would, and say which
//! override is wrong (or where in the file) when something is.

use arlpipe::pipeline::{Fingerprints, Graph, Pipeline, PipelineError, default_registry};

const FILE: &str = "# a pipeline (comments are not nodes)\nname: t\nbenchmarks: [toy]\nseeds: [1]  # one seed\n\
defaults:\n  tasks: 2\n  task_steps: 5\n  eval_episodes: 2\n\
methods:\n  s:\n    kind: toy_sum\n    params: {lr: 0.1}\n  m:\n    kind: toy_max\n";

fn with(overrides: &[&str]) -> Result<Pipeline, PipelineError> {
    let args: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    Pipeline::parse_with("t.yaml", FILE, &args)
}

/// The error of the overridden pipeline, from the spec or from expanding it into stages
/// (where parameters are checked by their runners), as `arlpipe` shows it.
fn err(overrides: &[&str]) -> String {
    let p = match with(overrides) {
        Ok(p) => p,
        Err(e) => return e.to_string(),
    };
    let e = Graph::build(&p, &default_registry(), &Fingerprints::default()).map(|_| ()).unwrap_err();
    p.source.relocate(e).to_string()
}

/// (run id, key) of every stage.
fn ids(p: &Pipeline) -> Vec<(String, String)> {
    let g = Graph::build(p, &default_registry(), &Fingerprints::default()).unwrap();
    g.stages.iter().map(|s| (s.run_id.clone(), s.key.hex())).collect()
}

#[test]
fn an_overridden_pipeline_has_the_run_ids_and_keys_of_the_same_file_written_out() {
    let over = with(&["methods.s.params.lr=0.2", "seeds=[1, 2]", "defaults.task_steps=7", "methods.m.params={lr: 0.3}"]).unwrap();
    let written = FILE
        .replace("seeds: [1]", "seeds: [1, 2]")
        .replace("task_steps: 5", "task_steps: 7")
        .replace("{lr: 0.1}", "{lr: 0.2}")
        .replace("kind: toy_max\n", "kind: toy_max\n    params: {lr: 0.3}\n");
    let file = Pipeline::parse("t.yaml", &written).unwrap();
    assert_eq!(over.seeds, vec![1, 2]);
    assert_eq!(ids(&over), ids(&file));
    assert_ne!(ids(&over), ids(&Pipeline::parse("t.yaml", FILE).unwrap()), "the overrides change the stages");
}

#[test]
fn an_override_adds_the_last_key_of_its_path_to_a_block_or_a_flow_mapping() {
    let p = with(&["defaults.babble_steps=4", "methods.s.params.babble_steps=8"]).unwrap();
    assert_eq!(p.defaults.tasks, 2, "the block mapping keeps its keys");
    let s = p.methods.iter().find(|m| m.method == "s").unwrap();
    assert_eq!(s.params["babble_steps"], serde_json::json!(8));
    assert_eq!(s.params["lr"], serde_json::json!(0.1));
    assert!(p.source.text.contains("babble_steps: 8"), "{}", p.source.text);
}

#[test]
fn an_override_of_a_list_item_replaces_that_item_only() {
    let p = with(&["seeds=[3, 4]", "seeds.1=5"]).unwrap();
    assert_eq!(p.seeds, vec![3, 5]);
}

#[test]
fn a_bad_override_value_names_the_override_with_the_specs_message() {
    let e = err(&["seeds=[1]", "methods.s.params.lr=abc"]);
    assert!(e.starts_with("override 2 'methods.s.params.lr=abc': "), "{e}");
    assert!(e.contains("lr"), "the spec's own message: {e}");
    let e = err(&["defaults.task_steps=-500"]);
    assert!(e.starts_with("override 1 'defaults.task_steps=-500': "), "{e}");
}

#[test]
fn an_override_path_that_does_not_exist_names_the_keys_there() {
    let e = err(&["methods.q.params.lr=0.2"]);
    assert_eq!(
        e,
        "override 1 'methods.q.params.lr=0.2': `methods` has no key `q` (its keys: s, m); an override adds only the last key of its path: give `methods.q` whole, e.g. `methods.q={…}`"
    );
    let e = err(&["seeds.4=1"]);
    assert!(e.starts_with("override 1 'seeds.4=1': `seeds` is a list of 1 item(s): `4` is not an index of it"), "{e}");
    let e = err(&["name.x=1"]);
    assert!(e.contains("`name` is a single value, not a mapping"), "{e}");
    let e = err(&["seeds"]);
    assert!(e.contains("expected `path=value`"), "{e}");
}

#[test]
fn an_unknown_key_added_by_an_override_is_refused_by_the_spec_and_names_the_override() {
    let e = err(&["defaults.task_stepz=5"]);
    assert!(e.starts_with("override 1 'defaults.task_stepz=5': "), "{e}");
    assert!(e.contains("task_stepz"), "{e}");
}

#[test]
fn an_error_elsewhere_keeps_its_line_and_column_in_the_file() {
    // the file's own error (a duplicate method... here: task_steps 0 on line 7), after an
    // override that inserted a line above it and one that lengthened line 3
    let bad = FILE.replace("task_steps: 5", "task_steps: 0");
    let plain = Pipeline::parse("t.yaml", &bad).unwrap_err().to_string();
    let args = ["seeds=[1, 2, 3, 4, 5, 6]".to_string(), "defaults.babble_steps=4".to_string()];
    let over = Pipeline::parse_with("t.yaml", &bad, &args).unwrap_err().to_string();
    assert!(plain.starts_with("t.yaml:7:"), "{plain}");
    assert_eq!(over, plain);
}

#[test]
fn a_report_quotes_the_text_with_its_overrides_named() {
    let p = with(&["seeds=[1, 2]"]).unwrap();
    let quoted = p.source.quoted("t.yaml");
    assert!(quoted.starts_with("# t.yaml with the command-line overrides seeds=[1, 2]"), "{quoted}");
    assert!(quoted.contains("seeds: [1,2]") || quoted.contains("seeds: [1, 2]"), "{quoted}");
}
