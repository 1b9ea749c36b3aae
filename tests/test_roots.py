"""Brent's method (netsim.flight.roots) against scipy's brentq, which it replaces.

Both implement the same algorithm with the same tolerances, so on a function with one
root in the bracket they must return points within the tolerance of each other and
need about as many evaluations. With several roots they may pick different ones; then
each must be within the tolerance of a true root.
"""

from __future__ import annotations

import itertools
import math

import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq

from netsim.flight.roots import DEFAULT_RTOL, DEFAULT_XTOL, bracketed_root


class Counted:
    """A function that counts its evaluations."""

    def __init__(self, f):
        self.f = f
        self.calls = 0

    def __call__(self, x: float) -> float:
        self.calls += 1
        return self.f(x)


def both(f, a, b, **tolerances):
    """(root, evaluations) of bracketed_root and of brentq on the same problem."""
    ours, theirs = Counted(f), Counted(f)
    x = bracketed_root(ours, a, b, **tolerances)
    options = {"xtol": tolerances.get("xtol", DEFAULT_XTOL)}
    options["rtol"] = tolerances.get("rtol", DEFAULT_RTOL)
    options["maxiter"] = tolerances.get("max_iterations", 100)
    y = brentq(theirs, a, b, **options)
    return (x, ours.calls), (y, theirs.calls)


def tol(x: float, xtol: float = DEFAULT_XTOL, rtol: float = DEFAULT_RTOL) -> float:
    return xtol + rtol * abs(x)


def step(x: float) -> float:
    return -1.0 if x < 1.0 / 3.0 else 1.0


def flat(x: float) -> float:
    """exp(-1/d^2) with the sign of d = x - 0.4: exactly 0 within 0.036 of 0.4."""
    d = x - 0.4
    return 0.0 if d == 0.0 else math.copysign(math.exp(-1.0 / (d * d)), d)


# name: (f, a, b, the root or None when several roots are in the bracket)
ONE_ROOT = {
    "cubic": (lambda x: x**3 - 2.0, 0.0, 3.0, 2.0 ** (1 / 3)),
    "reversed bracket": (lambda x: x**3 - 2.0, 3.0, 0.0, 2.0 ** (1 / 3)),
    "cos x = x": (lambda x: math.cos(x) - x, 0.0, 1.0, 0.7390851332151607),
    "exponential": (lambda x: math.exp(x) - 1e6, 0.0, 50.0, math.log(1e6)),
    "infinite at an end": (
        lambda x: math.exp(x) - 2.0 if x < 700.0 else math.inf,
        -800.0,
        800.0,
        math.log(2.0),
    ),
    "steep": (lambda x: math.atan(1e9 * (x - 0.3)), 0.0, 1.0, 0.3),
    "saturated": (lambda x: math.tanh(1e4 * (x - 0.3)), 0.0, 1.0, 0.3),
    "discontinuous": (step, 0.0, 1.0, 1.0 / 3.0),
    "triple root": (lambda x: (x - 0.7) ** 3, 0.0, 1.0, 0.7),
    "large root": (lambda x: x - 1e10, 0.0, 1e12, 1e10),
    "tiny root": (lambda x: x - 1e-13, -1.0, 1.0, 1e-13),
    "pole in the bracket": (lambda x: 1.0 / (x - 0.5) if x != 0.5 else math.inf, 0.0, 1.0, 0.5),
}


@pytest.mark.parametrize("name", sorted(ONE_ROOT))
def test_one_root_is_brentqs_to_the_tolerance_and_costs_no_more(name):
    f, a, b, root = ONE_ROOT[name]
    (x, calls), (y, their_calls) = both(f, a, b)
    assert abs(x - root) <= tol(root) + 1e-15 * abs(root)
    assert abs(x - y) <= 2.0 * tol(root)
    assert calls <= 2 * their_calls + 2


@pytest.mark.parametrize(
    ("f", "a", "b", "roots"),
    [
        (lambda x: math.sin(20.0 * x), 0.1, 3.0, [k * math.pi / 20.0 for k in range(1, 20)]),
        (lambda x: math.prod(x - k for k in range(1, 10)), 0.5, 9.5, list(range(1, 10))),
        (lambda x: (x - 0.25) * (x - 0.5) * (x - 0.75), 0.0, 1.0, [0.25, 0.5, 0.75]),
    ],
    ids=["sin 20x", "nine roots", "three roots"],
)
def test_several_roots_any_one_within_the_tolerance(f, a, b, roots):
    (x, calls), (_, their_calls) = both(f, a, b)
    assert min(abs(x - r) for r in roots) <= tol(x) + 1e-15
    assert calls <= 2 * their_calls + 2


def test_a_flat_function_returns_a_true_zero():
    (x, calls), (_, their_calls) = both(flat, 0.0, 1.0)
    assert flat(x) == 0.0
    assert calls <= 2 * their_calls + 2


@pytest.mark.parametrize(("a", "b"), [(0.0, 1.0), (-1.0, 0.0), (1.0, 0.0)])
def test_a_root_at_an_end_is_that_end_after_two_evaluations(a, b):
    f = Counted(lambda x: x)
    assert bracketed_root(f, a, b) == 0.0
    assert f.calls == 2


@pytest.mark.parametrize("xtol", [1e-3, 1e-8, 1e-14, 1e-300])
def test_the_tolerance_is_met_on_a_jump(xtol):
    x = bracketed_root(step, 0.0, 1.0, xtol=xtol)
    assert abs(x - 1.0 / 3.0) <= xtol + DEFAULT_RTOL * abs(x)


