//! The integration tests across the crates, in one test binary (one link, and the generic code
//! they share is compiled once): the differential conformance of the `f32` and `I16F16` cores
//! against the `f64` reference, edge cases, properties, the bad-input contract, and the corridor learned by both scalars.

mod common;
mod conformance;
mod corridor;
mod edge_cases;
mod fixed_conformance;
mod properties;
mod robustness;
mod soak;
