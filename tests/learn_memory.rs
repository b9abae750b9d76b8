//! `memory_bytes()` of ARL and DDQN+ER-M on each benchmark's observation size; prints the
//! table in docs/learners.md, "Memory" (`cargo test --release --test learn_memory -- --nocapture`).

use arlpipe::learn::{MethodConfig, make_agent};
use arlpipe::rng::rng_from_seed;
use serde_json::json;

#[test]
fn memory_table_buffers_scale_with_m_and_store_one_byte_per_value() {
    let sizes = [("LF 12×100×3", 3600usize, 5usize), ("PO/RP 20×20×3", 1200, 4)];
    let methods = [("ARL (K 324, C 2500)", "arl", json!({})), ("DDQN+ER-1000", "ddqn", json!({"M": 1000})), ("DDQN+ER-50000", "ddqn", json!({"M": 50000}))];
    println!("| method | {} | {} |", sizes[0].0, sizes[1].0);
    println!("|---|---:|---:|");
    for (label, kind, p) in &methods {
        let cfg = MethodConfig::from_parts(kind, p.as_object().unwrap()).unwrap();
        let row: Vec<usize> = sizes
            .iter()
            .map(|&(_, obs, na)| make_agent(&cfg, obs, na, &mut rng_from_seed(1)).unwrap().memory_bytes())
            .collect();
        println!("| {label} | {:.1} MB | {:.1} MB |", row[0] as f64 / 1e6, row[1] as f64 / 1e6);
        if *kind == "ddqn" {
            let m = p["M"].as_u64().unwrap() as usize;
            for (i, &(_, obs, _)) in sizes.iter().enumerate() {
                let buffer = m * 2 * obs;
                assert!(row[i] > buffer, "{label}: the buffer's u8 observations are counted");
                assert!(row[i] < buffer + buffer / 2 + 25_000_000, "{label}: one byte per value, not four");
            }
        }
    }
}
