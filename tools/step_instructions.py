"""Instructions of every MPC step of a replay, from callgrind, and their distribution
. Host-independent, unlike the wall times: the
tails of the step (p99, the slowest point) read off the counts, step by step.

    cargo bench -p rollcore --bench mpc_step --no-run
    python tools/step_instructions.py target/release/deps/mpc_step-<hash> [--random] [--save F] [--against G]

Runs the bench's `--replay active_set [--random]` under callgrind with one dump after each call
of `RolloverMpc::step` (its cost alone: `--toggle-collect`), and prints the sum, the median,
p90, p99, p99.9 and the largest count with its step. `--save F` writes the counts (one a line,
in step order); `--against G` compares with counts saved earlier (same replay): the steps more
than 10 % dearer and cheaper, and the largest ratio.
"""
import pathlib
import subprocess
import sys
import tempfile

import numpy as np


def step_counts(binary, random):
    """Instructions of each step, in order (callgrind numbers its dumps from 1)."""
    with tempfile.TemporaryDirectory() as tmp:
        out = pathlib.Path(tmp) / "cg"
        cmd = ["valgrind", "--tool=callgrind", "--toggle-collect=*RolloverMpc::step*",
               "--dump-after=rollcore::mpc::RolloverMpc::step", f"--callgrind-out-file={out}",
               binary, "--replay", "active_set"] + (["--random"] if random else [])
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        dumps = sorted(pathlib.Path(tmp).glob("cg.*"), key=lambda p: int(p.suffix[1:]))
        counts = []
        for path in dumps:
            with open(path) as f:
                line = next(ln for ln in f if ln.startswith("summary:"))
            counts.append(int(line.split()[1]))
    return np.array(counts, dtype=float)


def main(argv):
    if not argv or argv[0].startswith("-"):
        sys.exit(__doc__)
    binary, random = argv[0], "--random" in argv
    counts = step_counts(binary, random)
    p = np.percentile(counts, [50, 90, 99, 99.9])
    k = int(counts.argmax())
    print(f"{len(counts)} steps: {counts.sum() / 1e6:.2f} M instructions; per step p50 {p[0]:.0f}, "
          f"p90 {p[1]:.0f}, p99 {p[2]:.0f}, p99.9 {p[3]:.0f}, largest {counts[k]:.0f} (step {k})")
    if "--save" in argv:
        np.savetxt(argv[argv.index("--save") + 1], counts, fmt="%d")
    if "--against" in argv:
        old = np.loadtxt(argv[argv.index("--against") + 1])
        if len(old) != len(counts):
            sys.exit(f"--against: {len(old)} steps saved, {len(counts)} now")
        r = counts / old
        print(f"against the saved counts ({old.sum() / 1e6:.2f} M): {(r > 1.1).sum()} steps more than 10 % "
              f"dearer, {(r < 0.9).sum()} more than 10 % cheaper, largest ratio {r.max():.2f} (step {int(r.argmax())})")


if __name__ == "__main__":
    main(sys.argv[1:])
