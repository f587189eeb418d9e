//! The error of host-sim's operations: one line of text, and whether the command line was at
//! fault.
//!
//! Every fallible operation of the library (reading and writing files, checking a snapshot,
//! building an experiment from the command line's options, a lockstep comparison) fails with an
//! [`Error`], whose text is the line the command line prints (`error: <text>`) before it exits:
//! with status 2 for a usage error (a value the command line should not have taken, as clap's
//! own errors), 1 for a failure while running. Anything that displays converts into a run-time
//! error with `?`, keeping its text.

/// A failure, as the one line that describes it.
#[derive(Debug)]
pub struct Error {
    /// The line that describes it.
    pub message: String,
    /// The arguments were at fault (exit status 2), not the run (exit status 1).
    pub usage: bool,
}

impl Error {
    /// A failure while running: a file that cannot be read or written, a bad snapshot.
    pub fn run(message: impl Into<String>) -> Self {
        Self {
            message: message.into(),
            usage: false,
        }
    }

    /// An argument value the command cannot take.
    pub fn usage(message: impl Into<String>) -> Self {
        Self {
            message: message.into(),
            usage: true,
        }
    }

    /// The exit status of the command line for this error.
    pub fn exit_status(&self) -> i32 {
        if self.usage { 2 } else { 1 }
    }
}

impl<E: std::fmt::Display> From<E> for Error {
    fn from(e: E) -> Self {
        Self::run(e.to_string())
    }
}
