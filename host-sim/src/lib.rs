//! # host-sim
//!
//! The host side of falcon: runs the minefield navigation experiments of Tan, Lu & Xiao (2008)
//! with the agents of `falcon-core`, and reports learning curves as tables, JSON, CSV and charts.
//!
//! The modules, from the bottom up (each imports only modules above it in this list):
//!
//! - [`error`]: the one-line error of every fallible operation;
//! - [`learner`]: the [`Learner`](learner::Learner) trait the runner drives, and its counters;
//! - [`task`]: the tasks (the minefield and Gymnasium's control tasks) and what the runner
//!   needs of them beyond `falcon_tasks::env::Env`;
//! - [`agents`]: the agent kinds, number types and agent spec, and the capacity menu
//!   ([`agents::instantiate`]) that turns a runtime scalar and capacity into the generic types;
//! - [`options`]: the reward setting and the open options (`docs/algorithm.md` §9) as the command line names
//!   them, and the parameters they make;
//! - [`plot`]: SVG and PNG line charts, in pure Rust;
//! - [`falcon`]: the TD-FALCON and R-FALCON wrappers that `run` trains and `eval` and `inspect`
//!   load;
//! - [`baselines`]: BP-Q, direct NDP and tabular Q-learning behind the same trait;
//! - [`experiment`]: the protocol (independent seeded runs in parallel, 200-trial blocks);
//! - [`report`]: the block table, JSON and CSV documents, learning-curve charts;
//! - [`mod@file`]: files written atomically, devices and pipes in place;
//! - [`persist`]: snapshot files of trained agents, greedy evaluation, their description;
//! - [`sweep`]: the rows and table of the capacity sweep;
//! - [`mod@bench`]: the core's step against the `f64` reference (`falcon-reference`) and a
//!   roofline;
//! - [`paper`]: the report of every agent in both reward settings beside the paper's claims;
//! - [`gym`]: the protocols, targets and report of Gymnasium's tasks (`tasks`);
//! - [`cli`]: the command line, one module per subcommand.
//!
//! The command-line program (`cargo run --release -p host-sim -- --help`) wraps these.

pub mod agents;
pub mod baselines;
pub mod bench;
pub mod cli;
pub mod error;
pub mod experiment;
pub mod falcon;
pub mod file;
pub mod gym;
pub mod learner;
pub mod options;
pub mod paper;
pub mod persist;
pub mod plot;
pub mod report;
pub mod sweep;
pub mod task;
