"""The MPC step counted, not clocked: callgrind's instructions per step and per stage over the
recorded traces and the random states, and the QP alone beside DAQP on the same QPs, counted the
same way (docs/performance.md, "The step, counted").

    python benches/step_count.py [--no-daqp] [--json F]

Instruction counts are the same on any x86-64 host for the same binary and inputs (valgrind's
synthetic CPU decides the vector paths, not the host's), unlike a wall time on a shared VM. The
bench binary (`cargo bench -p rollcore --bench mpc_step --no-run --target-dir target/fmu-binary`, built here if needed) replays
each set once through one controller (`--replay active_set [--random]`), and callgrind dumps its
counter at each stage boundary of `RolloverMpc::step`:

- model: input checks, the initial state, the tyres, A, B, d and E⁻¹ (eq. B.1–B.5);
- discretisation: the zero-order hold (eq. B.6), `zoh_in_place`;
- condensing: the friction caps and the condensed QP (App. C), `CondensedQp::update`;
- QP: the solver chain (active set hot-started from the last step; its fallbacks if any);
- rest: clipping to the box, the RI prediction, the output.

The roll estimator's update is counted the same way (`--estimator`: the gate closed, then open).

DAQP (PyPI `daqp`, C) solves the QPs the step built on the recorded traces (`RolloverMpc.last_qp`,
scaled to kN·m as rollmpc scales them), under callgrind in a child Python: hot (one `daqp.Model`,
its H, f, A and bounds updated each step: `daqp_update_ldp` + `daqp_solve`; without H,
`Model.update` of daqp 0.8 left first moves up to 1.3 kN·m off on these QPs) and cold
(`daqp.solve`: `daqp_quadprog`, setup included). Its first moves are checked against rollmpc's.

`tests/test_step_count.py` keeps the whole step's p99 under a bound 10 % above the figures this
prints.
"""
from __future__ import annotations

import argparse
import json
import os
import pathlib
import subprocess
import sys
import tempfile

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parent.parent
STAGES = ("model", "discretisation", "condensing", "QP", "rest")
# callgrind's dump triggers (function patterns of the bench's release build); `_stage` names the
# stage each dump ends from the function callgrind reports it matched
TRIGGERS = ("--dump-before=*::zoh_in_place", "--dump-after=*::zoh_in_place", "--dump-after=*CondensedQp::update",
            "--dump-after=*solve_qp", "--dump-after=rollcore::mpc::RolloverMpc::step")


def _stage(trigger: str) -> str | None:
    """The stage a dump's trigger ends, or None (the program's end)."""
    if "solve_qp" in trigger:
        return "QP"
    if trigger.endswith("::zoh_in_place"):
        return "model" if trigger.startswith("--dump-before") else "discretisation"
    if trigger.endswith("CondensedQp::update"):
        return "condensing"
    if trigger.endswith("RolloverMpc::step"):
        return "rest"
    return None


# the C library's release target directory (crates/rollmpc-ffi/release_lib.rs): the bench's
# dependencies are built there already by `cargo test`'s C example, which saves CI ~20 s of 80
BENCH_TARGET_DIR = ROOT / "target" / "fmu-binary"


def bench_binary() -> pathlib.Path:
    """The mpc_step bench's executable, built (incrementally) by cargo, in BENCH_TARGET_DIR with
    the environment the C library's build uses there (no outer target directory or flags)."""
    outer = {line.strip() for line in (ROOT / "crates/rollmpc-ffi/outer_cargo_env.txt").read_text().splitlines()
             if line.strip() and not line.startswith("#")}
    env = {k: v for k, v in os.environ.items() if k not in outer}
    out = subprocess.run(
        ["cargo", "bench", "--locked", "-p", "rollcore", "--bench", "mpc_step", "--no-run",
         "--target-dir", str(BENCH_TARGET_DIR), "--message-format=json"],
        cwd=ROOT, check=True, capture_output=True, text=True, env=env).stdout
    for line in out.splitlines():
        msg = json.loads(line)
        if msg.get("reason") == "compiler-artifact" and msg.get("executable") and msg["target"]["name"] == "mpc_step":
            return pathlib.Path(msg["executable"])
    raise RuntimeError("cargo did not report the mpc_step bench's executable")


def _dumps(tmp: pathlib.Path):
    """(trigger, instructions) of each callgrind dump, in order (numbered from 1)."""
    for path in sorted(tmp.glob("cg.*"), key=lambda p: int(p.suffix[1:])):
        trigger, count = "", 0
        with open(path) as f:
            for ln in f:
                if ln.startswith("desc: Trigger:"):
                    trigger = ln.split(":", 2)[2].strip()
                elif ln.startswith("summary:"):
                    count = int(ln.split()[1])
                    break
        yield trigger, count


