"""The jaw through the FMU: the lower incisor's position outputs and the occlusal stops.

`jaw.incisorProtrusion` and `jaw.incisorHeight` are the lower mid-incisor point's travel from
occlusion in the midsagittal plane (what an articulograph coil on the lower incisors reads);
`jaw.opening` is the same travel's length while the incisor is at or below its occlusion height.
A protruding jaw that closes slides its lower incisors down the upper ones' lingual face and
over their edge (the incisal stop), and the upper lip rides on them once they are in front.
"""

from __future__ import annotations

import math

import pytest

import lipjaw_experiments as lx
from harness import OK, Instance, drive

PROTRUSION = "jaw.incisorProtrusion"
HEIGHT = "jaw.incisorHeight"
#: The default anatomy's overjet and overbite (mm, `anatomy.overjet`, `anatomy.overbite`), and
#: the lower incisors' edge radius and the upper edge's thickness (mm, src/anatomy.rs).
OVERJET, OVERBITE, LOWER_EDGE_RADIUS, UPPER_EDGE = 5.0, 3.4, 1.0, 1.0


def lingual_slope() -> float:
    """How far (mm) the upper incisors' lingual face drops per mm forward: the line from the
    upper edge's lingual corner tangent to the lower edge's rest circle (src/jaw/mandible.rs),
    re-derived here from that construction."""
    r = LOWER_EDGE_RADIUS
    vy, vz = OVERBITE - r, -(OVERJET + r - UPPER_EDGE)
    d = math.hypot(vy, vz)
    (hy, hz), (py, pz) = (vy / d, vz / d), (-vz / d, vy / d)
    c = -r / d
    s = math.sqrt(1.0 - c * c)
    ny, nz = c * hy + s * py, c * hz + s * pz
    return nz / ny
#: The elevators whose lines also pull the jaw forward, and the protruders.
ELEVATORS = ("jaw.anteriorTemporalis", "jaw.superficialMasseter", "jaw.deepMasseter",
             "jaw.medialPterygoid")
PROTRUDERS = ("jaw.inferiorLateralPterygoid", "jaw.superiorLateralPterygoid")


def test_the_incisor_outputs_are_the_travel_whose_length_is_the_opening(fmu):
    with Instance(fmu) as inst:
        inst.initialize({lx.MESH_LEVEL_PARAM: 0, lx.SCENE_JAW_PARAM: True})
        rest = inst.outputs()
        # Zero to round-off (the rigid map of the rest incisor point, in mm).
        assert all(abs(rest[n]) < 1e-12 for n in (PROTRUSION, HEIGHT, lx.JAW_OPENING_OUTPUT)), rest
        openers = {m: [(0.0, 0.0), (0.1, 0.125)] for m in lx.JAW_OPENERS}
        hist = drive(inst, openers, 0.0, 15, h=0.01)
    for o in hist:
        assert o[HEIGHT] < 0.0, o
        assert math.isclose(math.hypot(o[PROTRUSION], o[HEIGHT]), o[lx.JAW_OPENING_OUTPUT],
                            rel_tol=1e-12, abs_tol=1e-12)
    last = hist[-1]
    # Opening by rotation about the condyle, 90 mm behind and 40 mm above the incisor: the
    # incisor moves down and, for a small rotation, back; the openers' pterygoid pulls it forward.
    assert last[HEIGHT] < -5.0, last


def test_the_incisor_outputs_stay_zero_with_the_jaw_at_rest(fmu):
    with Instance(fmu) as inst:
        inst.initialize({lx.MESH_LEVEL_PARAM: 0})
        hist = drive(inst, {n: lx.paper_ramp(0.5) for n in lx.upper_lower_all_layers(3, 2)},
                     0.0, 5, h=0.01)
    assert all(o[PROTRUSION] == 0.0 and o[HEIGHT] == 0.0 for o in hist)


@pytest.mark.parametrize("full_newton, tolerance", [(False, 0.15), (True, 0.05)],
                         ids=["linearly-implicit", "full-Newton"])
def test_a_protruding_jaw_goes_over_the_upper_incisors_not_through_them(fmu, full_newton, tolerance):
    """Protruders 0 -> 0.3 and elevators 0 -> 0.1 over 200 ms, held to 300 ms (coarse level).

    Until they are past the upper incisors (the overjet plus the lower edge's 2 mm) the lower
    incisors stay under the upper ones' lingual face, which drops 0.73 mm per mm forward, and
    their edge (the overbite, 3.4 mm, below occlusion). That bound has the sharp corner of the
    two faces; the stop rounds it by the lower edge's radius, which lets the incisors ride up to
    0.04 mm higher as they round the upper edge's lingual corner. With full Newton within 0.05 mm
    (measured 0.039 mm at the corner, 0.001 mm on the lingual face: the penalty's depth). The
    default linearly implicit step sees the stop
    only once a step has run into it, so the first step of contact overshoots by about the
    jaw's travel in one step: 0.12 mm above the face at 15 ms (25 mm/s, 5 ms steps), back on it
    at the next step; hence 0.15 mm there. Without the incisal stop the jaw pivoted on the
    molar stop and the incisors rose through the upper ones (jaw alone: 1.0 mm forward and
    0.3 mm up with the elevators alone, 2.8 mm deep on the way forward, `tests/jaw_dynamics.rs`;
    through this FMU built without it, 1.3 mm above the face at 1.5 mm forward). They end in
    front of the upper incisors, above their rest height, and the lips stay out of them within
    0.3 mm beyond rest (0.12 / 0.20 mm measured with the linearly implicit step / full Newton, in a
    forward shot of 9 mm in 50 ms; the upper lip went
    1.0 mm deep before it touched the lower incisors).
    """
    ramp = {m: [(0.0, 0.0), (0.2, 0.3)] for m in PROTRUDERS}
    ramp.update({m: [(0.0, 0.0), (0.2, 0.1)] for m in ELEVATORS})
    with Instance(fmu) as inst:
        inst.initialize({lx.MESH_LEVEL_PARAM: 0, lx.SCENE_JAW_PARAM: True,
                         "solver.fullNewton": full_newton})
        hist = []
        for k in range(60):
            t = k * 0.005
            assert inst.set_real(sorted(ramp), [lx.profile_at(ramp[m], t) for m in sorted(ramp)]) == OK
            assert inst.do_step(t, 0.005) == OK, inst.log_text()
            hist.append(inst.outputs())
    slope = lingual_slope()
    assert 0.7 < slope < 0.75, slope
    behind = [o for o in hist if 0.0 < o[PROTRUSION] < OVERJET + 2 * LOWER_EDGE_RADIUS]
    assert len(behind) >= 3, [(o[PROTRUSION], o[HEIGHT]) for o in hist]
    for o in behind:
        p, h = o[PROTRUSION], o[HEIGHT]
        assert h <= max(-slope * p, -OVERBITE) + tolerance, \
            f"in the upper incisors: {p:.2f} mm forward, {h:.2f} mm up"
    last = hist[-1]
    assert last[PROTRUSION] > OVERJET + 5.0 and last[HEIGHT] > 0.0, last
    worst = max(o["diagnostics.teethOverlapBeyondRest"] for o in hist)
    assert worst < 0.3, f"lips {worst:.3f} mm into the teeth beyond rest"
