#!/usr/bin/env bash
# Cross-builds for Cortex-M targets. Source this file, then call `thumb_build ARGS...` with the
# arguments of `cargo build` (including `--target ...`).
#
# Route 1 (preferred): rustup's prebuilt core for the targets (`rustup target add`).
# Route 2 (fallback, when the rustup download fails): Debian's rustc with its std sources,
# building core with -Zbuild-std (see shared/embedded/README.md). The route taken is printed.

THUMB_TARGETS=(thumbv6m-none-eabi thumbv7em-none-eabihf)

thumb_setup() {
  if [ -n "${THUMB_ROUTE:-}" ]; then return 0; fi
  if command -v rustup >/dev/null 2>&1 && timeout 300 rustup target add "${THUMB_TARGETS[@]}" >/dev/null 2>&1; then
    THUMB_ROUTE=rustup
  else
    echo "thumb: rustup target add failed; falling back to Debian's rustc with -Zbuild-std" >&2
    if ! [ -x /usr/bin/rustc ] || ! [ -d /usr/lib/rustlib/src ]; then
      (apt-get update -qq && apt-get install -y -qq rustc-web rust-web-src gcc-arm-none-eabi) >/dev/null
    fi
    THUMB_ROUTE=debian
  fi
  echo "thumb: toolchain route = $THUMB_ROUTE" >&2
  export THUMB_ROUTE
}

thumb_build() {
  thumb_setup
  if [ "$THUMB_ROUTE" = rustup ]; then
    cargo build "$@"
  else
    RUSTC=/usr/bin/rustc RUSTC_BOOTSTRAP=1 \
      CARGO_TARGET_THUMBV6M_NONE_EABI_LINKER=arm-none-eabi-ld \
      CARGO_TARGET_THUMBV7EM_NONE_EABIHF_LINKER=arm-none-eabi-ld \
      cargo build -Zbuild-std=core "$@"
  fi
}
