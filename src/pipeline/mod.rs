//! The pipeline engine: YAML specs with grids (`spec`), the stage DAG (`graph`), blake3 stage
//! keys (`key`), the content-addressed cache (`store`, with per-key `lease`s), what a run
//! would do (`plan`), executors (`exec`) and a whole run from file to reports (`run`).
//!
//! ```text
//! Pipeline::load(file) → Graph::build(pipeline, registry, fingerprints)
//!   → plan::classify(graph, store)   cached / to run (StaleReason) / running
//!   → Executor::execute(job)         computes the stages to run, publishing each
//! ```

pub mod accept;
pub mod calibrate;
pub mod compare;
mod ending;
mod error;
pub mod exec;
mod gather;
mod gc;
mod graph;
mod key;
mod method_point;
pub mod lease;
mod overrides;
mod plan;
mod position;
mod profile;
mod registry;
mod reports;
mod runs;
pub mod run;
mod spec;
mod status;
mod store;
mod toy;
mod yaml_errors;

pub use error::PipelineError;
pub use gather::gather;
pub use gc::{GcEntry, GcPlan, apply_gc, plan_gc};
pub use graph::{Chain, Graph, ScoreRef, Stage, config_tag, matches_run_id, matches_stage, plain_run_id};
pub use status::{Status, StatusCounts, status};
pub use key::{FINGERPRINT_OVERRIDE_ENV, Fingerprints, InputRef, KEY_FORMAT, KeyRecord, StageKey, StaleReason, StreamKey, compare};
pub use overrides::{Edited, Override, parse_overrides};
pub use lease::{Acquire, Lease, LeaseInfo};
pub use plan::{CacheIndex, PlanOptions, StageState, classify};
pub use profile::Profile;
pub use registry::{Registry, all_components, default_registry};
pub use runs::{PipelineRecord, record_run, recorded_pipelines};
pub use run::{Loaded, Planned, Quiet, RunEvents, RunOptions, RunSummary, Session, Where, WrittenReports};
pub use reports::{REPORTED_COMPONENTS, render_reports, report_dir};
pub use spec::{Defaults, Loc, MethodPoint, Pipeline, REPORT_AXES, REPORT_KINDS, ReportInput, ReportSpec, show_value};
pub use store::{Accepted, DISK_FULL_ENV, FailureRecord, Manifest, OutputDigest, Presence, Store, Timing, digest_dir};
pub use toy::{COMPONENT as TOY_COMPONENT, METHOD_COMPONENTS as TOY_METHOD_COMPONENTS, TOY_LOG_ENV, TOY_PERTURB_ENV, ToyRunner};

/// Lease operations for executors outside this module (cluster workers).
pub mod leases {
    pub use super::lease::{acquire, holder, lease_path, touch};
}
