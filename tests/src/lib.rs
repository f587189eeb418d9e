//! Integration tests across the falcon crates live in `tests/`.
