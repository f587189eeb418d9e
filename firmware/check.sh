#!/usr/bin/env bash
# Builds the firmware for Cortex-M0 and Cortex-M4F, runs BQ-FALCON for 3000 online trials on
# each under QEMU, checks that every 200-trial block equals `host-sim run --runs 1` with the same
# seed, scalar and capacity, and prints one summary line per target:
#
#   target=... scalar=... capacity=... trials=3000 success_last_block=... insns_per_step=...
#   insns_per_node_step=... flash_bytes=... static_ram_bytes=... stack_peak_bytes=...
#
# Instruction counts are QEMU -icount instruction counts, not cycles. Installs what it needs
# (QEMU, arm-none-eabi binutils, the thumb targets or the Debian fallback toolchain, see
# ../.ci/thumb.sh). Exits non-zero if a build or run fails, a device block differs from the host,
# or (with FIRMWARE_MIN_SUCCESS set) the last block's success is below it.
#
# Environment:
#   FIRMWARE_TIMEOUT=600         seconds per QEMU run
#   FIRMWARE_TARGET_DIR          cargo target directory of the firmware (default: target/)
#   FIRMWARE_MIN_SUCCESS=0.85    fail if success_last_block is lower (default: report only)
#   FIRMWARE_DEFMT=run|build|install
#                                the defmt variant: run it if defmt-print is installed, else
#                                build it only (default); `install` runs `cargo install
#                                defmt-print` first (about 3-5 minutes)
# Outputs: <target dir>/check/ (ELFs, logs, host CSVs), sizes/<target>.size (the size record).
set -euo pipefail
cd "$(dirname "$0")"
FW=$PWD
ROOT=$(cd .. && pwd)
# FIRMWARE_TARGET_DIR: where the firmware builds (CI keeps it outside the clone, so it stays warm).
FW_TARGET=${FIRMWARE_TARGET_DIR:-${CARGO_TARGET_DIR:-$FW/target}}
OUT=$FW_TARGET/check
mkdir -p "$OUT"
start=$(date +%s)
say() { echo "check: $* ($(($(date +%s) - start)) s)" >&2; }

TARGETS=(thumbv6m-none-eabi thumbv7em-none-eabihf)
# What build.rs chooses by default for each target (keep in sync with build.rs).
declare -A MACHINE=([thumbv6m-none-eabi]="-machine microbit -cpu cortex-m0"
  [thumbv7em-none-eabihf]="-machine mps2-an386 -cpu cortex-m4")
declare -A SCALAR=([thumbv6m-none-eabi]=fixed [thumbv7em-none-eabihf]=f32)
declare -A CAPACITY=([thumbv6m-none-eabi]=64 [thumbv7em-none-eabihf]=256)
SEED=1
TRIALS=3000
DEFMT_TRIALS=400
TIMEOUT=${FIRMWARE_TIMEOUT:-600}
# 2^6 ns per instruction: a step at capacity 256 stays far below SysTick's 24-bit range
# (at shift=10 it would not), and 1.6 (M4F) or 1.024 (M0) ticks per instruction resolve it.
QEMU_FLAGS=(-icount shift=6 -display none -serial none -monitor none
  -semihosting-config enable=on,target=native)

