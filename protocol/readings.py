"""The public parameters of DCSDM's rules (:class:`Rules`): the exchange
(:class:`Variant`), the rejoin budget, and how the rules read four points the paper leaves
open (:class:`Reading`, named on the command line; docs/readings.md). The rules themselves
are ``protocol.dcsdm``'s docstring, "The rules, as numbered steps"."""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum


class Variant(StrEnum):
    """Which exchange the UAVs run (``protocol.dcsdm``'s docstring, "Two variants")."""

    PAPER = "paper"
    VECTOR = "vector"


class Invite(StrEnum):
    """Whom a spokesperson invites (:class:`Reading`)."""

    BIDDERS = "bidders"
    ELIGIBLE = "eligible"


class Passes(StrEnum):
    """How often a target unfilled at an epoch's end is offered again (:class:`Reading`)."""

    EPOCHS = "epochs"
    SINGLE = "single"


class SetAside(StrEnum):
    """Which target an epoch that commits nothing sets aside (:class:`Reading`)."""

    LOWEST_VALUE = "lowest-value"
    MOST_MISSING = "most-missing"


@dataclass(frozen=True)
class Reading:
    """How the rules read four points the paper leaves open (docs/readings.md).

    invite : ``bidders`` (default): a spokesperson ranks only the UAVs that bid on its
        target in the round it won it; ``eligible``: every UAV still competing then
        that is eligible for the target, ranked by its Eq. 20 competitiveness for it
        (each bid carries the author's competitiveness for its other options).
    passes : ``epochs`` (default): an epoch that commits nothing sets one target aside
        and the others are offered again (step 7); ``single``: every target is offered
        in one epoch of its tier only, the paper's "two cycles" (an epoch that finds a
        UAV absent is still repeated: that is fault handling, not a reading).
    set_aside : with ``epochs``, the target an epoch that commits nothing sets aside:
        ``lowest-value`` (default: lowest V_j, then highest index, Eq. 7's order) or
        ``most-missing`` (the one its team is furthest from filling, N_j minus the
        spokesperson and members it gathered; ties as ``lowest-value``). ``single-pass``
        sets nothing aside and takes only the default.
    resign : False (default): a spokesperson keeps a target it cannot fill for the
        epoch; True: it resigns at once when fewer than ``N_j - 1`` other UAVs are
        ranked for the target, and competes again in the next BID round (never again
        for that target in the epoch, which stays available to the others).
    tiers : True (default): Eq. 7 as tiers of the decision when sum N_j > N_u (step 1);
        False: every target in one tier.

    Its :attr:`name` and :meth:`parse` are the names of the command line: the
    non-default choices among :data:`READING_NAMES`, joined by ``+``, or ``default``.
    """

    invite: Invite = Invite.BIDDERS
    passes: Passes = Passes.EPOCHS
    resign: bool = False
    tiers: bool = True
    set_aside: SetAside = SetAside.LOWEST_VALUE

    def __post_init__(self) -> None:
        object.__setattr__(self, "invite", Invite(self.invite))
        object.__setattr__(self, "passes", Passes(self.passes))
        object.__setattr__(self, "set_aside", SetAside(self.set_aside))
        if self.passes is Passes.SINGLE and self.set_aside is not SetAside.LOWEST_VALUE:
            raise ValueError("single-pass sets no target aside: leave set-aside-most-missing out")
        for name in ("resign", "tiers"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"{name} must be True or False, got {getattr(self, name)!r}")

    @property
    def name(self) -> str:
        """The reading's command-line name: its non-default choices, or ``default``."""
        default = Reading()
        chosen = [
            token
            for token, (field_name, value) in READING_NAMES.items()
            if value != getattr(default, field_name) and getattr(self, field_name) == value
        ]
        return "+".join(chosen) or DEFAULT_READING

    @classmethod
    def parse(cls, text: str) -> Reading:
        """The reading named ``text``: ``default``, or choices of :data:`READING_NAMES`
        joined by ``+`` (``single-pass+invite-eligible``).

        Raises
        ------
        ValueError : an unknown name, or two choices for one point.
        """
        if text.strip() == DEFAULT_READING:
            return cls()
        chosen: dict[str, object] = {}
        for token in text.split("+"):
            token = token.strip()
            if token not in READING_NAMES:
                known = ", ".join((DEFAULT_READING, *READING_NAMES))
                raise ValueError(f"unknown DCSDM reading {token!r} (choose from {known})")
            field_name, value = READING_NAMES[token]
            if chosen.get(field_name, value) != value:
                raise ValueError(f"DCSDM reading {text!r} makes two choices for {field_name}")
            chosen[field_name] = value
        return cls(**chosen)  # type: ignore[arg-type]


DEFAULT_READING = "default"
"""The name of today's reading, :class:`Reading`'s defaults."""

READING_NAMES: dict[str, tuple[str, object]] = {
    "invite-bidders": ("invite", Invite.BIDDERS),
    "invite-eligible": ("invite", Invite.ELIGIBLE),
    "epochs": ("passes", Passes.EPOCHS),
    "single-pass": ("passes", Passes.SINGLE),
    "stay": ("resign", False),
    "resign": ("resign", True),
    "tiers": ("tiers", True),
    "no-tiers": ("tiers", False),
    "set-aside-lowest-value": ("set_aside", SetAside.LOWEST_VALUE),
    "set-aside-most-missing": ("set_aside", SetAside.MOST_MISSING),
}
"""Command-line name -> (:class:`Reading` field, value), two choices per point."""


@dataclass(frozen=True)
class Rules:
    """The public parameters every copy of the state machine shares.

    variant : the exchange (:class:`Variant`), default ``paper``.
    max_rejoins : how often one UAV may be readmitted after being found absent,
        default 2. Bounds the run (``protocol.dcsdm``'s
        docstring, "Termination").
    reading : how the paper's open points are read (:class:`Reading`), default today's.
        ``vector`` takes only ``passes``, ``set_aside`` and ``tiers``: it invites every
        eligible UAV and closes a target with too few of them before it elects, so
        ``invite`` and ``resign`` have one reading there.
    """

    variant: Variant = Variant.PAPER
    max_rejoins: int = 2
    reading: Reading = Reading()

    def __post_init__(self) -> None:
        if not isinstance(self.max_rejoins, int) or self.max_rejoins < 0:
            raise ValueError(f"max_rejoins must be an integer >= 0, got {self.max_rejoins!r}")
        object.__setattr__(self, "variant", Variant(self.variant))
        if not isinstance(self.reading, Reading):
            raise ValueError(f"reading must be a Reading, got {self.reading!r}")
        if self.variant is Variant.VECTOR and (
            self.reading.invite is not Invite.BIDDERS or self.reading.resign
        ):
            raise ValueError(
                "the vector variant already invites every eligible UAV and never keeps a "
                "target it cannot fill: invite-eligible and resign are readings of paper only"
            )
