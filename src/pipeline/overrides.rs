//! Command-line overrides of a pipeline file (`methods.arl.params.chi=0.2 seeds=[1,2]`, as
//! in Hydra): each is a dotted path into the YAML document and a value read as YAML. They
//! are applied to the file's text before it is parsed, so every check of `spec.rs` applies
//! to them as to the file, and a pipeline with overrides keys its stages exactly as the same
//! configuration written in a file would.
//!
//! An override replaces the value at its path (a mapping key, or an index into a sequence)
//! with the value's flow form, or adds the path's last key to a mapping that lacks it. The
//! edits are remembered: an error located in an override's text names the override
//! (`override 2 'methods.arl.params.chi=abc': …`), one located elsewhere is moved back to
//! its line and column in the file.

use super::PipelineError;
use granit_parser::{Event, Parser, StructureStyle};

/// One `path=value` argument.
#[derive(Debug, Clone, PartialEq)]
pub struct Override {
    /// 1-based position among the overrides, for messages.
    pub index: usize,
    /// The argument as given.
    pub text: String,
    /// The dotted path, split.
    pub path: Vec<String>,
    /// The value's text (YAML).
    pub value: String,
}

impl Override {
    /// Reads argument `text`, the `index`-th override (1-based).
    pub fn parse(index: usize, text: &str) -> Result<Override, PipelineError> {
        let bad = |message: String| PipelineError::Override { index, text: text.to_string(), message };
        let Some((path, value)) = text.split_once('=') else {
            return Err(bad("expected `path=value`, such as `defaults.task_steps=500` or `seeds=[1, 2]`".into()));
        };
        let path: Vec<String> = path.trim().split('.').map(|s| s.trim().to_string()).collect();
        if path.iter().any(String::is_empty) {
            return Err(bad("the path must be keys separated by dots, such as `methods.arl.params.chi`".into()));
        }
        Ok(Override { index, text: text.to_string(), path, value: value.to_string() })
    }

    fn error(&self, message: impl Into<String>) -> PipelineError {
        PipelineError::Override { index: self.index, text: self.text.clone(), message: message.into() }
    }
}

/// Reads the override arguments in order.
pub fn parse_overrides(args: &[String]) -> Result<Vec<Override>, PipelineError> {
    args.iter().enumerate().map(|(i, a)| Override::parse(i + 1, a)).collect()
}

/// A stretch of the edited text that one override wrote.
#[derive(Debug, Clone, PartialEq)]
struct Splice {
    /// Byte range in the edited text.
    start: usize,
    end: usize,
    /// Bytes of the original text it replaced.
    replaced: usize,
    /// The override (index into `Edited::overrides`).
    by: usize,
}

/// A pipeline text with overrides applied, and how to move an error back to where it was
/// written.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Edited {
    /// The original text.
    original: String,
    /// The text with every override applied (what is parsed).
    pub text: String,
    /// The overrides, in order.
    pub overrides: Vec<Override>,
    /// Disjoint, in text order.
    splices: Vec<Splice>,
}

/// A node of the document: its byte range and what it holds.
struct Node {
    start: usize,
    end: usize,
    flow: bool,
    body: Body,
}

enum Body {
    Scalar,
    Seq(Vec<Node>),
    /// Key nodes (scalars: their text) and values.
    Map(Vec<(String, Node, Node)>),
}

/// Reads the first document of `text` into nodes; `None` when it is not YAML (the spec's
/// parser then says why, with its location).
fn document(text: &str) -> Option<Node> {
    // comments and anchors are presentation, not nodes
    let mut events = Parser::new_from_str(text)
        .filter(|r| !matches!(r, Ok((Event::Comment { .. } | Event::Anchor { .. }, _))))
        .map(|r| r.ok());
    loop {
        match events.next()?? {
            (Event::StreamStart { .. }, _) | (Event::DocumentStart { .. }, _) => continue,
            (event, span) => return node(event, span, &mut events),
        }
    }
}

fn node<'a>(
    event: Event<'a>,
    span: granit_parser::Span,
    events: &mut impl Iterator<Item = Option<(Event<'a>, granit_parser::Span)>>,
) -> Option<Node> {
    let start = span.start.byte_offset()?;
    match event {
        Event::Scalar { .. } | Event::Alias { .. } => Some(Node { start, end: span.end.byte_offset()?, flow: true, body: Body::Scalar }),
        Event::SequenceStart { style, .. } => {
            let mut items = Vec::new();
            loop {
                let (e, s) = events.next()??;
                if matches!(e, Event::SequenceEnd { .. }) {
                    let end = collection_end(style, s, items.last().map(|n: &Node| n.end), start)?;
                    return Some(Node { start, end, flow: style == StructureStyle::Flow, body: Body::Seq(items) });
                }
                items.push(node(e, s, events)?);
            }
        }
        Event::MappingStart { style, .. } => {
            let mut entries = Vec::new();
            loop {
                let (e, s) = events.next()??;
                if matches!(e, Event::MappingEnd { .. }) {
                    let end = collection_end(style, s, entries.last().map(|(_, _, v): &(String, Node, Node)| v.end), start)?;
                    return Some(Node { start, end, flow: style == StructureStyle::Flow, body: Body::Map(entries) });
                }
                let key = match &e {
                    Event::Scalar { value, .. } => value.to_string(),
                    _ => String::new(),
                };
                let key_node = node(e, s, events)?;
                let (e, s) = events.next()??;
                let value = node(e, s, events)?;
                entries.push((key, key_node, value));
            }
        }
        _ => None,
    }
}

