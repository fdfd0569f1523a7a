"""Monte Carlo over an uncertain plant: reproducible whatever the workers, local or on Dask."""

import pytest

from cli_helpers import run_cli
from rollmpc.studies import montecarlo as mc

pytestmark = pytest.mark.slow


def test_draws_cover_the_stated_ranges():
    d = [mc.draw(3, i) for i in range(200)]
    assert all(0.9 <= x.mass_scale <= 1.1 and abs(x.h_cg - 0.747) <= 0.05 + 1e-12 and 0.8 <= x.i_xx_scale <= 1.2
               and 0.8 <= x.friction <= 1.1 and 0.8 <= x.stiffness_scale <= 1.2 and x.noise_scale == 2.0 for x in d)
    assert mc.draw(3, 5) == mc.draw(3, 5) and mc.draw(3, 5) != mc.draw(4, 5)
    p = d[0].plant()
    assert p.m == pytest.approx(2270.0 * d[0].mass_scale)


def test_wilson_interval():
    lo, hi = mc.wilson(8, 10)
    assert lo < 0.8 < hi and 0.4 < lo and hi < 1.0
    assert mc.wilson(10, 10)[1] == 1.0 and mc.wilson(0, 10)[0] == 0.0


def test_same_seed_same_results_whatever_the_workers():
    a = mc.run(2, seed=11, workers=1)
    b = mc.run(2, seed=11, workers=2)
    assert a == b
    s = mc.summary(a)
    passed = sum(not r["two_inch_lift_on"] for r in a)
    assert s["runs"] == 2 and s["pass_rate_on"] == passed / 2
    lo, hi = s["pass_rate_on_ci95"]
    assert (lo, hi) == mc.wilson(passed, 2) and lo <= passed / 2 <= hi


def test_dask_local_cluster_equals_the_local_run():
    distributed = pytest.importorskip("distributed")
    local = mc.run(2, seed=5, workers=1)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                  dashboard_address=None) as cluster:
        remote = mc.run(2, seed=5, dask_scheduler=cluster.scheduler_address)
    assert remote == local


def test_cli_montecarlo(tmp_path):
    r = run_cli("montecarlo", "--runs", "2", "--workers", "2", "--out", tmp_path / "mc", "--json", timeout=300)
    assert r.returncode == 0, r.stderr
    import json
    d = json.loads(r.stdout.strip().splitlines()[-1])
    assert d["runs"] == 2 and len(d["pass_rate_on_ci95"]) == 2
    assert (tmp_path / "mc" / "montecarlo.csv").read_text().count("\n") == 3
    assert (tmp_path / "mc" / "montecarlo.png").stat().st_size > 1000
    bad = run_cli("montecarlo", "--runs", "0", "--out", tmp_path / "x", timeout=None)
    assert bad.returncode == 2 and "--runs" in bad.stderr and "Traceback" not in bad.stderr
