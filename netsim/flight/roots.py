"""A root of a smooth function in a bracket, by Brent's method.

The kinematics solve two kinds of scalar equations: the turn angle of the paper's
triangle O-A-B (:func:`netsim.flight.kinematics.phi_max_rad`) and the instant within an
integrator step at which a UAV touches the ground or passes its closest approach. Both
come with a bracket ``[a, b]`` whose ends have ``f`` of opposite sign, and both
functions are smooth there. This module finds such roots without importing scipy,
which costs a third of a second that ``netsim run`` would otherwise pay.

The method (Brent 1973, *Algorithms for Minimization without Derivatives*, ch. 4)
------------------------------------------------------------------------------------
Keep a bracket ``[best, other]`` with ``f(best)`` and ``f(other)`` of opposite sign and
``|f(best)| <= |f(other)|``, so ``best`` is the current estimate. Each step proposes a
point by interpolation, from the last two or three estimates:

* inverse quadratic interpolation: the quadratic ``x(y)`` through three points
  ``(f(x), x)`` evaluated at ``y = 0``; fast (order about 1.84) near a simple root;
* the secant: the line through two points, when only two distinct ones are at hand.

Interpolation alone can crawl or jump outside the bracket, so a proposal is accepted
only if it lands between ``best`` and three quarters of the way to ``other``, and if
the step is less than half the step before last. Otherwise the step is a bisection.
The second rule is what makes Brent's method safe: interpolation steps that do not
shrink at least geometrically give way to bisection, so the bracket never shrinks
much slower than bisection's (at worst a constant factor more evaluations), yet near
a simple root interpolation takes over and converges superlinearly. A step is never
shorter than the tolerance, so every evaluation makes progress even when the
interpolation would stall next to ``best``.

Tolerance and guarantees
------------------------
The iteration stops when the bracket is at most ``xtol + rtol * |best|`` long (or
``f(best)`` is exactly 0) and returns ``best``: a sign change of ``f`` lies within that
distance of the returned point. These are the tolerances and the stopping rule of
``scipy.optimize.brentq``, with its defaults, so a call site can switch without a change
of meaning. A continuous ``f`` has a root there; a discontinuous one has a jump. With
several roots in the bracket, any one of them may be returned.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable

EPS = sys.float_info.epsilon

DEFAULT_XTOL = 2e-12
"""Absolute tolerance on the root (in the unit of ``x``): scipy's ``brentq`` default."""

DEFAULT_RTOL = 4 * EPS
"""Relative tolerance on the root: scipy's ``brentq`` default, also the smallest allowed.
Below a few ulps the minimum step would round to nothing at ``|x|``."""

DEFAULT_MAX_ITERATIONS = 100
"""Evaluations of ``f`` allowed besides the two ends (``brentq``'s default). Bisection
alone reaches the default tolerance from a bracket of 2^60 tolerances in 60."""


