#!/usr/bin/env python3
"""Instruction mix of one callgrind replay of bench-vs-base, per solve.

Usage (after run.sh has built the harness; SOLVER is base or new):

    B=target/bench-vs-base/target/release/bench-vs-base
    valgrind --tool=callgrind --dump-instr=yes --callgrind-out-file=out \
        --toggle-collect='*replay_SOLVER*' $B count CLASS N SOLVER
    crates/wmr-qp/bench-vs-base/mix.py out $B [SOLVES]

Sums callgrind's executed-instruction counts (Ir) per machine address of
the harness binary, maps each address to its mnemonic with objdump, and
prints per solve (SOLVES, default 1200): all instructions, floating-point
arithmetic (add/sub/mul/div/sqrt/min/max/compare, scalar or packed),
divisions and square roots, conditional jumps, cmp/test, moves, and the code executed (the
64-byte lines holding an executed instruction, in KB). Costs of calls
(the `calls=` lines of the format) are skipped: each instruction is
counted once, where it is.
"""
import collections
import re
import subprocess
import sys


def costs(path):
    """Ir per address of the harness binary (object names ending in
    bench-vs-base), from a callgrind file written with --dump-instr=yes."""
    names, obj, addr, skip = {}, None, 0, False
    ir = collections.Counter()
    for line in open(path):
        m = re.match(r"^(c?)ob=\((\d+)\)(.*)", line)
        if m:
            if m.group(3).strip():
                names[m.group(2)] = m.group(3).strip()
            if not m.group(1):
                obj = names[m.group(2)]
            continue
        if line.startswith("calls="):
            skip = True
            continue
        if not line or line[0] not in "0123456789+-*":
            continue
        parts = line.split()
        if parts[0].startswith("0x"):
            addr = int(parts[0], 16)
        elif parts[0][0] in "+-":
            addr += int(parts[0])
        if skip:
            skip = False
            continue
        if obj and obj.endswith("bench-vs-base") and len(parts) > 2:
            ir[addr] += int(parts[2])
    return ir


def mnemonics(binary):
    """Mnemonic per address, from objdump -d."""
    out = subprocess.run(["objdump", "-d", "--no-show-raw-insn", binary],
                         capture_output=True, text=True, check=True).stdout
    table = {}
    for line in out.splitlines():
        m = re.match(r"^\s+([0-9a-f]+):\s+(\S+)", line)
        if m:
            table[int(m.group(1), 16)] = m.group(2)
    return table


def fail(message):
    """A usage error: the message on stderr, exit code 2."""
    print(message, file=sys.stderr)
    sys.exit(2)


def main():
    if len(sys.argv) not in (3, 4):
        fail("usage: mix.py CALLGRIND_OUT HARNESS_BINARY [SOLVES]")
    path, binary = sys.argv[1], sys.argv[2]
    try:
        solves = int(sys.argv[3]) if len(sys.argv) > 3 else 1200
    except ValueError:
        fail(f"mix.py: SOLVES must be a positive integer, not {sys.argv[3]!r}")
    if solves <= 0:
        fail(f"mix.py: SOLVES must be a positive integer, not {solves}")
    ir, mn = costs(path), mnemonics(binary)
    fp = re.compile(r"^(add|sub|mul|div|sqrt|min|max|cmp[a-z]*|ucomi|comi)(s|p)d$")
    groups = collections.Counter()
    for a, c in ir.items():
        op = mn.get(a, "?")
        groups["all"] += c
        groups["fp arithmetic"] += c if fp.match(op) else 0
        groups["div/sqrt"] += c if op in ("divsd", "divpd", "sqrtsd", "sqrtpd") else 0
        groups["jcc"] += c if op.startswith("j") and op != "jmp" else 0
        groups["cmp/test"] += c if op in ("cmp", "test") else 0
        groups["mov*"] += c if op.startswith("mov") else 0
    lines = {a >> 6 for a, c in ir.items() if c > 0}
    for name in ("all", "fp arithmetic", "div/sqrt", "jcc", "cmp/test", "mov*"):
        print(f"{name:14s} {groups[name] / solves:8.1f}")
    print(f"{'code KB':14s} {len(lines) * 64 / 1024:8.1f}")


if __name__ == "__main__":
    main()
