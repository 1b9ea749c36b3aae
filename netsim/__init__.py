"""uav-netsim: what communication does to distributed UAV-swarm strike decisions.

``netsim`` owns time, physics and transport: the SimPy network simulator, channel
models, UAV hosts, kinematics, flight, Rerun recording and the ``netsim`` CLI.

The Python API is the CLI's, one call per run::

    import netsim

    result = netsim.run(netsim.RunConfig(scenario="swarmA", loss=0.2, seed=3))
    result.converged, result.end_reason  # judged on the decision, not the traffic
    result.teams                         # {target id: [UAV ids]}, ids as in the CLI
    result.to_json()                     # the `netsim run --json` document

``RunConfig`` takes every option of ``netsim run`` (units in the names) and a scenario
as a built-in name, a TOML path or a :class:`scenarios.model.Scenario`. ``run`` and
``RunConfig`` are imported on first use, so ``import netsim`` (and ``netsim --help``)
stays fast.
"""

from typing import Any

from netsim.version import __version__

__all__ = ["RunConfig", "RunResult", "__version__", "run"]


def __getattr__(name: str) -> Any:
    """``netsim.run``, ``netsim.RunConfig`` and ``netsim.RunResult``, imported lazily."""
    if name in ("run", "RunConfig", "RunResult"):
        from netsim import runner

        return getattr(runner, name)
    raise AttributeError(f"module 'netsim' has no attribute {name!r}")
