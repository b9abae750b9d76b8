//! The stage kinds of the paper's runner ([`PaperStages`](super::PaperStages)), one file each,
//! each keyed by its own file beside what they share (`files.rs`, the episode loops of
//! `run.rs`, the logs): editing how an eval stage works re-runs eval stages only, and a new
//! stage kind re-keys none of the others. This file only declares them.

mod babble;
mod curve;
mod eval;
mod files;
mod init;
mod reference;
mod score;
mod train;

pub(crate) use babble::babble;
pub use curve::{CurvePoint, CurvePoints, agent_digest, eval_seed as curve_eval_seed};
pub(crate) use curve::curve;
pub(crate) use eval::eval;
pub use files::{EvalSummary, TrainSummary, read_images};
pub(crate) use init::init;
pub(crate) use reference::reference;
pub(crate) use score::score;
pub(crate) use train::train;

/// The code of each stage kind alone, by kind.
pub mod components {
    pub use super::babble::COMPONENT as BABBLE;
    pub use super::curve::COMPONENT as CURVE;
    pub use super::eval::COMPONENT as EVAL;
    pub use super::init::COMPONENT as INIT;
    pub use super::reference::COMPONENT as REFERENCE;
    pub use super::score::COMPONENT as SCORE;
    pub use super::train::COMPONENT as TRAIN;
}
