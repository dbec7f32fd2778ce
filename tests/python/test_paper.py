"""The paper through the FMU: every finding of MODEL.md as a test that could fail, and the FMU's
results equal to the library runner's (``lipjaw reproduce --json``).

All 19 cases of experiments 1-3 run once per session (conftest ``paper_runs``) at
``LIPJAW_TEST_LEVEL`` (default 1) with ``fmpy.simulate_fmu`` and the paper's protocol as the input
signal; the tables beside the paper's values with per-cell errors are printed at the end of the
run. Findings our model does not reproduce are listed in ``known_disagreements.py`` (xfail strict).
"""

from __future__ import annotations

import json
import math
import os
import pathlib
import subprocess

import pytest

import lipjaw_experiments as lx
from known_disagreements import KNOWN_DISAGREEMENTS

REPO = pathlib.Path(__file__).resolve().parents[2]
# "Closed" means exactly zero opening (MODEL.md: a closed mouth gives 0, 0, 0); allow float dust.
CLOSED_EPS = 1e-9


def finding(fid: str, *values):
    """A pytest.param for finding ``fid``: xfail(strict) when it is a known disagreement."""
    marks = [pytest.mark.finding]
    if fid in KNOWN_DISAGREEMENTS:
        # raises=AssertionError: only the finding's own assertion may fail; a KeyError or
        # TypeError (a broken test or a missing output) is a failure, not a known disagreement.
        marks.append(pytest.mark.xfail(strict=True, raises=AssertionError,
                                       reason=f"{fid}: {KNOWN_DISAGREEMENTS[fid]}"))
    return pytest.param(fid, *values, id=fid, marks=marks)


def m(runs, case, metric):
    return runs[case].final[metric]


def fmt(runs, cases, metric):
    return ", ".join(f"{metric}({c})={m(runs, c, metric):.3f}" for c in cases)


def _strictly_increasing(runs, cases, metric):
    vals = [m(runs, c, metric) for c in cases]
    assert all(a < b for a, b in zip(vals, vals[1:])), fmt(runs, cases, metric)


# -- Table 1 --------------------------------------------------------------------------------

@pytest.mark.parametrize("fid,metric,layer", [
    finding(f"T1-{mt}-grows-{ly}", mt, ly) for mt in ("Pu", "Pl") for ly in ("D", "M")])
def test_t1_protrusion_grows_with_ring_deep_middle(paper_runs, fid, metric, layer):
    _strictly_increasing(paper_runs, [f"{layer}{r}" for r in lx.RINGS], metric)


@pytest.mark.parametrize("fid", [finding("T1-S-no-upper-protrusion")])
def test_t1_superficial_gives_almost_no_upper_protrusion(paper_runs, fid):
    cases = [f"S{r}" for r in lx.RINGS]
    assert all(abs(m(paper_runs, c, "Pu")) <= 0.3 for c in cases), fmt(paper_runs, cases, "Pu")


@pytest.mark.parametrize("fid,metric", [finding(f"T1-{mt}-grows-D", mt) for mt in ("W", "H", "A")])
def test_t1_deep_opening_grows_with_ring(paper_runs, fid, metric):
    _strictly_increasing(paper_runs, [f"D{r}" for r in lx.RINGS], metric)


@pytest.mark.parametrize("fid,ring", [finding(f"T1-S-closed-ring-{r}", r) for r in (1, 2)])
def test_t1_superficial_closes_the_lips_at_rings_1_2(paper_runs, fid, ring):
    c = f"S{ring}"
    vals = {k: m(paper_runs, c, k) for k in ("W", "H", "A")}
    assert all(abs(v) <= CLOSED_EPS for v in vals.values()), f"{c}: {vals}"


