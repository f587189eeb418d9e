//! The error of host-sim's operations: one line of text.
//!
//! Every fallible operation of the library (reading and writing files, checking a snapshot,
//! building an experiment from the command line's options, a lockstep comparison) fails with an
//! [`Error`], whose text is the line the command line prints (`error: <text>`) before it exits
//! with status 2. Anything that displays converts into it with `?`, keeping its text.

/// A failure, as the one line that describes it.
#[derive(Debug)]
pub struct Error(pub String);

impl<E: std::fmt::Display> From<E> for Error {
    fn from(e: E) -> Self {
        Self(e.to_string())
    }
}
