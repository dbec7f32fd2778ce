"""The anatomy calibration tool (scripts/calibrate_anatomy.py): its cells, defaults and solver.

No simulations: the Levenberg–Marquardt loop is checked on problems with known minimisers, and
the inputs it reads (the paper's cells, the model's defaults) against the files they come from.
"""

from __future__ import annotations

import numpy as np
import pytest

import calibrate_anatomy as ca


def test_paper_cells_are_the_sixteen_cases_of_tables_1_and_2():
    cells = ca.paper_cells()
    assert [n for e, n, _ in cells if e == 1] == [
        f"{layer}{ring}" for layer in "DMS" for ring in (1, 2, 3, 4)
    ]
    assert [n for e, n, _ in cells if e == 2] == ["U3L2", "U4L2", "U3L3", "U4L3"]
    d2 = next(p for e, n, p in cells if n == "D2")
    assert d2 == {"Pu": 1.9, "Pl": 3.3, "W": 21.9, "H": 3.0, "A": 33.1}


def test_model_defaults_are_the_anatomy_start_values(fmu):
    d = ca.model_defaults(fmu.dir / "modelDescription.xml")
    assert d["restOpeningWidth"] == 19.2 and d["overjet"] == 5.0
    assert set(ca.DEFAULT_PARAMS) <= set(d)
    for name, (lo, hi) in ca.DEFAULT_PARAMS.items():
        assert lo <= d[name] <= hi, name


def _linear(target):
    """Residual of a linear least-squares problem in the unit box."""
    a = np.array([[2.0, 0.5], [0.3, 1.0], [1.0, -1.0]])

    def evaluate(z, tag):
        return a @ z - a @ target, tag

    return evaluate


def test_levenberg_marquardt_finds_an_interior_minimum():
    target = np.array([0.3, 0.7])
    cost, z, _ = ca.levenberg_marquardt(_linear(target), np.array([0.9, 0.1]), 20, 0.05)
    assert cost < 1e-10
    np.testing.assert_allclose(z, target, atol=1e-5)


def test_levenberg_marquardt_stays_in_the_box():
    # Unconstrained minimiser (1.4, 0.7) lies outside: the result is on the face z0 = 1.
    target = np.array([1.4, 0.7])
    cost, z, _ = ca.levenberg_marquardt(_linear(target), np.array([0.2, 0.2]), 30, 0.05)
    assert z[0] == pytest.approx(1.0)
    assert 0.0 <= z[1] <= 1.0
    # No feasible point does better than the returned one along the face.
    ev = _linear(target)
    grid = [float(np.sum(ev(np.array([1.0, t]), "")[0] ** 2)) for t in np.linspace(0, 1, 201)]
    assert cost <= min(grid) + 1e-6


def test_levenberg_marquardt_never_returns_a_worse_point_than_the_start():
    # A residual with a jump (like W when lips come into contact): the start is kept if no
    # step lowers the cost.
    def evaluate(z, tag):
        return np.array([1.0 if z[0] < 0.5 else 5.0]), tag

    cost, z, _ = ca.levenberg_marquardt(evaluate, np.array([0.45]), 5, 0.1)
    assert cost == 1.0 and z[0] < 0.5


def test_compass_search_finds_the_minimum_in_the_box():
    target = np.array([0.3, 0.7])
    cost, z, _ = ca.compass_search(_linear(target), np.array([0.9, 0.1]), 60, 0.2, 1e-4)
    np.testing.assert_allclose(z, target, atol=1e-3)
    # Outside the box: ends on the face z0 = 1.
    cost, z, _ = ca.compass_search(_linear(np.array([1.4, 0.7])), np.array([0.2, 0.2]), 60, 0.2)
    assert z[0] == 1.0


def test_compass_search_crosses_a_jump_that_stops_a_gradient_method():
    # The cost falls to the right but only past a step: the Jacobian at the start is zero.
    def evaluate(z, tag):
        return np.array([2.0 if z[0] < 0.5 else 1.0 - 0.5 * z[0]]), tag

    cost_lm, _, _ = ca.levenberg_marquardt(evaluate, np.array([0.3]), 5, 0.05)
    cost_cs, z, _ = ca.compass_search(evaluate, np.array([0.3]), 20, 0.25)
    assert cost_lm == 4.0
    assert cost_cs < 1.0 and z[0] == 1.0


def test_model_boxes_are_the_validated_ranges_and_hold_the_defaults(fmu):
    xml = fmu.dir / "modelDescription.xml"
    boxes, start = ca.model_boxes(xml), ca.model_defaults(xml)
    assert boxes["mouthWidth"] == (35.0, 70.0)
    assert set(boxes) == set(start)
    for name, (lo, hi) in boxes.items():
        assert lo < hi and lo <= start[name] <= hi, name


class _FakeProblem:
    """Two parameters in the unit box; finding `e1.a` holds while z0 < 0.6 and `e2.b` while
    z1 > 0.4; every metric of every cell equals z0 + z1."""

    level = 1
    names = ["p", "q"]

    def __init__(self):
        self.held = {}
        self.calls = []

    def anatomy(self, z):
        return {"p": 10.0 * z[0], "q": 10.0 * z[1]}

    def evaluate(self, z, tag):
        self.calls.append(tag)
        held = ({"exp1.a"} if z[0] < 0.6 else set()) | ({"exp2.b"} if z[1] > 0.4 else set())
        self.held[ca.point_key(z)] = held
        table = [(2, "U3L2", m, float(z[0] + z[1]), 0.0) for m in ca.METRICS]
        return np.zeros(1), table

    def rms(self, table, exp):
        return {m: 0.0 for m in ca.METRICS}


def test_sensitivity_reports_the_findings_gained_and_lost_one_parameter_at_a_time():
    pb = _FakeProblem()
    md = ca.sensitivity(pb, np.array([0.5, 1.0]), 0.2)
    rows = [line for line in md.splitlines() if line.startswith("| ")][1:]
    # start, p − 0.2, p + 0.2, q − 0.2 (q + 0.2 leaves the box and is skipped)
    assert pb.calls == ["start", "s0-", "s0+", "s1-"]
    assert [r.split(" | ")[0] for r in rows] == ["| start", "| p = 3", "| p = 7", "| q = 8"]
    start, p_lo, p_hi, q_lo = (r.split(" | ") for r in rows)
    assert start[1:4] == ["2", "–", "–"]
    assert p_lo[1:4] == ["2", "–", "–"]
    assert p_hi[1:4] == ["1", "–", "exp1.a"]  # lost when p rises past 6
    assert "Holding at the start: exp1.a, exp2.b." in md
    assert q_lo[1:4] == ["2", "–", "–"]
    assert p_hi[-1].startswith("1.70/1.70")  # U3L2's metrics at that point
