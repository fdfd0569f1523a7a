"""Instructions of a callgrind profile by the function they were inlined from. Callgrind charges inlined code to the function it
was inlined into (the active set's `solve` holds its slacks, direction and ratio tests); this
walks each executed address's inline chain (`addr2line -i`, from a build with line tables) and
charges it to the innermost frame whose name is one of NAMES.

    CARGO_PROFILE_BENCH_DEBUG=line-tables-only CARGO_PROFILE_RELEASE_DEBUG=line-tables-only \\
        cargo bench -p rollcore --bench mpc_step --no-run --target-dir /tmp/tgt_dbg
    valgrind --tool=callgrind --dump-instr=yes --toggle-collect='*one_step*' \\
        --callgrind-out-file=/tmp/cg.one /tmp/tgt_dbg/release/deps/mpc_step-<hash> --one 2687 --random
    python tools/inline_profile.py /tmp/cg.one /tmp/tgt_dbg/release/deps/mpc_step-<hash> [NAMES] [--lines NAME]

NAMES: comma-separated function names (default: the active set's methods). Instructions whose
chain has none of them are charged to the outermost frame of their chain. `--lines NAME` splits NAME's
share by its source line. LLVM keeps the inline scope of most, not all, instructions: some of
an inlined function's code (vectorised loops among it) carries only the call site's line in its
caller, so e.g. part of `slacks` shows as `run` at the line that calls it.
"""
import collections
import re
import subprocess
import sys

from code_lines import cost_lines

ACTIVE_SET = ("solve,run,hot_start,cold_start,slacks,direction,fix_violated_bounds,eq_solve,"
              "factor_from,chol_solve,rank_one,update_for_variable,general_normal,normal,add,"
              "push_general,drop_general,drop_bound,release,reset")


def costs_by_address(path, binary):
    """Self cost (Ir) of every executed address of `binary` in the profile."""
    costs = collections.Counter()
    for ob, _, addr, cost in cost_lines(path):
        if ob == binary:
            costs[addr] += cost
    return costs


def inline_chains(binary, addrs):
    """address -> [(function name, file:line in it)] of its inline chain, innermost first
    (`addr2line -i -f`: the first name it prints is the symbol's, paired with the innermost
    location; each inlined frame's name follows with its location, the call site of the frame
    inside it)."""
    out = subprocess.run(["addr2line", "-a", "-i", "-f", "-C", "-e", binary] + [hex(a) for a in addrs],
                         capture_output=True, text=True, check=True).stdout.splitlines()
    chains, cur, k = {}, None, 0
    for line in out:
        if re.fullmatch(r"0x[0-9a-f]+", line):
            cur, k = int(line, 16), 0
            chains[cur] = []
            continue
        if k % 2 == 0:
            chains[cur].append([line, "?"])
        else:
            chains[cur][-1][1] = line.rsplit("/", 1)[-1]
        k += 1
    return chains


def main(path, binary, names, by_line):
    costs = costs_by_address(path, binary)
    chains = inline_chains(binary, sorted(costs))
    by = collections.Counter()
    for a, c in costs.items():
        chain = chains.get(a, [["?", "?"]])
        name, loc = next(((n, l) for n, l in chain[1:] if n in names), chain[-1])
        by[f"{name} at {loc}" if name == by_line else name] += c
    total = sum(by.values())
    print(f"{total} instructions in {binary.rsplit('/', 1)[-1]}")
    for name, c in by.most_common(30):
        print(f"  {c:8d} {100 * c / total:5.1f} %  {name}")


if __name__ == "__main__":
    args = sys.argv[1:]
    by_line = None
    if "--lines" in args:
        i = args.index("--lines")
        by_line = args[i + 1]
        del args[i:i + 2]
    if len(args) < 2:
        sys.exit(__doc__)
    main(args[0], args[1], set((args[2] if len(args) > 2 else ACTIVE_SET).split(",")), by_line)
