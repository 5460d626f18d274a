"""Parameter sweeps: every cell of scenario x router x parameter point x
seed, each one run, one record per cell (docs/python.md).

``backend="local"`` runs the cells in parallel in Rust (every core, the GIL
released); ``backend="ray"`` makes each cell a Ray task built from the
scenario's TOML text and the cell's overrides, so it runs unchanged on a
multi-machine Ray cluster (``ray.init(address=...)`` before calling).
"""

from __future__ import annotations

import itertools
import json

from ._native import Scenario, run_cells

__all__ = ["sweep", "cells"]


def cells(scenarios, routers, grid=None, seeds=(None,)):
    """The cells in order: scenario-major, then router, parameter point
    (the product of ``grid``'s lists, keys in the order given) and seed.
    Each is ``(scenario_index, router, point, seed)``."""
    grid = dict(grid or {})
    keys = list(grid)
    points = [dict(zip(keys, values)) for values in itertools.product(*(grid[k] for k in keys))]
    out = []
    for i in range(len(scenarios)):
        for router in routers:
            for point in points:
                for seed in seeds:
                    out.append((i, router, point, seed))
    return out


def _overridden(scenario: Scenario, point: dict, seed) -> Scenario:
    overrides = dict(point)
    if seed is not None:
        overrides["scenario.seed"] = int(seed)
    return scenario.with_overrides(overrides) if overrides else scenario


def _record(scenario: Scenario, router: str, point: dict, seed, summary: dict) -> dict:
    return {"scenario": scenario.name, "router": router, **point, "seed": seed, **summary}


def _ray_cell(toml_text: str, name: str, router: str, point: dict, seed) -> str:
    """One cell, as a Ray task runs it: from TOML text, on any machine."""
    scenario = _overridden(Scenario.from_toml(toml_text, name), point, seed)
    return run_cells([(scenario, router)], 1)[0]


def sweep(scenarios, routers=("potential",), grid=None, seeds=(None,), backend: str = "local", threads=None):
    """Runs every cell and returns one record (a dict) per cell, in
    :func:`cells` order: ``scenario`` (name), ``router``, the grid's keys
    with the cell's values, ``seed``, then every key of ``summary.json``.

    ``scenarios``: ``Scenario`` objects or paths; ``routers``: built-in
    router names (``"potential"``, ``"centroid"``, ``"lspi"``, ...);
    ``grid``: ``{"router.coverage_radius": [0.8, 1.0, 1.2], ...}`` (dotted
    keys as in ``Scenario.with_overrides``); ``seeds``: scenario seeds
    (``None`` keeps the file's). The local and Ray backends give the same
    records, apart from ``wall_time``.
    """
    scenarios = [s if isinstance(s, Scenario) else Scenario.load(str(s)) for s in scenarios]
    todo = cells(scenarios, list(routers), grid, list(seeds))
    built = [(_overridden(scenarios[i], point, seed), router) for i, router, point, seed in todo]
    if backend == "local":
        summaries = run_cells(built, threads)
    elif backend == "ray":
        import ray

        if not ray.is_initialized():
            ray.init()
        remote = ray.remote(_ray_cell)
        futures = [
            remote.remote(scenarios[i].to_toml(), scenarios[i].name, router, point, seed)
            for i, router, point, seed in todo
        ]
        summaries = ray.get(futures)
    else:
        raise ValueError(f"backend {backend!r}, expected 'local' or 'ray'")
    return [
        _record(scenarios[i], router, point, seed, json.loads(text))
        for (i, router, point, seed), text in zip(todo, summaries)
    ]
