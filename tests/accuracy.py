"""Accuracy assertions that know their bound and record the error they achieved: the
Python side of tests/common/accuracy.rs, with the same rules.

Every accuracy assertion of the pytest suite goes through `within` (or `close`,
`close_over`). Each call fails when the error is above its bound (or not finite), and when
the bound is more than STALE_RATIO times the error achieved (a stale bound; errors below one
ulp count as one ulp, 2.2e-16). Each appends a line (test, what, achieved, bound, ratio) to
`target/accuracy/pytest-<pid>.tsv`, which `tests/accuracy_report.py` turns into the report.

Checks that are meant to be wide (a plausibility range, a physical limit) say so in their
name: `plausible`. They are recorded as such and exempt from the stale rule.
"""

import math
import os
import sys

STALE_RATIO = 100.0
EPS = sys.float_info.epsilon
REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

_file = None
# Per test: (assertion count, loosest (ratio, what)); conftest prints it in verbose mode.
_current = {"test": None, "count": 0, "loosest": None}


def _test_name():
    # "tests/test_live.py::test_x (call)" -> "tests/test_live.py::test_x"
    return os.environ.get("PYTEST_CURRENT_TEST", "unnamed").rsplit(" ", 1)[0]


def _record(what, achieved, bound, kind):
    global _file
    ratio = bound / max(achieved, EPS) if math.isfinite(achieved) else float("nan")
    test = _test_name()
    if _current["test"] != test:
        _current.update(test=test, count=0, loosest=None)
    _current["count"] += 1
    if kind == "accuracy" and (_current["loosest"] is None or ratio > _current["loosest"][0]):
        _current["loosest"] = (ratio, what)
    if _file is None:
        d = os.path.join(REPO, "target", "accuracy")
        os.makedirs(d, exist_ok=True)
        _file = open(os.path.join(d, f"pytest-{os.getpid()}.tsv"), "w")
    what = what.replace("\t", " ").replace("\n", " ")
    _file.write(f"{test}\t{what}\t{kind}\t{achieved:e}\t{bound:e}\t{ratio:.3f}\n")
    _file.flush()


def summary_of(test):
    """The count and the loosest (ratio, what) recorded by `test` (a pytest node id), or
    None if it recorded nothing."""
    if _current["test"] != test or _current["count"] == 0:
        return None
    return _current["count"], _current["loosest"]


def within(what, achieved, bound):
    """`achieved`, a dimensionless error (relative, or over a stated scale), is at most
    `bound`, and `bound` at most STALE_RATIO times `achieved`."""
    achieved = float(achieved)
    _record(what, achieved, bound, "accuracy")
    assert achieved <= bound, f"{what}: error {achieved:.3e} is above its bound {bound:.1e}"
    ratio = bound / max(achieved, EPS)
    assert ratio <= STALE_RATIO, (
        f"{what}: bound {bound:.1e} is {ratio:.0f}x the error achieved ({achieved:.2e}): "
        f"a stale bound (over {STALE_RATIO:.0f}x); set it about 10x the error")


def rel_err(value, reference):
    """|value - reference| / |reference| (0 when equal; NaN propagates and fails)."""
    if value == reference:
        return 0.0
    return abs(value - reference) / abs(reference)


def close(what, value, reference, bound):
    """The relative error of `value` against `reference` is within `bound`."""
    within(what, rel_err(value, reference), bound)


def close_over(what, value, reference, scale, bound):
    """|value - reference| / scale is within `bound` (for quantities that cross zero)."""
    within(what, abs(value - reference) / scale, bound)


def plausible(what, value, lo, hi):
    """A wide check on purpose: lo <= value <= hi. Recorded, exempt from the stale rule."""
    _record(what, float(value), float(hi), "plausible")
    assert lo <= value <= hi, f"{what}: {value!r} is outside its plausible range [{lo!r}, {hi!r}]"
