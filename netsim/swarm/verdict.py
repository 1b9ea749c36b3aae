"""How a decision ended, and what it decided: the verdict on a swarm's agents.

What "converged" means (:func:`judge`). "Converged" is a claim about the
decision, not the traffic. The simulator stops when every live UAV's agent is
finished and nothing is in flight; the run *converged* only if, in addition,

1. every live UAV holds the same view of the whole decision, and its own decision
   is its entry in that view;
2. every UAV the decision uses was alive when it committed (a UAV killed before
   its commit cannot be in the decision; one killed after it can, and its strike
   is lost in flight);
3. the decision breaks no structural constraint: no target attacked by more or
   fewer than N_j UAVs, no infeasible pair. (Eq. 7's priority is a matter of
   quality, not of structure: it is reported among the violations but does not
   make a decision invalid.)

Every other ending has its own :class:`EndReason`. Under total loss or a partition
each UAV still reaches a final local decision (the protocols guarantee it), but
the swarm has not agreed: ``disagreement``.

The same judge serves the run's first decision and every restrike wave
(:class:`Decision`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from enum import StrEnum

from analysis.objective import violations
from netsim.swarm.mobility import SwarmMotion
from netsim.swarm.simulation import SimResult
from protocol.base import Agent
from protocol.problem import AllocationProblem, Assignment


class EndReason(StrEnum):
    """Why a run ended, judged on its decision (module docstring)."""

    CONVERGED = "converged"
    """Agreed, consistent, alive at commit and structurally valid."""
    DISAGREEMENT = "disagreement"
    """Every live agent finished, but their views differ, or a UAV's own decision is
    not its entry in the common view."""
    INVALID_DECISION = "invalid_decision"
    """Agreed, but the decision breaks a structural constraint or uses a UAV that died
    before it committed."""
    TIME_BOUND = "time_bound"
    """``until_s`` was reached while some live agent was still deciding."""
    STALLED = "stalled"
    """Nothing was left to happen, yet some live agent was unfinished."""
    NO_UAV_ALIVE = "no_uav_alive"
    """Every UAV was killed."""


@dataclass(frozen=True)
class Verdict:
    """How a run ended (:func:`judge`): the reason, and what is wrong, in words."""

    end_reason: EndReason
    problems: tuple[str, ...]

    @property
    def converged(self) -> bool:
        return self.end_reason is EndReason.CONVERGED


@dataclass(frozen=True, eq=False)
class Decision:
    """One decision of a swarm (:func:`~netsim.runner.wiring.decide`): the run's first, or a
    restrike wave's.

    ``assignment`` is :func:`decided_assignment`'s; ``motion`` is where the UAVs were
    while they decided, and the source of their fresh gains.
    """

    motion: SwarmMotion
    agents: list[Agent]
    sim: SimResult
    verdict: Verdict
    assignment: Assignment


def judge(problem: AllocationProblem, agents: Sequence[Agent], sim: SimResult) -> Verdict:
    """Decide how a run ended, on its decision (module docstring, "What converged means").

    Parameters
    ----------
    problem : the allocation problem.
    agents : the run's agents, by UAV index, in their final state.
    sim : the simulation result.

    Returns
    -------
    A :class:`Verdict`; ``problems`` says in words what is wrong (ids 1-based).
    """
    uid, tid = problem.uav_ids, problem.target_ids
    live = [k for k, alive in enumerate(sim.alive) if alive]
    if not live:
        return Verdict(EndReason.NO_UAV_ALIVE, ("every UAV was killed",))
    if not sim.converged:
        reason = EndReason(str(sim.end_reason))
        return Verdict(reason, (f"the decision phase ended at the {reason} with UAVs deciding",))
    views = {agents[k].view for k in live}
    if len(views) > 1:
        problem_text = f"{len(views)} different views of the decision"
        within = views_per_component(agents, sim)
        if len(within) > 1 and max(within) <= 1:
            # A split network cannot agree; say that each side did, where it did.
            problem_text += f"; each of the {len(within)} components of t = 0 agreed in itself"
        return Verdict(EndReason.DISAGREEMENT, (problem_text,))
    (view,) = views
    inconsistent = [k for k in live if agents[k].decision != view[k]]
    if inconsistent:
        names = ", ".join(f"UAV {uid[k]}" for k in inconsistent)
        return Verdict(
            EndReason.DISAGREEMENT, (f"{names} committed to other targets than the common view",)
        )
    problems = []
    committed_at_death = sim.decisions
    for k, alive in enumerate(sim.alive):
        if not alive and view[k] is not None and committed_at_death[k] != view[k]:
            problems.append(
                f"UAV {uid[k]} is in the decision for target {tid[view[k]]} but was killed "
                "before it committed"
            )
    problems += violations(problem, view, priority=False)
    if problems:
        return Verdict(EndReason.INVALID_DECISION, tuple(problems))
    return Verdict(EndReason.CONVERGED, ())


def views_per_component(agents: Sequence[Agent], sim: SimResult) -> tuple[int, ...]:
    """The number of distinct views among the live UAVs of each component of t = 0.

    Parameters
    ----------
    agents : the run's agents, by UAV index, in their final state.
    sim : the simulation result (its network's components, and who is alive).

    Returns
    -------
    One count per component of ``sim.network.components``, in that order (0 where no
    member is alive).
    """
    return tuple(
        len({agents[k].view for k in members if sim.alive[k]}) for members in sim.network.components
    )


def decided_assignment(agents: Sequence[Agent], sim: SimResult, verdict: Verdict) -> Assignment:
    """The decision a run reports (``RunResult.assignment``), by UAV index.

    Converged: the swarm's common view. A UAV killed after committing keeps its entry
    when the swarm still counts it (``judge`` checked that its commitment is the view's),
    and drops out when the swarm released its team after it died: its promise was never
    carried out (a UAV promises in the CONFIRM round, before it can know that every
    teammate did). Otherwise there is no common decision, and each UAV's own last
    commitment is reported (what each would fly).
    """
    if verdict.converged:
        live = next(k for k, alive in enumerate(sim.alive) if alive)
        return agents[live].view
    return sim.decisions
