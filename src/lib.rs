//! arlpipe: declarative pipelines for continual reinforcement learning experiments.
//!
//! Data flows one way: `pipeline` reads a spec, builds the stage graph, asks its
//! store what is cached and runs the missing stages; a stage calls `protocol`, which drives
//! `bench` envs (built on `sim`) and `learn` agents; `report` reads only the store.
#![warn(missing_docs)]

pub mod bench;
pub mod docs;
pub mod fingerprint;
pub mod gym;
pub mod learn;
pub mod pipeline;
pub mod protocol;
pub mod report;
pub mod rng;
pub mod sim;