def stage_counts(binary: pathlib.Path, random: bool) -> np.ndarray:
    """Instructions per step (rows, in step order) and stage (columns, STAGES)."""
    with tempfile.TemporaryDirectory() as tmp:
        tmp = pathlib.Path(tmp)
        cmd = ["valgrind", "--tool=callgrind", "--toggle-collect=*RolloverMpc::step*",
               *TRIGGERS, f"--callgrind-out-file={tmp / 'cg'}", str(binary), "--replay", "active_set"]
        subprocess.run(cmd + (["--random"] if random else []), check=True,
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        rows, cur = [], dict.fromkeys(STAGES, 0)
        for trigger, count in _dumps(tmp):
            stage = _stage(trigger)
            if stage is None:  # the program's end: nothing collected after the last step
                continue
            cur[stage] += count
            if stage == "rest":
                rows.append([cur[s] for s in STAGES])
                cur = dict.fromkeys(STAGES, 0)
    return np.array(rows, dtype=float)


def per_call(cmd: list[str], fn: str) -> np.ndarray:
    """Instructions of each call of function `fn` (its exact name) while `cmd` runs. One
    function a run: with two --toggle-collect options and dumps, valgrind 3.19's callgrind
    dropped the first function's counts."""
    with tempfile.TemporaryDirectory() as tmp:
        tmp = pathlib.Path(tmp)
        full = ["valgrind", "--tool=callgrind", f"--toggle-collect={fn}", f"--dump-after={fn}",
                f"--callgrind-out-file={tmp / 'cg'}", *cmd]
        # a fixed hash seed: the Python child's allocations, and so DAQP's counts, repeat
        env = {**os.environ, "PYTHONHASHSEED": "0"}
        subprocess.run(full, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
        return np.array([c for trig, c in _dumps(tmp) if trig.startswith("--dump-after")], dtype=float)


def step_totals(binary: pathlib.Path, random: bool) -> np.ndarray:
    """Instructions of each whole step (no stage dumps): the same totals as `stage_counts`'
    row sums at a third of the time (10 000 random states: 14 s against 43 s), for a check that
    needs only the step."""
    return per_call([str(binary), "--replay", "active_set", *(["--random"] if random else [])],
                    "rollcore::mpc::RolloverMpc::step")


def estimator_counts(binary: pathlib.Path) -> dict[str, np.ndarray]:
    """Instructions per estimator update, gate closed (the cached transition) and open (the
    observer discretised afresh), 2 000 updates each (the bench's `--estimator`)."""
    return {k: per_call([str(binary), "--estimator"], f"mpc_step::estimator::est_{k}") for k in ("closed", "open")}


def summary(counts: np.ndarray) -> dict:
    """p50, p99 and max per stage and for the whole step (the stages' sum)."""
    cols = {s: counts[:, i] for i, s in enumerate(STAGES)}
    cols["step"] = counts.sum(axis=1)
    return {k: {"p50": float(np.percentile(v, 50)), "p99": float(np.percentile(v, 99)), "max": float(v.max())}
            for k, v in cols.items()} | {"steps": len(counts)}


def recorded_qps(path: pathlib.Path) -> int:
    """The QPs rollmpc's step builds on the recorded traces, scaled to kN·m, and its first moves."""
    sys.path.insert(0, str(ROOT / "benches"))
    import rollmpc
    from compare import load  # the traces as compare.py reads them

    store = {}
    k = 0
    for trace in ("fishhook_50mph", "dlc_55kmh"):
        veh, tune, pts = load(trace, reference=False)  # the recorded tuning, as the bench replays it
        mpc = rollmpc.RolloverMpc(veh, tune)
        for pt in pts:
            mpc.step(*pt[:6], pt[6:10])
            H, g, A, b, lb, ub = mpc.last_qp()
            h = np.diag(H).copy() if H.ndim == 2 else H
            d = np.where(np.arange(len(g)) % 5 < 4, 1000.0, 1.0)
            store[f"h{k}"], store[f"g{k}"], store[f"A{k}"] = h * d * d, g * d, A * d
            store[f"bu{k}"] = np.concatenate([ub / d, b])
            store[f"bl{k}"] = np.concatenate([lb / d, np.full(len(b), -1e30)])
            store[f"z{k}"] = mpc.last_solution()[0][:4]
            k += 1
    np.savez(path, n=k, **store)
    return k


def daqp_child(qp_file: str, mode: str) -> None:
    """Run under callgrind: each QP of qp_file through DAQP (hot or cold); prints the largest
    difference of the first move from rollmpc's [N·m] and the failures."""
    import daqp

    data = np.load(qp_file)
    model, dmove, failed = None, 0.0, 0
    for k in range(int(data["n"])):
        h, g, A, bu, bl = (data[f"{x}{k}"] for x in ("h", "g", "A", "bu", "bl"))
        sense = np.zeros(len(bu), dtype=np.int32)
        if mode == "cold":
            x, _, flag, _ = daqp.solve(np.diag(h), g, A, bu, bl, sense)
        else:
            if model is None:
                model = daqp.Model()
                model.setup(np.diag(h), g, A, bu, bl, sense)
            else:
                model.update(H=np.diag(h), f=g, A=A, bupper=bu, blower=bl)
            x, _, flag, _ = model.solve()
        if flag < 1:
            failed += 1
        else:
            dmove = max(dmove, float(np.max(np.abs(x[:4] * 1000.0 - data[f"z{k}"]))))
    print(json.dumps({"dmove": dmove, "failed": failed}))


def daqp_counts(mode: str, qp_file: pathlib.Path) -> tuple[np.ndarray, dict]:
    """DAQP's instructions per QP (hot: daqp_update_ldp + daqp_solve; cold: daqp_quadprog), and
    its answers' check."""
    cmd = [sys.executable, __file__, "--daqp-child", str(qp_file), mode]
    fns = ["daqp_update_ldp", "daqp_solve"] if mode == "hot" else ["daqp_quadprog"]
    parts = [per_call(cmd, f) for f in fns]
    res = subprocess.run(cmd, check=True, capture_output=True, text=True)
    return sum(parts), json.loads(res.stdout.strip().splitlines()[-1])


def fmt(x: float) -> str:
    return f"{x:,.0f}"


def main(argv: list[str]) -> None:
    if argv[:1] == ["--daqp-child"]:
        daqp_child(argv[1], argv[2])
        return
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--no-daqp", action="store_true", help="the step's stages only")
    ap.add_argument("--json", help="write the figures to this file")
    args = ap.parse_args(argv)
    binary = bench_binary()
    result = {}
    for name, random in (("recorded traces", False), ("random states", True)):
        counts = stage_counts(binary, random)
        result[name] = s = summary(counts)
        print(f"\n{name}: {s['steps']} steps, instructions per step (callgrind)")
        print("| stage | p50 | p99 | max |\n|---|---|---|---|")
        for k in (*STAGES, "step"):
            label = "whole step" if k == "step" else k
            print(f"| {label} | {fmt(s[k]['p50'])} | {fmt(s[k]['p99'])} | {fmt(s[k]['max'])} |")
    est = estimator_counts(binary)
    print("\nthe roll estimator, instructions per update (callgrind, 2 000 updates each)")
    print("| gate | p50 | p99 | max |\n|---|---|---|---|")
    for k, c in est.items():
        p = np.percentile(c, [50, 99])
        result[f"estimator {k}"] = {"p50": float(p[0]), "p99": float(p[1]), "max": float(c.max())}
        print(f"| {k} | {fmt(p[0])} | {fmt(p[1])} | {fmt(c.max())} |")
    if not args.no_daqp:
        with tempfile.TemporaryDirectory() as tmp:
            qp_file = pathlib.Path(tmp) / "qps.npz"
            n = recorded_qps(qp_file)
            ours = result["recorded traces"]["QP"]
            print(f"\nthe QP alone, the {n} QPs of the recorded traces, instructions per QP (callgrind)")
            print("| solver | p50 | p99 | max | p50 / rollmpc | failed | max Δ first move N·m |\n|---|---|---|---|---|---|---|")
            print(f"| rollmpc active set (hot, in the step) | {fmt(ours['p50'])} | {fmt(ours['p99'])} | {fmt(ours['max'])} | 1.00 | | |")
            for mode, label in (("hot", "DAQP hot (Model: update + solve)"), ("cold", "DAQP cold (daqp.solve)")):
                c, check = daqp_counts(mode, qp_file)
                if len(c) != n:
                    raise RuntimeError(f"DAQP {mode}: {len(c)} counted solves for {n} QPs")
                p = np.percentile(c, [50, 99])
                result[f"DAQP {mode}"] = {"p50": float(p[0]), "p99": float(p[1]), "max": float(c.max()), **check}
                print(f"| {label} | {fmt(p[0])} | {fmt(p[1])} | {fmt(c.max())} | {p[0] / ours['p50']:.2f} | "
                      f"{check['failed']} | {check['dmove']:.2g} |")
    if args.json:
        pathlib.Path(args.json).write_text(json.dumps(result, indent=1) + "\n")


if __name__ == "__main__":
    main(sys.argv[1:])
