"""skyrelay: a team of ground mobile sensors and an aerial mobile router that
keeps them connected, simulated by a Rust core (docs/python.md).

- ``Scenario.load(path)``, ``Scenario.from_toml(text)``, ``scenario.to_toml()``,
  ``scenario.with_overrides({"router.coverage_radius": 1.2})``; scenarios
  pickle as their TOML text.
- ``run(scenario, router=None, integrator=None)`` -> ``Run`` with numpy arrays
  (``t``, ``sensors``, ``routers``, ``covered``, ``connected``, ``reward``) and
  ``summary``; ``run.write(dir)`` writes a run directory for ``skyrelay plot``.
  ``router`` is a built-in name or your own callable ``router(obs) -> (ax, ay)``.
- ``generate(count, seed)`` draws random valid scenarios.
- ``skyrelay.envs``: ``RouterEnv`` (Gymnasium, registered as
  ``"skyrelay/Router-v0"``), ``RouterVectorEnv``, ``parallel_env`` (PettingZoo).
- ``sweep(scenarios, routers, grid, seeds, backend="local" | "ray")``.
"""

from ._native import Run, Scenario, __version__, generate, run
from .sweep import sweep

__all__ = ["Run", "Scenario", "generate", "run", "sweep", "__version__"]


def _register():
    try:
        import gymnasium
    except ImportError:  # gymnasium is a dependency; tolerate its absence.
        return
    if "skyrelay/Router-v0" not in gymnasium.registry:
        gymnasium.register(id="skyrelay/Router-v0", entry_point="skyrelay.envs:RouterEnv")


_register()
