//! # host-sim
//!
//! The host side of falcon: runs the minefield navigation experiments of Tan, Lu & Xiao (2008)
//! with the agents of `falcon-core`, and reports learning curves as tables, JSON, CSV and charts.
//!
//! - [`agents`]: the five agents of the paper behind one trait, at a menu of capacities;
//! - [`experiment`]: the protocol (independent seeded runs in parallel, 200-trial blocks);
//! - [`report`]: the block table, JSON and CSV documents, learning-curve charts;
//! - [`mod@bench`]: the core's step against the reference and a roofline;
//! - [`compare`]: the core against the reference, in lockstep on the same trials;
//! - [`paper`]: every agent in both reward settings, with a Markdown report beside the paper's
//!   claims;
//! - [`persist`]: snapshots of trained agents (`run --save`, `eval`, `inspect`);
//! - [`plot`]: SVG and PNG line charts, in pure Rust;
//! - [`mod@reference`]: an independent `f64` implementation of FALCON written straight from the spec,
//!   the judge of the optimized core;
//! - [`sweep`]: the capacity sweep (success, nodes, evictions, drops from capacity 16 to
//!   unconstrained, both scalars) and the measurements behind the capacity policy.
//!
//! The command-line program (`cargo run --release -p host-sim -- --help`) wraps these.

pub mod agents;
pub mod baselines;
pub mod bench;
pub mod cli;
pub mod compare;
pub mod experiment;
pub mod paper;
pub mod persist;
pub mod plot;
pub mod reference;
pub mod report;
pub mod sweep;
