//! The toy learner `toy_sum`: babbles, then adds `lr · task · mean(draws)` per task.

/// This toy learner's code.
pub const COMPONENT: crate::fingerprint::Component =
    crate::fingerprint::Component { name: "toy/sum", sources: &[file!()], crates: &[] };

/// The agent value after babbling on `data`.
pub fn init(lr: f64, data: &[f64]) -> f64 {
    if data.is_empty() { 0.0 } else { lr * data.iter().sum::<f64>() / data.len() as f64 }
}

/// The agent value after training task `task` on `draws`.
pub fn train(value: f64, lr: f64, task: usize, draws: &[f64]) -> f64 {
    let mean = if draws.is_empty() { 0.0 } else { draws.iter().sum::<f64>() / draws.len() as f64 };
    value + lr * task as f64 * mean
}
