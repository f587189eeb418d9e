#!/usr/bin/env python3
"""Compares the device's per-block results with the host's.

Usage: compare_host.py DEVICE_LOG HOST_CSV [BLOCKS]

DEVICE_LOG holds the firmware's `block F-L success=N mine=N timeout=N ... nodes=N evictions=N
... clamps=N` lines (counts of trials); HOST_CSV is `host-sim run --runs 1 --csv` (rates). Every
block must match exactly: success, hit-mine and timeout counts, committed nodes, evictions and
clamp events. With BLOCKS, only the first BLOCKS blocks are compared (a shorter device run).
Prints one line; exits 1 on any difference.
"""

import csv
import re
import sys

BLOCK = re.compile(r"^block (\d+)-(\d+) (.*)$")


def device_blocks(path: str) -> list:
    blocks = []
    with open(path, encoding="utf-8", errors="replace") as f:
        for line in f:
            m = BLOCK.match(line.strip())
            if m:
                fields = dict(kv.split("=", 1) for kv in m.group(3).split())
                blocks.append(
                    {
                        "trials": (int(m.group(1)), int(m.group(2))),
                        "success": int(fields["success"]),
                        "mine": int(fields["mine"]),
                        "timeout": int(fields["timeout"]),
                        "nodes": int(fields["nodes"]),
                        "evictions": int(fields["evictions"]),
                        "clamps": int(fields["clamps"]),
                    }
                )
    return blocks


def host_blocks(path: str) -> list:
    blocks = []
    with open(path, newline="", encoding="utf-8") as f:
        for row in csv.DictReader(f):
            first, last = int(row["first_trial"]), int(row["last_trial"])
            n = last - first + 1
            blocks.append(
                {
                    "trials": (first, last),
                    "success": round(float(row["success"]) * n),
                    "mine": round(float(row["hit_mine"]) * n),
                    "timeout": round(float(row["timeout"]) * n),
                    "nodes": round(float(row["nodes"])),
                    "evictions": round(float(row["evictions"])),
                    "clamps": round(float(row["clamps"])),
                }
            )
    return blocks


def main() -> int:
    device = device_blocks(sys.argv[1])
    host = host_blocks(sys.argv[2])
    if len(sys.argv) > 3:
        host = host[: int(sys.argv[3])]
    problems = []
    if len(device) != len(host):
        problems.append(f"{len(device)} device blocks, {len(host)} host blocks")
    for d, h in zip(device, host):
        diff = [f"{k} {d[k]} vs {h[k]}" for k in d if d[k] != h[k]]
        if diff:
            problems.append(f"trials {h['trials'][0]}-{h['trials'][1]}: " + ", ".join(diff))
    if problems:
        print("MISMATCH device vs host: " + "; ".join(problems[:5]))
        return 1
    print(
        f"equal: {len(host)} blocks (success, hit-mine, timeout, nodes, evictions, clamps) "
        "match the host"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
