//! The toy learner `toy_max`: no babbling; keeps the largest `lr · task · draw` seen.

/// This toy learner's code.
pub const COMPONENT: crate::fingerprint::Component =
    crate::fingerprint::Component { name: "toy/max", sources: &[file!()], crates: &[] };

/// The agent value before any task.
pub fn init() -> f64 {
    0.0
}

/// The agent value after training task `task` on `draws`.
pub fn train(value: f64, lr: f64, task: usize, draws: &[f64]) -> f64 {
    draws.iter().fold(value, |v, d| v.max(lr * task as f64 * d))
}
