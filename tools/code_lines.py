"""Code lines and pages one MPC step runs, from a callgrind profile with instruction addresses
.

    cargo bench --bench mpc_step --no-run
    valgrind --tool=callgrind --dump-instr=yes --toggle-collect='*one_step*' \\
        --callgrind-out-file=/tmp/cg.one target/release/deps/mpc_step-<hash> --one 100
    python tools/code_lines.py /tmp/cg.one

Prints the distinct 64-byte lines and 4 KiB pages of the instructions executed, and the lines
per function (a line shared by two functions counts for both there, once in the total).
"""
import collections
import re
import sys

LINE, PAGE = 64, 4096


def cost_lines(path):
    """(object, function name, instruction address, cost) of every cost line of the profile.
    Callgrind compresses names to "(id) name" once and "(id)" after, and addresses to "+d"/"-d"
    relative to the last one; the cost line after a "calls=" line is the call's inclusive cost,
    at the call site, and is left out."""
    names, objs, fn, ob, addr, after_calls = {}, {}, None, None, 0, False
    for raw in open(path):
        line = raw.strip()
        m = re.match(r"c?(fn|ob)=\((\d+)\)(?: (.*))?$", line)
        if m:
            table = names if m.group(1) == "fn" else objs
            if m.group(3):
                table[m.group(2)] = m.group(3)
            if line.startswith("fn="):
                fn = m.group(2)
            elif line.startswith("ob="):
                ob = m.group(2)
            continue
        if line.startswith("calls="):
            after_calls = True
            continue
        if not line or line[0] not in "0123456789+-*":
            continue
        fields = line.split()
        tok = fields[0]
        if tok.startswith("0x"):
            addr = int(tok, 16)
        elif tok[0] == "+":
            addr += int(tok[1:])
        elif tok[0] == "-":
            addr -= int(tok[1:])
        elif tok != "*":
            continue
        if after_calls:
            after_calls = False
            continue
        cost = int(fields[2]) if len(fields) >= 3 else 0
        yield objs.get(ob, ob), names.get(fn, fn), addr, cost


def executed_addresses(path):
    """(function name, instruction address) of every cost line of the profile."""
    for _, name, addr, _ in cost_lines(path):
        yield name, addr


def main(path):
    per_fn = collections.defaultdict(set)
    for name, addr in executed_addresses(path):
        per_fn[name].add(addr // LINE)
    lines = set().union(*per_fn.values()) if per_fn else set()
    pages = {ln * LINE // PAGE for ln in lines}
    print(f"{len(lines)} code lines ({len(lines) * LINE / 1024:.1f} KiB), {len(pages)} pages")
    for name, ls in sorted(per_fn.items(), key=lambda kv: -len(kv[1]))[:25]:
        print(f"  {len(ls):4d}  {name}")


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    main(sys.argv[1])
