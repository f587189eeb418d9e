#!/usr/bin/env bash
# The README's "Using the library" section as a new user meets it: a fresh crate outside the
# workspace with exactly the README's [dependencies] lines (falcon-core resolved to this
# checkout, as the README says, since it is not on crates.io yet) and the README's first Rust
# block as its main.rs; it must build and run.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
dir="${README_CRATE_DIR:-${HOME:-/tmp}/.cache/falcon-readme-crate}"
mkdir -p "$dir/src"
# The first ```toml block and the first ```rust block of the README.
awk '/^```toml$/{on=1; next} on && /^```$/{exit} on' "$root/README.md" > "$dir/deps.toml"
awk '/^```rust$/{on=1; next} on && /^```$/{exit} on' "$root/README.md" > "$dir/src/main.rs"
grep -q '^\[dependencies\]' "$dir/deps.toml" || { echo "README: no [dependencies] block"; exit 1; }
grep -q 'fn main' "$dir/src/main.rs" || { echo "README: no Rust example with a main"; exit 1; }
{
  echo '[package]'
  echo 'name = "readme-user"'
  echo 'version = "0.0.0"'
  echo 'edition = "2024"'
  echo 'publish = false'
  echo
  cat "$dir/deps.toml"
  echo
  echo '[patch.crates-io]'
  echo "falcon-core = { path = \"$root/falcon-core\" }"
  echo
  echo '[workspace]'
} > "$dir/Cargo.toml"
(cd "$dir" && cargo run --quiet)
echo "README crate: built and ran with the README's Cargo.toml lines"
