"""The local worker pool that `montecarlo` and `validate` share: results in job order."""
from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor


def pool_map(fn, jobs: list, workers: int = 1, progress=None) -> list:
    """fn over jobs, in this process when workers <= 1, else on that many processes; progress()
    after each result."""
    rows = []
    # never more processes than jobs
    workers = min(workers, len(jobs))
    if workers <= 1:
        for j in jobs:
            rows.append(fn(j))
            if progress:
                progress()
        return rows
    with ProcessPoolExecutor(max_workers=workers) as ex:
        for r in ex.map(fn, jobs):
            rows.append(r)
            if progress:
                progress()
    return rows