/// Where a collection ends: a flow one after its closing bracket, a block one after its last
/// item (the parser ends a block at the next token, which may be lines further on).
fn collection_end(style: StructureStyle, end: granit_parser::Span, last: Option<usize>, start: usize) -> Option<usize> {
    match style {
        StructureStyle::Flow => end.end.byte_offset(),
        _ => Some(last.unwrap_or(start)),
    }
}

/// The value's text as spliced into the document: a number, boolean or null as written (so
/// `5e2` stays `5e2`), anything else in flow form (a string quoted, so `a: b` or `#` in it
/// mean what they mean alone).
fn flow_text(o: &Override) -> Result<String, PipelineError> {
    let value: serde_json::Value = serde_saphyr::from_str(&o.value).map_err(|e| {
        let msg = e.without_snippet().to_string();
        o.error(format!("the value is not YAML: {}", msg.lines().next().unwrap_or_default()))
    })?;
    Ok(match &value {
        serde_json::Value::Number(_) | serde_json::Value::Bool(_) => o.value.trim().to_string(),
        serde_json::Value::Null => "null".to_string(),
        other => serde_json::to_string(other).unwrap_or_default(),
    })
}

/// The keys of a mapping, for messages.
fn keys(entries: &[(String, Node, Node)]) -> String {
    if entries.is_empty() {
        return "none".into();
    }
    entries.iter().map(|(k, _, _)| k.as_str()).collect::<Vec<_>>().join(", ")
}

/// The column (0-based, bytes) of byte `at` of `text`.
fn column_of(text: &str, at: usize) -> usize {
    at - text[..at].rfind('\n').map(|n| n + 1).unwrap_or(0)
}

impl Edited {
    /// `text` as it is, without overrides.
    pub fn plain(text: &str) -> Edited {
        Edited { original: text.to_string(), text: text.to_string(), overrides: Vec::new(), splices: Vec::new() }
    }

    /// The text as a report quotes it: with overrides, a first comment line names them.
    pub fn quoted(&self, file: &str) -> String {
        if self.overrides.is_empty() {
            return self.text.clone();
        }
        let args: Vec<&str> = self.overrides.iter().map(|o| o.text.as_str()).collect();
        format!("# {file} with the command-line overrides {} (applied below)\n{}", args.join(" "), self.text)
    }

    /// `text` with `overrides` applied in order; `file` names it in errors.
    pub fn apply(file: &str, text: &str, overrides: Vec<Override>) -> Result<Edited, PipelineError> {
        if overrides.is_empty() {
            return Ok(Edited::plain(text));
        }
        let mut ed = Edited { original: text.to_string(), text: text.to_string(), overrides: Vec::new(), splices: Vec::new() };
        for (n, o) in overrides.iter().enumerate() {
            let Some(root) = document(&ed.text) else {
                // not YAML: the YAML reader says where (the text before this override)
                if let Err(e) = serde_saphyr::from_str::<serde::de::IgnoredAny>(&ed.text) {
                    return Err(ed.relocate(super::position::yaml_error(file, &ed.text, &e)));
                }
                return Err(o.error("the document cannot be read as YAML"));
            };
            let value = flow_text(o)?;
            let (start, end, new) = ed.locate(&root, o, &value)?;
            ed.splice(start, end, new, n);
        }
        ed.overrides = overrides;
        Ok(ed)
    }

