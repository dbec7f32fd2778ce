"""The report scripts' error measures (scripts/report_accuracy.py), on made-up histories: the
error over the run picks the largest difference at the common samples, not the last one; a
missing or NaN value makes an error unknown rather than silently dropped."""

from __future__ import annotations

import math

import lipjaw_experiments as lx
import report_accuracy as ra


def _history(step: float, f) -> dict:
    """A recorded history at communication step ``step`` with every metric output = f(t)."""
    n = int(round(lx.DURATION / step))
    ts = [k * step for k in range(n + 1)]
    h = {"time": ts}
    for v in ra.TRAJ_OUTPUTS.values():
        h[v] = [f(t) for t in ts]
    return h


def test_error_over_the_run_is_the_largest_at_the_common_samples():
    # A 25 ms run that lags the reference (5 ms) by 0.4 mm at 200 ms and agrees at 500 ms.
    ref = {"traj": ra.traj_samples(_history(0.005, lambda t: t))}
    run = {"traj": ra.traj_samples(_history(0.025, lambda t: t - (0.4 if abs(t - 0.2) < 1e-9 else 0.0)))}
    assert len(run["traj"]["Pu"]) == len(ref["traj"]["Pu"]) == 5  # 100, 200, ..., 500 ms
    assert math.isclose(ra.traj_error(run, ref, "U3L2"), 0.4)
    # At 500 ms they agree: the end-point error alone would be 0.
    end = {m: run["traj"][m][-1] for m in ra.LENGTH_METRICS}
    assert ra.scalar_error(end, {m: ref["traj"][m][-1] for m in ra.LENGTH_METRICS}, "U3L2") == 0.0


def test_a_nan_makes_the_error_unknown_wherever_it_is():
    ref = {m: 1.0 for m in ra.LENGTH_METRICS}
    for bad in ra.LENGTH_METRICS:
        vals = {m: 1.5 for m in ra.LENGTH_METRICS}
        vals[bad] = math.nan
        assert math.isnan(ra.scalar_error(vals, ref, "U3L2")), bad
    assert ra.scalar_error({m: 1.5 for m in ra.LENGTH_METRICS}, ref, "U3L2") == 0.5
    # A run without samples over the run has no run error.
    assert math.isnan(ra.traj_error({}, {"traj": {"Pu": [1.0]}}, "U3L2"))