@pytest.mark.parametrize("fid,ring", [finding(f"T1-S-small-opening-ring-{r}", r) for r in (3, 4)])
def test_t1_superficial_small_opening_at_rings_3_4(paper_runs, fid, ring):
    a = m(paper_runs, f"S{ring}", "A")
    assert 0.0 < a < 5.0, f"A(S{ring})={a:.3f} mm², expected a small opening 0 < A < 5"


@pytest.mark.parametrize("fid", [finding("T1-M-area-rises-then-falls")])
def test_t1_middle_area_rises_to_ring_3_then_falls(paper_runs, fid):
    a = [m(paper_runs, f"M{r}", "A") for r in lx.RINGS]
    assert a[0] < a[1] < a[2] and a[3] < a[2], fmt(paper_runs, [f"M{r}" for r in lx.RINGS], "A")


@pytest.mark.parametrize("fid,ring", [finding(f"T1-opening-D>M>S-ring-{r}", r) for r in lx.RINGS])
def test_t1_opening_largest_deep_smallest_superficial(paper_runs, fid, ring):
    cases = [f"{ly}{ring}" for ly in ("D", "M", "S")]
    d, mid, s = (m(paper_runs, c, "A") for c in cases)
    assert d > mid > s, fmt(paper_runs, cases, "A")


@pytest.mark.parametrize("fid,case", [
    finding(f"T1-Pl>Pu-{ly}{r}", f"{ly}{r}") for ly in ("D", "M", "S") for r in lx.RINGS
    if f"{ly}{r}" != "M1"])
def test_t1_lower_lip_protrudes_more(paper_runs, fid, case):
    assert m(paper_runs, case, "Pl") > m(paper_runs, case, "Pu"), \
        fmt(paper_runs, [case], "Pl") + ", " + fmt(paper_runs, [case], "Pu")


# -- Table 2 --------------------------------------------------------------------------------

T2 = [(3, 2), (4, 2), (3, 3), (4, 3)]


@pytest.mark.parametrize("fid,u,l", [finding(f"T2-all-layers-beat-single-U{u}L{l}", u, l) for u, l in T2])
def test_t2_all_layers_protrude_more_than_any_single_layer(paper_runs, fid, u, l):
    c = f"U{u}L{l}"
    pu, pl = m(paper_runs, c, "Pu"), m(paper_runs, c, "Pl")
    best_pu = max(m(paper_runs, f"{ly}{u}", "Pu") for ly in ("D", "M", "S"))
    best_pl = max(m(paper_runs, f"{ly}{l}", "Pl") for ly in ("D", "M", "S"))
    assert pu > best_pu and pl > best_pl, \
        f"{c}: Pu={pu:.3f} vs best single layer ring {u} {best_pu:.3f}; " \
        f"Pl={pl:.3f} vs best single layer ring {l} {best_pl:.3f}"


@pytest.mark.parametrize("fid,u,l", [finding(f"T2-Pl>Pu-U{u}L{l}", u, l) for u, l in T2])
def test_t2_lower_lip_protrudes_more(paper_runs, fid, u, l):
    c = f"U{u}L{l}"
    assert m(paper_runs, c, "Pl") > m(paper_runs, c, "Pu"), fmt(paper_runs, [c], "Pl") + ", " + fmt(paper_runs, [c], "Pu")


@pytest.mark.parametrize("fid,l", [finding(f"T2-upper-outward-L{l}", l) for l in (2, 3)])
def test_t2_upper_half_outward_raises_pu_lowers_pl(paper_runs, fid, l):
    a, b = f"U3L{l}", f"U4L{l}"
    assert m(paper_runs, b, "Pu") > m(paper_runs, a, "Pu") and m(paper_runs, b, "Pl") < m(paper_runs, a, "Pl"), \
        fmt(paper_runs, [a, b], "Pu") + "; " + fmt(paper_runs, [a, b], "Pl")


