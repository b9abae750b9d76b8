//! Profiles: a named set of method and benchmark parameters that one line of a pipeline,
//! `profile: as-run`, lays over the whole pipeline. The reason they exist is auditing a
//! paper: "as the paper states" against "as its code ran" is the same pipeline with and
//! without `profile: as-run`, and nothing else differs.
//!
//! A profile file (`pipelines/profiles/<name>.yaml`, built into the binary, or any file a
//! pipeline names by a path ending in `.yaml`, relative to the pipeline's folder):
//!
//! ```yaml
//! about: one line saying what the profile is
//! methods:                 # by method kind: set on every method of that kind
//!   arl: {gamma: 0.1}
//! methods_on:              # by benchmark, then kind: set on that kind's methods on that
//!   lf: {ddqn: {lr: 0.001}} # benchmark only (after `methods:`)
//! bench:                   # by benchmark: set on that benchmark wherever the pipeline runs it
//!   po: {lost_sight_reward: 0.0}
//! defaults: {eval_episodes: 10, truncation: terminal}   # the protocol's, for every stage
//! ```
//!
//! A profile's values are applied last: they replace a pipeline's own `params:` and `bench:`
//! values (that is what makes it one line), and a grid axis that a profile sets is an error,
//! since the profile would flatten the grid. Every value still lands in the stages'
//! parameters, so keys, `plan` and `why` see it like any other parameter.

use super::PipelineError;
use super::method_point::MethodPoint;
use super::position::Loc;
use crate::protocol::{ParamMap, Truncation};
use serde::Deserialize;
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::Path;

/// The profiles built into the binary: name and YAML text.
pub const BUILT_IN: &[(&str, &str)] = &[("as-run", include_str!("../../pipelines/profiles/as-run.yaml"))];

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawProfile {
    about: String,
    #[serde(default)]
    methods: BTreeMap<String, BTreeMap<String, Value>>,
    #[serde(default)]
    methods_on: BTreeMap<String, BTreeMap<String, BTreeMap<String, Value>>>,
    #[serde(default)]
    bench: BTreeMap<String, BTreeMap<String, Value>>,
    #[serde(default)]
    defaults: ProfileDefaults,
}

/// The protocol values a profile may set (the others, tasks and steps, are what a pipeline
/// is about, not how a paper ran it).
#[derive(Debug, Clone, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProfileDefaults {
    /// Greedy evaluation episodes E.
    pub eval_episodes: Option<u64>,
    /// `bootstrap` or `terminal` (see `Defaults::truncation`).
    #[serde(default, deserialize_with = "truncation_of")]
    pub truncation: Option<Truncation>,
}

/// A profile's `truncation:`, named as a pipeline names it.
fn truncation_of<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Option<Truncation>, D::Error> {
    let v: Option<String> = Option::deserialize(d)?;
    v.map(|v| Truncation::parse(&v).ok_or_else(|| serde::de::Error::custom(format!("`defaults.truncation` = `{v}`: {}", Truncation::VALUES)))).transpose()
}

/// A profile, read and checked.
#[derive(Debug, Clone, PartialEq)]
pub struct Profile {
    /// The name the pipeline gave (`as-run`, or the path).
    pub name: String,
    /// What the profile is, in one line.
    pub about: String,
    /// Parameters per method kind.
    pub methods: BTreeMap<String, ParamMap>,
    /// Parameters per benchmark and method kind, over `methods`.
    pub methods_on: BTreeMap<String, BTreeMap<String, ParamMap>>,
    /// Parameters per benchmark.
    pub bench: BTreeMap<String, ParamMap>,
    /// Protocol values.
    pub defaults: ProfileDefaults,
}

