"""What disconnection or disagreement did to a run's decision, and a crowded medium's warning."""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass

from netsim.swarm.simulation import SimResult
from netsim.swarm.verdict import views_per_component
from protocol.base import Agent
from protocol.problem import AllocationProblem, Assignment


@dataclass(frozen=True)
class PartitionReport:
    """What disconnection (or disagreement) did to the decision.

    over_struck / under_struck : target index -> number of UAVs striking it, for
        targets struck by more than N_j, or by some but fewer than N_j.
    decided_alone : UAV indices alone in their network component.
    views : number of distinct final beliefs among live UAVs (1 = agreement).
    knew_disagreement : live UAVs whose agent had evidence that a neighbour ended
        with another view (``knows_disagreement``).
    inconsistent : live UAVs whose own decision is not their entry in the common
        view (only when the views agree).
    per_component : for each component (sorted UAV indices), the assignment its
        members chose, target index -> sorted UAV indices.
    component_views : for each component of ``per_component``, the number of distinct
        views among its live members (0 if none is alive). All ones on a partitioned
        network is the best a swarm can do there: every side agreed within itself.
    """

    over_struck: dict[int, int]
    under_struck: dict[int, int]
    decided_alone: tuple[int, ...]
    views: int
    knew_disagreement: int
    inconsistent: tuple[int, ...]
    per_component: tuple[tuple[tuple[int, ...], dict[int, tuple[int, ...]]], ...]
    component_views: tuple[int, ...]


def partition_report(
    problem: AllocationProblem, assignment: Assignment, agents: list[Agent], sim: SimResult
) -> PartitionReport:
    """The :class:`PartitionReport` of a decision (by UAV and target index).

    Parameters
    ----------
    problem : the allocation problem.
    assignment : the decision the run reports (``RunResult.assignment``).
    agents : the run's agents, by UAV index, in their final state.
    sim : the simulation result (its network's components, and who is alive).

    Returns
    -------
    The report: over- and under-struck targets, lone UAVs, views, and per component
    what its members chose.
    """
    counts = Counter(j for j in assignment if j is not None)
    over = {j: n for j, n in sorted(counts.items()) if n > problem.required[j]}
    under = {j: n for j, n in sorted(counts.items()) if n < problem.required[j]}
    components = sim.network.components
    per_component = []
    for members in components:
        chosen: dict[int, list[int]] = {}
        for k in members:
            if assignment[k] is not None:
                chosen.setdefault(assignment[k], []).append(k)
        per_component.append(
            (tuple(members), {j: tuple(sorted(ks)) for j, ks in sorted(chosen.items())})
        )
    live = [k for k, alive in enumerate(sim.alive) if alive]
    live_views = {agents[k].view for k in live}
    inconsistent: tuple[int, ...] = ()
    if len(live_views) == 1:
        (view,) = live_views
        inconsistent = tuple(k for k in live if agents[k].decision != view[k])
    return PartitionReport(
        over_struck=over,
        under_struck=under,
        decided_alone=tuple(m[0] for m in components if len(m) == 1),
        views=len(live_views),
        knew_disagreement=sum(bool(getattr(agents[k], "knows_disagreement", False)) for k in live),
        inconsistent=inconsistent,
        per_component=tuple(per_component),
        component_views=views_per_component(agents, sim),
    )


COLLISION_WARN_SHARE = 0.5
"""Share of the receptions lost to collisions from which a run warns (:func:`collision_warning`)."""


def collision_warning(receptions: int, collisions: int) -> str | None:
    """The warning for a run whose shared medium lost most receptions to collisions.

    Parameters
    ----------
    receptions : frames that arrived (``SimResult.counters.receptions``).
    collisions : receptions lost to overlapping transmissions (``counters.collisions``).

    Returns
    -------
    ``WARN: ...`` when at least :data:`COLLISION_WARN_SHARE` of the attempted receptions
    collided (a MAC whose frames all overlap, ``--mac aloha`` at a constant latency, say,
    makes every UAV decide on what it knows alone), else None.
    """
    attempts = receptions + collisions
    if not collisions or collisions < COLLISION_WARN_SHARE * attempts:
        return None
    consequence = (
        "no frame was received: every UAV decided alone"
        if not receptions
        else "most UAVs decided on what little they heard"
    )
    return (
        f"WARN: {collisions / attempts:.0%} of receptions collided ({collisions} collisions "
        f"against {receptions} receptions); {consequence}"
    )