    /// The byte range of `ed.text` the override replaces, and its new text.
    fn locate(&self, root: &Node, o: &Override, value: &str) -> Result<(usize, usize, String), PipelineError> {
        let mut at = root;
        let mut here = String::from("the document");
        for (depth, seg) in o.path.iter().enumerate() {
            let last = depth + 1 == o.path.len();
            let named = o.path[..=depth].join(".");
            match &at.body {
                Body::Map(entries) => match entries.iter().find(|(k, _, _)| k == seg) {
                    // replace from the key's end: `key: VALUE` (a block value may start lines
                    // further on, where a flow value could not stand)
                    Some((_, key, v)) if last => return Ok((key.end, v.end, format!(": {value}"))),
                    Some((_, _, v)) => at = v,
                    None if last => {
                        return Ok(if at.flow {
                            let close = at.end - 1;
                            let sep = if entries.is_empty() { "" } else { ", " };
                            (close, close, format!("{sep}{seg}: {value}"))
                        } else {
                            let indent = entries.first().map(|(_, k, _)| column_of(&self.text, k.start)).unwrap_or(0);
                            (at.end, at.end, format!("\n{}{seg}: {value}", " ".repeat(indent)))
                        });
                    }
                    None => {
                        return Err(o.error(format!(
                            "{here} has no key `{seg}` (its keys: {}); an override adds only the last key of its path: give `{named}` whole, e.g. `{named}={{…}}`",
                            keys(entries)
                        )));
                    }
                },
                Body::Seq(items) => {
                    let Some(item) = seg.parse::<usize>().ok().and_then(|i| items.get(i)) else {
                        return Err(o.error(format!(
                            "{here} is a list of {} item(s): `{seg}` is not an index of it (0 to {}); to replace the whole list, give it as `{}=[…]`",
                            items.len(),
                            items.len().saturating_sub(1),
                            o.path[..depth].join(".")
                        )));
                    };
                    if last {
                        return Ok((item.start, item.end, value.to_string()));
                    }
                    at = item;
                }
                Body::Scalar => {
                    return Err(o.error(format!("{here} is a single value, not a mapping: it has no key `{seg}`")));
                }
            }
            here = format!("`{named}`");
        }
        Err(o.error("the path is empty"))
    }

    /// Replaces bytes `start..end` of the text with `new`, written by override `by`. Nodes
    /// nest, so an earlier splice is before, after, inside or around this one.
    fn splice(&mut self, start: usize, end: usize, new: String, by: usize) {
        let delta = new.len() as isize - (end - start) as isize;
        let moved = |x: usize| (x as isize + delta) as usize;
        let mut this = Some(Splice { start, end: start + new.len(), replaced: end - start, by });
        let mut kept = Vec::new();
        for s in std::mem::take(&mut self.splices) {
            if end > start && s.start >= start && s.end <= end {
                // inside this one's range: this one now wrote it all
                if let Some(t) = &mut this {
                    t.replaced = t.replaced - (s.end - s.start) + s.replaced;
                }
            } else if s.end <= start {
                kept.push(s);
            } else if s.start >= end {
                kept.push(Splice { start: moved(s.start), end: moved(s.end), ..s });
            } else {
                // this one inside an earlier one's range: that range grows, and is
                // attributed to this override, the last to write there
                kept.push(Splice { end: moved(s.end), by, ..s });
                this = None;
            }
        }
        self.text.replace_range(start..end, &new);
        kept.extend(this);
        kept.sort_by_key(|s| s.start);
        self.splices = kept;
    }

    /// `err` as the user wrote what it points at: an error located in an override's text
    /// names the override; one located elsewhere gets its line and column in the file.
    pub fn relocate(&self, err: PipelineError) -> PipelineError {
        let PipelineError::Spec { file, line, column, message } = err else { return err };
        if self.splices.is_empty() || line == 0 {
            return PipelineError::Spec { file, line, column, message };
        }
        let Some(at) = byte_at(&self.text, line, column) else { return PipelineError::Spec { file, line, column, message } };
        let mut shift: isize = 0;
        for s in &self.splices {
            if at >= s.start && at < s.end {
                let o = &self.overrides[s.by];
                return o.error(message);
            }
            if s.end <= at {
                shift += (s.end - s.start) as isize - s.replaced as isize;
            }
        }
        let orig = ((at as isize - shift).max(0) as usize).min(self.original.len());
        let (line, column) = line_col(&self.original, orig);
        PipelineError::Spec { file, line, column, message }
    }
}

/// The byte offset of 1-based `line`, 1-based character `column` of `text`.
fn byte_at(text: &str, line: u64, column: u64) -> Option<usize> {
    let mut start = 0;
    for _ in 1..line {
        start += text[start..].find('\n')? + 1;
    }
    let rest = &text[start..];
    let col = column.saturating_sub(1) as usize;
    Some(start + rest.char_indices().nth(col).map(|(i, _)| i).unwrap_or(rest.len()))
}

/// The 1-based line and character column of byte `at` of `text`.
fn line_col(text: &str, at: usize) -> (u64, u64) {
    let mut at = at.min(text.len());
    while !text.is_char_boundary(at) {
        at -= 1;
    }
    let before = &text[..at];
    let line = before.matches('\n').count() as u64 + 1;
    let col = before[before.rfind('\n').map(|n| n + 1).unwrap_or(0)..].chars().count() as u64 + 1;
    (line, col)
}
