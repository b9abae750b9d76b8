//! The parameters of the benchmarks and methods with their documentation: `build.rs` reads
//! the doc comment of every field of `DqnConfig`, `ArlConfig` and `BenchConfig`, so
//! `arlpipe list` prints the text written beside the code, and nobody has to read the source
//! to write a pipeline.

include!(concat!(env!("OUT_DIR"), "/param_docs.rs"));

/// The documented parameters of config `name` (`DqnConfig`, `ArlConfig`, `BenchConfig`):
/// (parameter as written in YAML, its doc comment), in declaration order.
pub fn params_of(name: &str) -> Vec<(&'static str, &'static str)> {
    PARAM_DOCS.iter().filter(|(c, _, _)| *c == name).map(|(_, p, d)| (*p, *d)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_parameter_of_every_config_is_documented() {
        let configs: [(&str, serde_json::Value); 3] = [
            ("DqnConfig", serde_json::to_value(crate::learn::DqnConfig::default()).unwrap()),
            ("ArlConfig", serde_json::to_value(crate::learn::ArlConfig::default()).unwrap()),
            ("BenchConfig", serde_json::to_value(crate::bench::BenchConfig::default()).unwrap()),
        ];
        for (name, value) in configs {
            let docs = params_of(name);
            let fields: Vec<&String> = value.as_object().unwrap().keys().collect();
            for f in &fields {
                let doc = docs.iter().find(|(p, _)| p == f).map(|(_, d)| *d);
                assert!(doc.is_some_and(|d| !d.is_empty()), "{name}.{f} has no doc comment for `arlpipe list`");
            }
            // A field may be left out of the serialized config at its default (so adding it
            // keeps older stages' records); its doc comment must say so.
            let omitted: Vec<&(&str, &str)> = docs.iter().filter(|(p, _)| !fields.iter().any(|f| f == p)).collect();
            assert!(
                omitted.iter().all(|(_, d)| d.contains("Left out of a stage's parameters at its default")),
                "{name}: docs of fields that do not serialize: {omitted:?}"
            );
        }
    }
}
