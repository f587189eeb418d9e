#!/usr/bin/env python3
"""Corruption sweep of `host-sim eval` and `host-sim inspect` over snapshot files.

For each snapshot given, every single-bit flip (or, with --flip-sample N, all bits of the first
512 and last 128 bytes plus every N-th bit elsewhere), every truncation length, and random byte
files (plain, with a valid magic tag and version, and with a valid frame and CRC around a random
body) are written to a temporary file and passed to both commands. Each run must exit with
status 2 and print exactly one line on stderr starting with "error:"; status 101 is a panic.

    python3 host-sim/scripts/snapshot_sweep.py --bin target/release/host-sim net.bin [...]
"""

import argparse
import collections
import concurrent.futures
import os
import random
import struct
import subprocess
import sys
import tempfile
import zlib


def cases(data, flip_sample, rng, randoms):
    n = len(data)
    for i in range(n):
        if flip_sample and 512 <= i < n - 128:
            bits = [b for b in range(8) if (i * 8 + b) % flip_sample == 0]
        else:
            bits = range(8)
        for b in bits:
            d = bytearray(data)
            d[i] ^= 1 << b
            yield "flip", bytes(d)
    for k in range(n):
        yield "truncate", data[:k]
    for k in range(randoms):
        length = rng.randrange(0, 4096)
        body = bytes(rng.getrandbits(8) for _ in range(length))
        kind = k % 3
        if kind == 0:
            yield "random", body
        elif kind == 1:
            yield "random", b"FLCN\x01" + body
        else:
            # A valid frame: magic, version 1, varint length, body, CRC-32 (zlib's) LE.
            head = bytearray(b"FLCN\x01")
            m = length
            while True:
                if m < 0x80:
                    head.append(m)
                    break
                head.append((m & 0x7F) | 0x80)
                m >>= 7
            framed = bytes(head) + body
            yield "random", framed + struct.pack("<I", zlib.crc32(framed))


def run_case(binary, tmpdir, idx, kind, payload):
    path = os.path.join(tmpdir, f"case{idx % 64}-{os.getpid()}-{idx}.bin")
    with open(path, "wb") as f:
        f.write(payload)
    out = []
    for cmd in (["eval", "--load", path, "--trials", "5"], ["inspect", path]):
        r = subprocess.run([binary] + cmd, capture_output=True, timeout=60)
        err = r.stderr.decode("utf-8", "replace")
        lines = err.splitlines()
        ok_msg = len(lines) == 1 and lines[0].startswith("error:") and not r.stdout
        out.append((cmd[0], r.returncode, ok_msg, lines[0] if lines else ""))
    os.remove(path)
    return kind, out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", default="target/release/host-sim")
    ap.add_argument("--flip-sample", type=int, default=0)
    ap.add_argument("--randoms", type=int, default=600)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("snapshots", nargs="+")
    args = ap.parse_args()
    rng = random.Random(0xF1A5)
    failures = 0
    with tempfile.TemporaryDirectory() as tmpdir:
        for snap in args.snapshots:
            data = open(snap, "rb").read()
            counts = collections.Counter()
            messages = collections.Counter()
            with concurrent.futures.ThreadPoolExecutor(args.jobs) as pool:
                pending = set()
                done_results = []

                def drain(wait_all):
                    nonlocal pending
                    done, pending = concurrent.futures.wait(
                        pending,
                        return_when=concurrent.futures.ALL_COMPLETED
                        if wait_all
                        else concurrent.futures.FIRST_COMPLETED,
                    )
                    done_results.extend(f.result() for f in done)

                for i, (kind, payload) in enumerate(
                    cases(data, args.flip_sample, rng, args.randoms)
                ):
                    pending.add(pool.submit(run_case, args.bin, tmpdir, i, kind, payload))
                    if len(pending) >= 4 * args.jobs:
                        drain(False)
                drain(True)
                for kind, results in done_results:
                    for cmd, rc, ok_msg, line in results:
                        counts[(kind, cmd, rc, ok_msg)] += 1
                        messages[line.split(":")[2].strip()[:40] if line.count(":") >= 2 else line] += 1
                        if rc != 2 or not ok_msg:
                            failures += 1
                            if failures <= 20:
                                print(f"FAIL {snap} {kind} {cmd}: status {rc}: {line}")
            print(f"{snap} ({len(data)} bytes):")
            for (kind, cmd, rc, ok_msg), c in sorted(counts.items()):
                print(f"  {kind:8} {cmd:7} status {rc:3} one-line message {ok_msg}: {c}")
            print("  messages:", dict(messages.most_common(8)))
    print("FAILURES:", failures)
    sys.exit(1 if failures else 0)


if __name__ == "__main__":
    main()