def test_a_coarser_tolerance_needs_fewer_evaluations():
    fine, coarse = Counted(step), Counted(step)
    bracketed_root(fine, 0.0, 1.0, xtol=1e-12)
    bracketed_root(coarse, 0.0, 1.0, xtol=1e-3)
    assert coarse.calls < fine.calls


@pytest.mark.parametrize(
    ("f", "a", "b"),
    [
        (lambda x: x * x + 1.0, -1.0, 1.0),  # no root at all
        (lambda x: x * x - 0.25, -1.0, 1.0),  # two roots, no sign change
        (lambda x: -1.0, 0.0, 1.0),
        (lambda x: x - 2.0, 0.0, 1.0),
        (lambda x: x, 1.0, 1.0),  # an empty bracket
    ],
)
def test_a_bracket_without_sign_change_is_a_value_error_like_brentq(f, a, b):
    with pytest.raises(ValueError, match="opposite signs"):
        bracketed_root(f, a, b)
    with pytest.raises(ValueError):
        brentq(f, a, b)


def test_nan_is_a_value_error():
    with pytest.raises(ValueError, match="NaN"):
        bracketed_root(lambda x: math.nan, 0.0, 1.0)
    with pytest.raises(ValueError, match="NaN"):
        bracketed_root(lambda x: math.nan if 0.2 < x < 0.8 else x - 0.5, 0.0, 1.0)


@pytest.mark.parametrize(
    "options",
    [{"xtol": 0.0}, {"xtol": -1.0}, {"xtol": math.nan}, {"rtol": 1e-17}, {"max_iterations": 0}],
)
def test_tolerances_out_of_range_are_value_errors(options):
    with pytest.raises(ValueError):
        bracketed_root(lambda x: x - 0.5, 0.0, 1.0, **options)


def test_too_few_iterations_is_a_runtime_error_never_a_hang():
    f = Counted(lambda x: x**3 - 2.0)
    with pytest.raises(RuntimeError, match="3 evaluations"):
        bracketed_root(f, 0.0, 3.0, max_iterations=3)
    assert f.calls == 2 + 3


@pytest.mark.parametrize("order", [5, 9])
def test_a_high_order_root_is_slow_but_found(order):
    # f' and f'' vanish at the root: interpolation crawls, and Brent's safeguards need
    # about 100 evaluations (100 and 109 besides the ends), in both implementations.
    def f(x):
        return (x - 0.7) ** order

    (x, calls), (_, their_calls) = both(f, 0.0, 1.0, max_iterations=500)
    assert abs(x - 0.7) <= tol(0.7)
    assert calls <= 2 * their_calls + 2


def test_a_ninth_order_root_exhausts_the_default_budget_as_in_brentq():
    def f(x):
        return (x - 0.7) ** 9

    with pytest.raises(RuntimeError, match="100 evaluations"):
        bracketed_root(f, 0.0, 1.0)
    with pytest.raises(RuntimeError):
        brentq(f, 0.0, 1.0)


# ------------------------------------------------------------ random problems


@settings(max_examples=300, deadline=None)
@given(
    first=st.floats(-5.0, 5.0),
    gaps=st.lists(st.floats(1e-3, 3.0), max_size=6),
    scale=st.floats(1e-6, 1e6),
    ends=st.tuples(st.floats(-6.0, 6.0), st.floats(-6.0, 6.0)),
    xtol=st.sampled_from([DEFAULT_XTOL, 1e-14, 1e-6]),
)
def test_random_polynomials(first, gaps, scale, ends, xtol):
    """A product of linear factors changes sign exactly at its (float) roots."""
    roots = list(itertools.accumulate(gaps, initial=first))
    a, b = ends

    def p(x: float) -> float:
        return scale * math.prod(x - r for r in roots)

    assume(p(a) * p(b) < 0.0)
    inside = [r for r in roots if min(a, b) < r < max(a, b)]
    (x, calls), (y, their_calls) = both(p, a, b, xtol=xtol, max_iterations=1000)
    assert min(abs(x - r) for r in inside) <= tol(x, xtol)
    if len(inside) == 1:
        assert abs(x - y) <= 2.0 * tol(inside[0], xtol)
    assert calls <= 2 * their_calls + 2


@settings(max_examples=300, deadline=None)
@given(
    root=st.floats(-100.0, 100.0),
    left=st.floats(1e-9, 1e3),
    right=st.floats(1e-9, 1e3),
    shape=st.sampled_from(["atan", "cube", "exp", "log", "step"]),
    steepness=st.floats(1e-3, 1e9),
)
def test_random_monotone_functions(root, left, right, shape, steepness):
    def f(x: float) -> float:
        d = x - root
        if shape == "atan":
            return math.atan(steepness * d)
        if shape == "cube":
            return steepness * d**3
        if shape == "exp":  # convex, one root
            return math.expm1(min(steepness * d, 700.0))
        if shape == "log":  # concave, one root
            return math.log1p(steepness * abs(d)) * math.copysign(1.0, d)
        return -1.0 if d < 0.0 else 1.0

    a, b = root - left, root + right
    assume(f(a) < 0.0 < f(b))
    (x, calls), (y, their_calls) = both(f, a, b, max_iterations=1000)
    # The sign change is where x - root changes sign, within rounding of a, b and root.
    slack = 4.0 * math.ulp(abs(root) + max(left, right))
    assert abs(x - root) <= tol(x) + slack
    assert abs(x - y) <= 2.0 * tol(x) + 2.0 * slack
    assert calls <= 2 * their_calls + 2
