//! Executors: what computes the stages a plan marks "to run". [`Executor`] is the seam: the
//! local one ([`LocalExecutor`]) runs stages on this machine's cores; the Slurm one
//! ([`SlurmExecutor`]) submits `arlpipe worker` job arrays. Both publish through
//! [`compute_stage`], so every stage's outputs, manifest and rng are the same wherever it ran.

pub mod estimate;
mod job;
mod local;
pub mod schedule;
pub mod slurm;

pub use local::{Interrupt, Interrupted, LocalExecutor};
pub use slurm::SlurmExecutor;
pub use job::{Executor, Job, Leased, Outcome, RunReport, Spent, compute_leased, compute_stage, run_stage};