# --- tools ---------------------------------------------------------------------------------------
need=()
command -v qemu-system-arm >/dev/null || need+=(qemu-system-arm)
command -v arm-none-eabi-size >/dev/null || need+=(binutils-arm-none-eabi)
command -v python3 >/dev/null || need+=(python3)
if ((${#need[@]})); then
  say "installing ${need[*]}"
  (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq \
    --no-install-recommends "${need[@]}") >/dev/null
fi
# shellcheck source=../.ci/thumb.sh
. "$ROOT/.ci/thumb.sh"
thumb_setup
defmt_mode=${FIRMWARE_DEFMT:-run}
if [ "$defmt_mode" = install ] && ! command -v defmt-print >/dev/null; then
  say "installing defmt-print"
  cargo install defmt-print --locked --quiet
fi

# --- builds --------------------------------------------------------------------------------------
# Source paths end up in the ELF (panic locations): remap the checkout's path so the size record
# does not depend on where the repository was cloned.
fw_build() {
  CARGO_TARGET_DIR=$FW_TARGET CARGO_ENCODED_RUSTFLAGS="--remap-path-prefix=$ROOT=/falcon" \
    thumb_build "$@"
}
for t in "${TARGETS[@]}"; do
  say "building $t (text log)"
  fw_build --release --target "$t" --quiet
  cp "$FW_TARGET/$t/release/falcon-firmware" "$OUT/$t.elf"
  say "building $t (defmt log, $DEFMT_TRIALS trials)"
  FALCON_FW_TRIALS=$DEFMT_TRIALS fw_build --release --target "$t" --features defmt --quiet
  cp "$FW_TARGET/$t/release/falcon-firmware" "$OUT/$t-defmt.elf"
done
# The test profile (optimized) reuses what `cargo test --workspace` built in CI; the results do
# not depend on the profile.
say "building host-sim (the host reference)"
(cd "$ROOT" && cargo build --profile test -p host-sim --bin host-sim --quiet)
HOST_SIM=${CARGO_TARGET_DIR:-$ROOT/target}/debug/host-sim

# --- runs (both boards and the host references in parallel) ---------------------------------------
run_device() { # target elf log
  # shellcheck disable=SC2086
  timeout "$TIMEOUT" qemu-system-arm ${MACHINE[$1]} "${QEMU_FLAGS[@]}" -kernel "$2" \
    </dev/null >"$3" 2>"$3.stderr"
}
declare -A PID
for t in "${TARGETS[@]}"; do
  say "running $t under QEMU (${MACHINE[$t]}), $TRIALS trials"
  run_device "$t" "$OUT/$t.elf" "$OUT/$t.log" &
  PID[$t]=$!
done
for t in "${TARGETS[@]}"; do
  "$HOST_SIM" run --agent bq --reward delayed --trials "$TRIALS" --runs 1 --seed "$SEED" \
    --capacity "${CAPACITY[$t]}" --scalar "${SCALAR[$t]}" --quiet --csv "$OUT/host-$t.csv" \
    >/dev/null
done
failed=0
declare -A STATUS
for t in "${TARGETS[@]}"; do
  if wait "${PID[$t]}"; then STATUS[$t]=0; else STATUS[$t]=$?; fi
  if [ "${STATUS[$t]}" != 0 ]; then
    say "$t: QEMU exited with ${STATUS[$t]} (124 = timeout after $TIMEOUT s); log: $OUT/$t.log"
    tail -5 "$OUT/$t.log" "$OUT/$t.log.stderr" >&2 || true
    failed=1
  fi
done

# --- defmt variant -------------------------------------------------------------------------------
if [ "$defmt_mode" != build ] && command -v defmt-print >/dev/null; then
  for t in "${TARGETS[@]}"; do
    say "running $t with defmt logging ($DEFMT_TRIALS trials), decoding with defmt-print"
    if run_device "$t" "$OUT/$t-defmt.elf" "$OUT/$t-defmt.frames" &&
      defmt-print -e "$OUT/$t-defmt.elf" <"$OUT/$t-defmt.frames" >"$OUT/$t-defmt.log" 2>&1 &&
      python3 tools/compare_host.py "$OUT/$t-defmt.log" "$OUT/host-$t.csv" $((DEFMT_TRIALS / 200)) \
        >"$OUT/$t-defmt.compare"; then
      say "$t defmt: $(cat "$OUT/$t-defmt.compare")"
    else
      say "$t defmt: FAILED; see $OUT/$t-defmt.log"
      cat "$OUT/$t-defmt.compare" >&2 2>/dev/null || true
      failed=1
    fi
  done
else
  say "defmt variant built, not run (defmt-print not installed: FIRMWARE_DEFMT=install installs it)"
fi

# --- results -------------------------------------------------------------------------------------
lines=()
for t in "${TARGETS[@]}"; do
  [ "${STATUS[$t]}" = 0 ] || continue
  if python3 tools/compare_host.py "$OUT/$t.log" "$OUT/host-$t.csv" >"$OUT/$t.compare"; then
    say "$t determinism: $(cat "$OUT/$t.compare")"
  else
    say "$t determinism: $(cat "$OUT/$t.compare")"
    failed=1
  fi
  if ! line=$(python3 tools/report.py "$OUT/$t.log" "$OUT/$t.elf" arm-none-eabi-size); then
    say "$t: $line"
    failed=1
    continue
  fi
  lines+=("$line")
  crates=$(python3 tools/flash_by_crate.py arm-none-eabi-objdump "$OUT/$t.elf" | tr '\n' ' ')
  lines+=("  flash by crate: $crates")
  {
    echo "# arm-none-eabi-size of falcon-firmware for $t (scalar ${SCALAR[$t]}, capacity ${CAPACITY[$t]}, toolchain route $THUMB_ROUTE); written by check.sh"
    arm-none-eabi-size "$OUT/$t.elf" | sed "s|$OUT/$t.elf|falcon-firmware|"
  } >"sizes/$t.size"
  success=$(sed -n 's/.*success_last_block=\([0-9.]*\).*/\1/p' <<<"${line%%$'\n'*}")
  if [ -n "${FIRMWARE_MIN_SUCCESS:-}" ] &&
    python3 -c "import sys; sys.exit(not ($success < ${FIRMWARE_MIN_SUCCESS}))"; then
    say "$t: success_last_block=$success is below FIRMWARE_MIN_SUCCESS=$FIRMWARE_MIN_SUCCESS"
    failed=1
  fi
done
if ! git -C "$FW" diff --quiet -- sizes 2>/dev/null; then
  say "the size record changed (git diff firmware/sizes)"
fi
say "done; toolchain route $THUMB_ROUTE"
printf '%s\n' "${lines[@]}"
exit "$failed"
