#!/usr/bin/env python3
"""Flash (code bytes) of an ELF attributed to source crates, from the DWARF line table.

Usage: flash_by_crate.py OBJDUMP ELF

With LTO most of falcon-core is inlined into the firmware's `main`, so symbol sizes (nm, cargo
bloat) miss most of it. The line table maps every instruction to the innermost source line it
came from, inlined or not; summing the address ranges per source file gives the bytes each crate's
own source lines compiled to. Generic helpers of `core` (iterators, slices, `min`) inlined into
falcon-core count as `core`, so the falcon-core figure is its own lines only.

Prints `crate=bytes` pairs, largest first, and the nm-based figure for comparison (the sizes of
symbols whose demangled name starts with falcon_core, i.e. the functions LTO did not inline).
"""

import subprocess
import sys
from collections import Counter


def crate_of(path: str) -> str:
    if "/falcon-core/src/" in path:
        return "falcon-core"
    if "/minefield/src/" in path:
        return "minefield"
    if "/firmware/src/" in path or path.startswith("src/main.rs") or path.startswith("src/meter.rs"):
        return "firmware"
    if "library/core/" in path:
        return "core"
    if "compiler-builtins" in path:
        return "compiler_builtins"
    if "/registry/src/" in path:
        # .../registry/src/<index>/<crate>-<version>/...
        part = path.split("/registry/src/", 1)[1].split("/")
        if len(part) > 1:
            return part[1].rsplit("-", 1)[0]
    if path.startswith("src/math"):
        return "libm"
    return "other"


def text_range(objdump: str, elf: str) -> tuple:
    out = subprocess.run([objdump, "-h", elf], capture_output=True, text=True, check=True).stdout
    for line in out.splitlines():
        fields = line.split()
        if len(fields) > 3 and fields[1] == ".text":
            size, start = int(fields[2], 16), int(fields[3], 16)
            return start, start + size
    raise SystemExit("no .text section")


def line_table(objdump: str, elf: str) -> tuple:
    out = subprocess.run(
        [objdump, "--dwarf=decodedline", elf], capture_output=True, text=True, check=True
    ).stdout
    start, end = text_range(objdump, elf)
    sizes: Counter = Counter()
    ranges = []  # (address, bytes) of every row kept
    current = "other"  # the file of the section header
    sequence = []  # rows (address, crate) of the sequence being read
    for raw in out.splitlines():
        line = raw.strip()
        if not line or line.startswith(("File name", "CU:", "Contents of")) or "file format" in line:
            continue
        if line.endswith(":") and " " not in line:
            current = line[:-1]
            continue
        fields = line.split()
        addr = next((f for f in fields if f.startswith("0x")), None)
        if addr is None or len(fields) < 3:
            continue
        sequence.append((int(addr, 16), crate_of(current)))
        if fields[1] != "-":
            continue
        # A row whose line number is "-" ends its sequence. Sequences of functions the linker
        # discarded (and of prebuilt objects without relocated line info) start below .text.
        if start <= sequence[0][0] and sequence[-1][0] <= end:
            for (a, crate), (b, _) in zip(sequence, sequence[1:]):
                sizes[crate] += b - a
                if b > a:
                    ranges.append((a, b - a))
        sequence = []
    return sizes, ranges


def inclusive(addr2line: str, elf: str, ranges: list) -> Counter:
    """Attributes each row to the innermost frame of its inline chain that is not `core` or
    `compiler_builtins`: core helpers inlined into falcon-core count as falcon-core."""
    query = "".join(f"{a:#x}\n" for a, _ in ranges)
    out = subprocess.run(
        [addr2line, "-a", "-i", "-e", elf], input=query, capture_output=True, text=True, check=True
    ).stdout
    chains: dict = {}
    current = None
    for line in out.splitlines():
        if line.startswith("0x"):
            current = int(line, 16)
            chains[current] = []
        elif current is not None:
            chains[current].append(crate_of(line.rsplit(":", 1)[0]))
    sizes: Counter = Counter()
    for a, n in ranges:
        chain = [c for c in chains.get(a, []) if c not in ("core", "compiler_builtins", "other")]
        sizes[chain[0] if chain else "core"] += n
    return sizes


def nm_falcon_core(nm: str, elf: str) -> int:
    out = subprocess.run(
        [nm, "-C", "--size-sort", "-S", elf], capture_output=True, text=True, check=True
    ).stdout
    total = 0
    for line in out.splitlines():
        parts = line.split(None, 3)
        if len(parts) == 4 and parts[2] in "tT" and "falcon_core::" in parts[3].split("<", 1)[-1][:40]:
            total += int(parts[1], 16)
    return total


def main() -> None:
    objdump, elf = sys.argv[1], sys.argv[2]
    nm = objdump.replace("objdump", "nm")
    sizes, ranges = line_table(objdump, elf)
    print("own_lines " + " ".join(f"{crate}={size}" for crate, size in sizes.most_common()))
    addr2line = objdump.replace("objdump", "addr2line")
    incl = inclusive(addr2line, elf, ranges)
    print("with_inlined_core " + " ".join(f"{crate}={size}" for crate, size in incl.most_common()))
    print(f"nm_falcon_core_symbols={nm_falcon_core(nm, elf)}")


if __name__ == "__main__":
    main()