impl Profile {
    /// Finds the profile `name` as `file` (the pipeline) names it at `at`: a built-in name, or
    /// a path ending in `.yaml` relative to the pipeline's folder.
    pub fn find(file: &str, at: Loc, name: &str) -> Result<Profile, PipelineError> {
        let err = |m: String| PipelineError::Spec { file: file.to_string(), line: at.line, column: at.column, message: m };
        let (source, text) = if name.ends_with(".yaml") {
            let path = Path::new(file).parent().unwrap_or(Path::new(".")).join(name);
            let text = std::fs::read_to_string(&path).map_err(|e| err(format!("profile `{name}`: cannot read {}: {e}", path.display())))?;
            (path.display().to_string(), text)
        } else {
            let Some((_, text)) = BUILT_IN.iter().find(|(n, _)| *n == name) else {
                let names: Vec<&str> = BUILT_IN.iter().map(|(n, _)| *n).collect();
                return Err(err(format!("unknown profile `{name}` (built in: {}; or a path ending in .yaml)", names.join(", "))));
            };
            (format!("built-in profile {name}"), text.to_string())
        };
        let raw: RawProfile = serde_saphyr::from_str(&text).map_err(|e| {
            let at = e.location().map(|l| (l.line(), l.column())).unwrap_or_default();
            err(format!("profile `{name}` ({source}:{}:{}): {}", at.0, at.1, e.without_snippet()))
        })?;
        let to_map = |m: BTreeMap<String, BTreeMap<String, Value>>| -> BTreeMap<String, ParamMap> {
            m.into_iter().map(|(k, v)| (k, v.into_iter().collect())).collect()
        };
        if let Some(e) = raw.defaults.eval_episodes.filter(|e| !(1..=1_000_000).contains(e)) {
            return Err(err(format!("profile `{name}` ({source}): `defaults.eval_episodes` = {e} is out of range (valid: 1..=1000000)")));
        }
        let methods_on = raw.methods_on.into_iter().map(|(b, kinds)| (b, to_map(kinds))).collect();
        Ok(Profile {
            name: name.to_string(),
            about: raw.about,
            methods: to_map(raw.methods),
            methods_on,
            bench: to_map(raw.bench),
            defaults: raw.defaults,
        })
    }

    /// Lays the profile over a pipeline's method points and benchmark parameters (those of the
    /// benchmarks it runs); `at` is where the pipeline names the profile. The pipeline lays
    /// `defaults` over its own.
    pub fn apply(
        &self,
        file: &str,
        at: Loc,
        methods: &mut [MethodPoint],
        benchmarks: &[(String, Loc)],
        bench_params: &mut BTreeMap<String, (ParamMap, Loc)>,
    ) -> Result<(), PipelineError> {
        let flattens = |m: &MethodPoint, k: &str| PipelineError::Spec {
            file: file.to_string(),
            line: m.at.line,
            column: m.at.column,
            message: format!(
                "method `{}`: its grid varies `{k}`, which profile `{}` sets for every `{}` method; drop the axis or the profile",
                m.method, self.name, m.kind
            ),
        };
        for m in methods.iter_mut() {
            if let Some(params) = self.methods.get(&m.kind) {
                for (k, v) in params {
                    if m.grid.contains_key(k) {
                        return Err(flattens(m, k));
                    }
                    m.params.insert(k.clone(), v.clone());
                }
            }
            for (b, _) in benchmarks {
                let Some(params) = self.methods_on.get(b).and_then(|kinds| kinds.get(&m.kind)) else { continue };
                if let Some(k) = params.keys().find(|k| m.grid.contains_key(*k)) {
                    return Err(flattens(m, k));
                }
                m.on_bench.entry(b.clone()).or_default().extend(params.iter().map(|(k, v)| (k.clone(), v.clone())));
            }
        }
        for (b, _) in benchmarks {
            let Some(params) = self.bench.get(b) else { continue };
            let entry = bench_params.entry(b.clone()).or_insert_with(|| (ParamMap::new(), at));
            entry.0.extend(params.iter().map(|(k, v)| (k.clone(), v.clone())));
        }
        Ok(())
    }
}
