#!/usr/bin/env python3
"""The summary line of one firmware run.

Usage: report.py LOG ELF SIZE_TOOL

LOG is the firmware's semihosting output; its `result ...` line holds raw integers. ELF is the
firmware; SIZE_TOOL is `arm-none-eabi-size`. Prints

    target=... scalar=... capacity=... trials=3000 success_last_block=0.93 insns_per_step=...
    insns_per_node_step=... flash_bytes=... static_ram_bytes=... stack_peak_bytes=...

and two indented lines: the details (instructions per step and per node per step in the last
block, the environment's instructions per step), and the device roofline (src/roofline.rs: one
min-and-sum pass over each node's 25 template weights) with the agent's instructions per node
and step over it. Instructions are QEMU `-icount` instruction counts, not cycles. Exits 1 if the
log has no result line.
"""

import subprocess
import sys


def main() -> int:
    log, elf, size_tool = sys.argv[1], sys.argv[2], sys.argv[3]
    result = None
    with open(log, encoding="utf-8", errors="replace") as f:
        for line in f:
            if line.startswith("result "):
                result = dict(kv.split("=", 1) for kv in line.split()[1:])
    if result is None:
        print(f"no result line in {log}")
        return 1
    size = subprocess.run([size_tool, elf], capture_output=True, text=True, check=True).stdout
    text, data, bss = (int(v) for v in size.splitlines()[1].split()[:3])
    n = lambda k: int(result[k])  # noqa: E731
    steps, node_steps = n("steps"), n("node_steps")
    success = n("last_block_success") / n("last_block_trials")
    per_step = n("agent_insns") / steps
    per_node_step = n("agent_insns") / node_steps
    last_per_step = n("last_block_agent_insns") / n("last_block_steps")
    last_per_node_step = n("last_block_agent_insns") / n("last_block_node_steps")
    last_nodes = n("last_block_node_steps") / n("last_block_steps")
    capacity = n("capacity")
    print(
        f"target={result['target']} scalar={result['scalar']} capacity={capacity} "
        f"trials={result['trials']} success_last_block={success:.3f} "
        f"insns_per_step={per_step:.0f} insns_per_node_step={per_node_step:.1f} "
        f"flash_bytes={text + data} static_ram_bytes={data + bss} "
        f"stack_peak_bytes={n('stack_peak_bytes')}"
    )
    print(
        f"  details: last block ({last_nodes:.1f} nodes): insns_per_step={last_per_step:.0f} "
        f"insns_per_node_step={last_per_node_step:.1f}; env insns_per_step="
        f"{n('env_insns') / steps:.0f}; steps={steps} mean_nodes={node_steps / steps:.1f} "
        f"(instruction counts from QEMU -icount, not cycles)"
    )
    roofline = n("roofline_insns") / n("roofline_node_passes")
    print(
        f"  roofline: one pass over a node's 25 weights = {roofline:.1f} insns "
        f"({roofline / 25:.2f} per weight); insns_per_node_step / roofline = "
        f"{per_node_step / roofline:.2f} (last block {last_per_node_step / roofline:.2f})"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
