//! Shared pieces of the falcon fuzz targets (see `fuzz_targets/` and the README's "Fuzzing"
//! section): input generators ([`inputs`], [`params`]), the invariants checked after every call
//! ([`invariants`]), the call-sequence drivers of `learn_sequence` ([`sequence`]), the
//! differential model of `fixed_vs_float` ([`diff`]) and the snapshot helpers of
//! `snapshot_decode` ([`snap`]).

pub mod diff;
pub mod inputs;
pub mod invariants;
pub mod params;
pub mod sequence;
pub mod snap;

/// The fixed-point scalar under test.
pub type Fixed = fixed::types::I16F16;

/// At most this many calls per input: longer inputs are cut, to keep executions fast.
pub const MAX_OPS: usize = 256;