@pytest.mark.parametrize("fid,u", [finding(f"T2-lower-outward-U{u}", u) for u in (3, 4)])
def test_t2_lower_half_outward_raises_pl_and_area(paper_runs, fid, u):
    a, b = f"U{u}L2", f"U{u}L3"
    assert m(paper_runs, b, "Pl") > m(paper_runs, a, "Pl") and m(paper_runs, b, "A") > m(paper_runs, a, "A"), \
        fmt(paper_runs, [a, b], "Pl") + "; " + fmt(paper_runs, [a, b], "A")


@pytest.mark.parametrize("fid", [finding("T2-U3L2-rounding-area")])
def test_t2_u3l2_area_in_rounding_range(paper_runs, fid):
    a = m(paper_runs, "U3L2", "A")
    assert 20.0 <= a <= 30.0, f"A(U3L2)={a:.3f} mm², rounding range 20-30"


# -- Table 3 --------------------------------------------------------------------------------

JAW = ["jaw10", "jaw16", "jaw21"]


@pytest.mark.parametrize("fid,case,target", [
    finding(f"T3-jaw-opening-{c}", c, mm) for c, (mm, _) in zip(JAW, lx.EXPERIMENT3_OPENER_LEVELS)])
def test_t3_openers_reach_the_calibrated_jaw_opening(paper_runs, fid, case, target):
    """MODEL.md: the opener levels reach about 10, 16 and 21 mm (here: within 2 mm)."""
    got = m(paper_runs, case, "jaw_opening")
    assert abs(got - target) <= 2.0, f"jaw opening {got:.2f} mm, target {target} mm"


@pytest.mark.parametrize("fid,metric", [finding(f"T3-{mt}-grows", mt) for mt in ("W", "H", "A")])
def test_t3_opening_grows_as_the_jaw_lowers(paper_runs, fid, metric):
    _strictly_increasing(paper_runs, JAW, metric)


@pytest.mark.parametrize("fid", [finding("T3-Pl-falls")])
def test_t3_lower_lip_protrusion_falls(paper_runs, fid):
    vals = [m(paper_runs, c, "Pl") for c in JAW]
    assert vals[0] > vals[1] > vals[2], fmt(paper_runs, JAW, "Pl")


@pytest.mark.parametrize("fid", [finding("T3-upper-less-affected")])
def test_t3_upper_lip_less_affected_than_lower(paper_runs, fid):
    pu = [m(paper_runs, c, "Pu") for c in JAW]
    pl = [m(paper_runs, c, "Pl") for c in JAW]
    assert max(pu) - min(pu) < max(pl) - min(pl), fmt(paper_runs, JAW, "Pu") + "; " + fmt(paper_runs, JAW, "Pl")


# -- sanity of every run and equality with the library runner -------------------------------

def test_every_run_is_finite_and_bounded(paper_runs):
    assert len(paper_runs) == 19
    for name, r in paper_runs.items():
        for k, v in r.outputs_final.items():
            assert math.isfinite(v), f"{name}: {k}={v}"
        for k, seq in r.history.items():
            assert all(math.isfinite(x) for x in seq), f"{name}: {k} not finite in the history"
        f = r.final
        assert abs(f["Pu"]) < 30 and abs(f["Pl"]) < 30, f"{name}: {f}"
        assert 0 <= f["W"] < 80 and 0 <= f["H"] < 60 and 0 <= f["A"] < 3000, f"{name}: {f}"
        assert f["A"] <= f["W"] * f["H"] + 1e-9, f"{name}: area larger than its bounding box"
        if f.get("closed"):
            assert f["A"] <= CLOSED_EPS, f"{name}: lips.closed but A={f['A']}"


