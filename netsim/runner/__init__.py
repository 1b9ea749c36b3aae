"""The run: one configuration in, one result out, the swarm wired from its layers below.

The ns-3 "helper" layer of ``netsim``: it owns no model of its own, only the wiring of the
radio (:mod:`netsim.radio`), the flight (:mod:`netsim.flight`) and the swarm at work
(:mod:`netsim.swarm`) from a :class:`RunConfig`. Read in this order:

- :mod:`~netsim.runner.config`: :class:`RunConfig`, every knob of a run, and the digests
  that name a scenario and a run;
- :mod:`~netsim.runner.checks`: the configuration checked before any work;
- :mod:`~netsim.runner.wiring`: :func:`run` and :func:`~netsim.runner.wiring.decide`, the
  agents built for a protocol, the decision, the mission;
- :mod:`~netsim.runner.report`: what a partition or a disagreement did to the decision;
- :mod:`~netsim.runner.document`: :class:`RunResult` and its JSON document.

``RunConfig``, ``RunResult`` and ``run`` are the public API (``netsim.run``); every other
name is imported from its module.
"""

from netsim.runner.config import RunConfig
from netsim.runner.document import RunResult
from netsim.runner.wiring import run

__all__ = ["RunConfig", "RunResult", "run"]
