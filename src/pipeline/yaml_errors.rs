//! The YAML reader's type errors in the project's words. serde-saphyr reads a scalar as the
//! type its field asks for and says only `invalid u64` or `expected sequence start`, or, for
//! a key given twice, tells the user to configure its `DuplicateKeyPolicy`. This says which
//! key, what it takes with an example, and what the file holds there, at the same place:
//! `task_steps: expected a whole number ≥ 1 such as 5000, found -500`.

use serde_saphyr::Error;

/// What a key takes, with an example: (key, whole-number expectation, list example, mapping
/// example). A key missing here gets a message from its type alone.
const KEYS: &[(&str, &str, &str, &str)] = &[
    ("tasks", "a whole number ≥ 1 such as 4", "", ""),
    ("task_steps", "a whole number ≥ 1 such as 5000", "", ""),
    ("eval_episodes", "a whole number ≥ 1 such as 25", "", ""),
    ("babble_steps", "a whole number ≥ 1 such as 10000", "", ""),
    ("eval_every", "a whole number ≥ 1 such as 1000", "", ""),
    ("seeds", "a whole number ≥ 0 such as 1 (each seed)", "[1, 2]", ""),
    ("cpus", "a whole number ≥ 1 such as 4", "", ""),
    ("retries", "a whole number ≥ 0 such as 1", "", ""),
    ("throttle", "a whole number ≥ 1 such as 50", "", ""),
    ("benchmarks", "", "[po, lf]", ""),
    ("zip", "", "[[lr, K]]", ""),
    ("exclude", "", "[{lr: 0.1}]", ""),
    ("extra", "", "[\"--qos=long\"]", ""),
    ("reports", "", "[{kind: summary_table}]", ""),
    ("defaults", "", "", "{tasks: 4, task_steps: 5000}"),
    ("methods", "", "", "{arl: {kind: arl}}"),
    ("bench", "", "", "{po: {supersample: 2}}"),
    ("params", "", "", "{chi: 0.2}"),
    ("grid", "", "", "{chi: [0.1, 0.2]}"),
    ("slurm", "", "", "{partition: cpu, time: \"01:00:00\"}"),
];

/// The project's message for a serde-saphyr error at 1-based `line`, `column` of `text`, or
/// `None` to keep the reader's own.
pub(super) fn describe(e: &Error, text: &str, line: u64, column: u64) -> Option<String> {
    let (key, found) = context(text, line, column);
    let entry = KEYS.iter().find(|(k, ..)| *k == key);
    let found = if found.is_empty() { "nothing".to_string() } else { found };
    match e.without_snippet() {
        Error::InvalidScalar { ty, .. } => {
            let expected = match entry.map(|e| e.1).filter(|s| !s.is_empty()) {
                Some(x) => x.to_string(),
                None => by_type(ty),
            };
            Some(format!("{}expected {expected}, found {found}", label(&key)))
        }
        Error::Unexpected { expected, .. } if *expected == "sequence start" => {
            let example = entry.map(|e| e.2).filter(|s| !s.is_empty()).map(str::to_string).unwrap_or_else(|| format!("[{found}]"));
            Some(format!("{}expected a list such as {example}, found {found}", label(&key)))
        }
        Error::Unexpected { expected, .. } if *expected == "mapping start" => {
            let example = entry.map(|e| e.3).filter(|s| !s.is_empty()).unwrap_or("{name: value}");
            Some(format!("{}expected a mapping such as {example}, found {found}", label(&key)))
        }
        Error::DuplicateMappingKey { key: dup, .. } => {
            let k = dup.clone().unwrap_or(key);
            Some(format!("`{k}` is given twice in the same mapping: give each key once (the second would silently replace the first)"))
        }
        _ => None,
    }
}

fn label(key: &str) -> String {
    if key.is_empty() { String::new() } else { format!("{key}: ") }
}

fn by_type(ty: &str) -> String {
    match ty {
        "u8" | "u16" | "u32" | "u64" | "u128" | "usize" => "a whole number ≥ 0 such as 1".into(),
        "i8" | "i16" | "i32" | "i64" | "i128" | "isize" => "a whole number such as -1".into(),
        "f32" | "f64" => "a number such as 0.5".into(),
        "bool" => "true or false".into(),
        other => format!("a value of type {other}"),
    }
}

/// The key whose value is at `line`:`column` (for an item of a list, the list's key) and the
/// value's text as written there.
fn context(text: &str, line: u64, column: u64) -> (String, String) {
    let lines: Vec<&str> = text.lines().collect();
    let Some(here) = lines.get(line.saturating_sub(1) as usize) else { return (String::new(), String::new()) };
    let split = here.char_indices().nth(column.saturating_sub(1) as usize).map(|(i, _)| i).unwrap_or(here.len());
    let (before, rest) = here.split_at(split);
    let in_flow = before.contains('[') || before.contains('{');
    let mut found = rest.split(" #").next().unwrap_or("");
    if in_flow || rest.starts_with('[') || rest.starts_with('{') {
        found = flow_token(found);
    }
    (key_before(before, &lines[..line.saturating_sub(1) as usize]), found.trim().to_string())
}

/// A value in flow context: up to its comma or closing bracket (a whole bracketed value when
/// it opens one).
fn flow_token(s: &str) -> &str {
    let mut depth = 0i32;
    for (i, c) in s.char_indices() {
        match c {
            '[' | '{' => depth += 1,
            ']' | '}' if depth > 0 => {
                depth -= 1;
                if depth == 0 {
                    return &s[..=i];
                }
            }
            ']' | '}' | ',' if depth == 0 => return &s[..i],
            _ => {}
        }
    }
    s
}

/// The key a value belongs to, from the text before it on its line (`key: `, `{a: 1, key: `,
/// `key: [1, `) or, for a block list item (`- `), from the line above that opens the list.
fn key_before(before: &str, above: &[&str]) -> String {
    let t = before.trim_end();
    if let Some(stripped) = t.strip_suffix(':') {
        return last_word(stripped);
    }
    // an item of a flow list: the key before its opening bracket
    if let Some(open) = t.rfind('[')
        && t[open..].matches(']').count() == 0
    {
        return key_before(&t[..open], above);
    }
    if t.trim_start() == "-" || t.ends_with('-') {
        let indent = before.len() - before.trim_start().len();
        for l in above.iter().rev() {
            let li = l.len() - l.trim_start().len();
            if li <= indent && l.trim_end().ends_with(':') {
                return last_word(l.trim_end().trim_end_matches(':'));
            }
        }
    }
    String::new()
}

fn last_word(s: &str) -> String {
    s.rsplit(|c: char| c.is_whitespace() || c == '{' || c == ',').next().unwrap_or("").trim().to_string()
}
