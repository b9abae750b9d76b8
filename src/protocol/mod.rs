//! One continual-RL run: babbling, training task by task, greedy evaluation after each task,
//! and the measures `P[m][n]`, P and F of the paper (section 2.4).
//!
//! The seam to the pipeline engine is [`StageRunner`]: the engine knows stage kinds, keys and
//! the cache; the runner knows what a stage computes. Parameters cross the seam as a
//! [`ParamMap`] (name → JSON value) so the engine can hash, diff and print them without
//! knowing the typed configs of `bench` and `learn`.

mod error;
pub mod logs;
mod measures;
mod paper_stages;
pub mod run;
mod runner;
mod stage;
mod stage_params;
mod stages;

pub use error::ProtocolError;
pub use measures::PerformanceMatrix;
pub use paper_stages::{COMPONENT, GYMNASIUM, MEASURES, PaperStages, is_gymnasium};
pub use stages::{CurvePoint, CurvePoints, agent_digest, curve_eval_seed, EvalSummary, TrainSummary, components as stage_components, read_images};
pub use runner::StageRunner;
pub use stage::{ParamMap, StageError, StageInput, StageKind, from_json, to_json};
pub use stage_params::{BabbleParams, CurveParams, EvalParams, InitParams, Method, Place, ReferenceParams, ReferencePolicy, ScoreParams, StageParams, TrainParams, Truncation};