def bracketed_root(
    f: Callable[[float], float],
    a: float,
    b: float,
    *,
    xtol: float = DEFAULT_XTOL,
    rtol: float = DEFAULT_RTOL,
    max_iterations: int = DEFAULT_MAX_ITERATIONS,
) -> float:
    """A root of ``f`` between ``a`` and ``b``, by Brent's method (module docstring).

    Parameters
    ----------
    f : a function of one float, returning a float; called once per iteration.
    a, b : the ends of the bracket, in either order; ``f(a)`` and ``f(b)`` must differ
        in sign, or one of them be 0.
    xtol, rtol : the returned ``x`` is within ``xtol + rtol * |x|`` of a sign change of
        ``f``. ``xtol > 0``, ``rtol >= 4 * machine epsilon``.
    max_iterations : most evaluations of ``f`` besides the two ends (>= 1).

    Returns
    -------
    The root estimate as a float: ``a`` or ``b`` itself when ``f`` is 0 there.

    Raises
    ------
    ValueError : ``f(a)`` and ``f(b)`` have the same sign (no bracket), ``f`` returned
        NaN, or a tolerance or ``max_iterations`` is out of range.
    RuntimeError : the tolerance was not reached within ``max_iterations`` evaluations.
    """
    if not xtol > 0.0:
        raise ValueError(f"xtol must be > 0, got {xtol}")
    if not rtol >= DEFAULT_RTOL:
        raise ValueError(f"rtol must be >= 4 * machine epsilon ({DEFAULT_RTOL:.3g}), got {rtol}")
    if max_iterations < 1:
        raise ValueError(f"max_iterations must be >= 1, got {max_iterations}")
    a, b = float(a), float(b)
    fa, fb = _value(f, a), _value(f, b)
    if fa == 0.0:
        return a
    if fb == 0.0:
        return b
    if (fa > 0.0) == (fb > 0.0):
        raise ValueError(
            f"f(a) and f(b) must have opposite signs to bracket a root: "
            f"f({a!r}) = {fa!r}, f({b!r}) = {fb!r}"
        )

    # `best` and `other` bracket the root; `last` is the previous `best` (the third point
    # of the interpolation; equal to `other` when only two distinct points are known).
    best, f_best = b, fb
    other, f_other = a, fa
    last, f_last = other, f_other
    # The step just taken and the one before it: the second is Brent's yardstick.
    step = step_before = best - other
    for evaluations in range(max_iterations + 1):
        if abs(f_other) < abs(f_best):
            # Keep `best` the end with the smaller |f|; the old best becomes the
            # interpolation's other point, so two distinct points remain (secant).
            last, f_last = best, f_best
            best, f_best, other, f_other = other, f_other, best, f_best
        tol = 0.5 * (xtol + rtol * abs(best))
        half = 0.5 * (other - best)
        if abs(half) <= tol:
            return best
        if evaluations == max_iterations:
            break

        proposal = None
        if abs(step_before) >= tol and abs(f_last) > abs(f_best):
            # The last step was not negligible and improved |f|: interpolation is
            # worth a try.
            proposal = _interpolation_step(best, f_best, last, f_last, other, f_other)
            # Accept only a step towards `other` of at most 3/4 of the bracket (less
            # the tolerance, so the new point does not land on `other`), and less than
            # half the step before last. A step of 0 (the product underflowed) becomes
            # the minimum step below. Written so that a NaN proposal fails.
            limit = min(1.5 * abs(half) - 0.5 * tol, 0.5 * abs(step_before))
            if proposal is not None and not (proposal * half >= 0.0 and abs(proposal) < limit):
                proposal = None
        if proposal is None:
            step = step_before = half
        else:
            step_before, step = step, proposal

        last, f_last = best, f_best
        # Never a step shorter than the tolerance: it would not tell the two ends of
        # the final bracket apart.
        best += step if abs(step) > tol else math.copysign(tol, half)
        f_best = _value(f, best)
        if f_best == 0.0:
            return best
        if (f_best > 0.0) == (f_other > 0.0):
            # The root is now between the new point and the previous one: that becomes
            # the other end, and the bracket's shrinkage restarts Brent's yardstick.
            other, f_other = last, f_last
            step = step_before = best - other
    raise RuntimeError(
        f"no root within tolerance after {max_iterations} evaluations: "
        f"bracket [{min(best, other)!r}, {max(best, other)!r}]"
    )


def _interpolation_step(
    best: float, f_best: float, last: float, f_last: float, other: float, f_other: float
) -> float | None:
    """Step from ``best`` to the interpolated root: inverse quadratic, else secant.

    The three points must have pairwise distinct ``f`` for the inverse quadratic (the
    quadratic ``x(y)`` through them exists); with ``last`` equal to ``other``, or two
    equal values, the secant through ``best`` and ``last`` is used. ``f_last !=
    f_best`` holds (the caller requires ``|f_last| > |f_best|``). None if the arithmetic
    overflows; the caller then bisects.
    """
    try:
        if last != other and f_other != f_last and f_other != f_best:
            # Lagrange form of x(y) at y = 0, relative to `best` (whose own term is 0).
            via_last = f_best * f_other / ((f_last - f_best) * (f_last - f_other))
            via_other = f_best * f_last / ((f_other - f_best) * (f_other - f_last))
            return (last - best) * via_last + (other - best) * via_other
        return -f_best * (best - last) / (f_best - f_last)
    except (OverflowError, ZeroDivisionError):
        return None


def _value(f: Callable[[float], float], x: float) -> float:
    """``f(x)`` as a float; ValueError on NaN, which would break the sign invariant."""
    y = float(f(x))
    if math.isnan(y):
        raise ValueError(f"f returned NaN at x = {x!r}")
    return y
