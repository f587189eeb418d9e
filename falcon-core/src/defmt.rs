//! `defmt::Format` for the public types that are generic over the scalar (feature `defmt`), for
//! firmware that logs with [defmt](https://defmt.ferrous-systems.com). The other public types
//! derive it where they are defined.
//!
//! Scalars are logged as `f32` (`Scalar::to_f32`), so a network prints the same numbers whatever
//! its number type. Networks and agents print a summary (node count, capacity, clock, counters),
//! not their templates: log a [`Category`] to see one node.
//!
//! Build check (never on the host, where defmt does not link):
//! `DEFMT_LOG=trace cargo build -p falcon-core --target thumbv7em-none-eabihf --features defmt,fixed`.

#![cfg(feature = "defmt")]

use ::defmt::{Format, Formatter, write};

use crate::category::Category;
use crate::field::Pattern;
use crate::network::{Choice, Falcon};
use crate::r_falcon::RFalcon;
use crate::scalar::Scalar;
use crate::td::{TdFalcon, TdUpdate};

/// A vector of scalars as `f32` values.
fn floats<S: Scalar, const N: usize>(values: &[S; N]) -> [f32; N] {
    values.map(S::to_f32)
}

impl<S: Scalar, const STATE: usize, const ACTION: usize> Format for Pattern<S, STATE, ACTION> {
    fn format(&self, f: Formatter<'_>) {
        write!(
            f,
            "Pattern {{ state: {}, action: {}, reward: {} }}",
            floats(self.state()),
            floats(self.action()),
            floats(self.reward())
        );
    }
}

impl<S: Scalar, const STATE: usize, const ACTION: usize> Format for Category<S, STATE, ACTION> {
    fn format(&self, f: Formatter<'_>) {
        write!(
            f,
            "Category {{ state: {}, action: {}, reward: {}, confidence: {=f32}, last_used: {=u32} }}",
            floats(self.state_template()),
            floats(self.action_template()),
            floats(self.reward_template()),
            self.confidence().to_f32(),
            self.last_used()
        );
    }
}

impl<S: Scalar> Format for Choice<S> {
    fn format(&self, f: Formatter<'_>) {
        write!(
            f,
            "Choice {{ winner: {}, value: {=f32} }}",
            self.winner,
            self.value.to_f32()
        );
    }
}

impl<S: Scalar, const STATE: usize, const ACTION: usize, const CAP: usize> Format
    for Falcon<S, STATE, ACTION, CAP>
{
    fn format(&self, f: Formatter<'_>) {
        write!(
            f,
            "Falcon {{ scalar: {=str}, nodes: {=usize}/{=usize}, clock: {=u32}, stats: {} }}",
            S::NAME,
            self.len(),
            CAP,
            self.clock(),
            self.stats()
        );
    }
}

impl<S: Scalar> Format for TdUpdate<S> {
    fn format(&self, f: Formatter<'_>) {
        write!(
            f,
            "TdUpdate {{ q_new: {=f32}, td_error: {=f32}, clamped: {=bool} }}",
            self.q_new.to_f32(),
            self.td_error.to_f32(),
            self.clamped
        );
    }
}

impl<S: Scalar, const STATE: usize, const ACTION: usize, const CAP: usize> Format
    for TdFalcon<S, STATE, ACTION, CAP>
{
    fn format(&self, f: Formatter<'_>) {
        write!(
            f,
            "TdFalcon {{ network: {}, epsilon: {=f32}, stats: {} }}",
            self.network(),
            self.epsilon(),
            self.stats()
        );
    }
}

impl<S: Scalar, const STATE: usize, const ACTION: usize, const CAP: usize> Format
    for RFalcon<S, STATE, ACTION, CAP>
{
    fn format(&self, f: Formatter<'_>) {
        write!(f, "RFalcon {{ network: {} }}", self.network());
    }
}