def test_the_lips_do_not_pass_through_each_other(paper_runs):
    """The audit in the deformed mesh, not the contacts' own gaps: the issue's 0.1 mm. Beyond
    the rest lens the single rings slide the lips past each other and the margin node pairs
    shear; the interior contact keeps each lip's nodes out of the other lip (without it S2
    overlapped by 0.40 mm; with it every run stays within 0.04 mm at level 1: S2 0.038 mm)."""
    for name, r in paper_runs.items():
        seq = r.history["diagnostics.lipOverlap"]
        assert seq[0] == 0.0, f"{name}: the lips overlap at rest by {seq[0]} mm"
        assert max(seq) <= 0.1, f"{name}: the lips overlap by {max(seq)} mm"


def test_no_lip_slips_through_a_tooth(paper_runs):
    # The audit probes the deep faces between the teeth contact's slave points: the issue's
    # 0.1 mm, beyond the rest chords and in all. With the nodes alone as slaves the faces chorded
    # across the incisal crest by up to 1.24 mm (U4L2, session 18); with the slave lattice
    # (session 19) every run of experiments 1-3 stays within 0.09 mm beyond rest at level 1, and
    # since session 20 (the deep surface off the teeth by the arch's sag) within 0.079 mm beyond
    # rest and 0.095 mm in all, the rest chords 0.086 mm (README "Limitations").
    for name, r in paper_runs.items():
        seq = r.history["diagnostics.teethOverlapBeyondRest"]
        assert seq[0] == 0.0, f"{name}: {seq[0]} mm beyond rest at rest"
        assert max(seq) <= 0.1, f"{name}: the lips go {max(seq)} mm deeper into the teeth than at rest"
        seq = r.history["diagnostics.teethOverlap"]
        assert 0.0 < seq[0] <= 0.1, f"{name}: the rest chords dip {seq[0]} mm into the teeth"
        assert max(seq) <= 0.1, f"{name}: the lips are {max(seq)} mm inside the teeth"


def test_jaw_stays_at_rest_without_the_jaw_scene(paper_runs):
    for name, r in paper_runs.items():
        if not r.case.dynamic_jaw and "jaw_opening" in r.final:
            assert abs(r.final["jaw_opening"]) < 1e-9, f"{name}: jaw moved with scene.jaw=false"


def _cli():
    p = pathlib.Path(os.environ.get("LIPJAW_CLI", REPO / "target" / "release" / "lipjaw"))
    if not p.is_file():
        subprocess.run(["cargo", "build", "--release", "--bin", "lipjaw"], cwd=REPO, check=True)
    return p


@pytest.mark.parametrize("n", lx.EXPERIMENTS)
def test_fmu_results_equal_the_library_runner(paper_runs, level, n):
    out = subprocess.run([str(_cli()), "reproduce", "--experiment", str(n), "--level", str(level),
                          "--json"], capture_output=True, text=True, timeout=1800)
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert data["experiment"] == n and data["level"] == level
    names = [c.name for c in lx.experiment(n)]
    assert [c["name"] for c in data["cases"]] == names, "Python and Rust experiment definitions differ"
    for c in data["cases"]:
        fm = paper_runs[c["name"]].final
        keys = list(lx.METRICS) + (["jaw_opening"] if n == 3 else [])
        for k in keys:
            assert math.isclose(fm[k], c[k], rel_tol=1e-9, abs_tol=1e-9), \
                f"{c['name']} {k}: FMU {fm[k]!r} vs runner {c[k]!r}"
        assert bool(fm.get("closed", c["closed"])) == bool(c["closed"]), c["name"]
        # The interpenetration audit read through the FMU at every communication point, against
        # the runner's maximum over the same points.
        h = paper_runs[c["name"]].history
        for out, key in (("diagnostics.lipOverlap", "max_overlap_lips_mm"),
                         ("diagnostics.teethOverlapBeyondRest", "max_overlap_teeth_beyond_rest_mm"),
                         ("diagnostics.teethOverlap", "max_overlap_teeth_mm")):
            assert math.isclose(max(h[out]), c[key], rel_tol=1e-9, abs_tol=1e-12), \
                f"{c['name']} {out}: FMU {max(h[out])!r} vs runner {c[key]!r}"

