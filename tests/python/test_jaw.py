"""The jaw through the FMU: the lower incisor's position outputs and the occlusal stops.

`jaw.incisorProtrusion` and `jaw.incisorHeight` are the lower mid-incisor point's travel from
occlusion in the midsagittal plane (what an articulograph coil on the lower incisors reads);
`jaw.opening` is the same travel's length while the incisor is at or below its occlusion height.
A protruding jaw that closes slides its lower incisors down the upper ones' lingual face and
over their edge (the incisal stop), and the upper lip rides on them once they are in front.
"""

from __future__ import annotations

import math

import lipjaw_experiments as lx
from harness import OK, Instance, drive

PROTRUSION = "jaw.incisorProtrusion"
HEIGHT = "jaw.incisorHeight"
#: The default anatomy's overjet (mm, `anatomy.overjet`): the lower incisors' labial face behind
#: the upper ones'.
OVERJET = 5.0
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


def test_a_protruding_jaw_goes_over_the_upper_incisors_not_through_them(fmu):
    """Protruders 0 -> 0.3 and elevators 0 -> 0.1 over 200 ms, held to 300 ms (coarse level).

    Behind the upper incisors' labial face the lower incisors never rise above their occlusion
    height (the lingual face slopes down as it comes forward); without the incisal stop the jaw
    pivoted on the molar stop and they rose through the upper incisors (jaw alone: 1.0 mm
    forward and 0.3 mm up with the elevators alone, 2.8 mm deep on the way forward;
    `tests/jaw_dynamics.rs`). They end in front of the upper incisors, above their rest height,
    and the lips stay out of them within 0.3 mm beyond rest (0.22 mm measured, in a forward
    shot of 9 mm in 50 ms; the upper lip went 1.0 mm deep before it touched the lower incisors).
    """
    ramp = {m: [(0.0, 0.0), (0.2, 0.3)] for m in PROTRUDERS}
    ramp.update({m: [(0.0, 0.0), (0.2, 0.1)] for m in ELEVATORS})
    with Instance(fmu) as inst:
        inst.initialize({lx.MESH_LEVEL_PARAM: 0, lx.SCENE_JAW_PARAM: True})
        hist = []
        for k in range(60):
            t = k * 0.005
            assert inst.set_real(sorted(ramp), [lx.profile_at(ramp[m], t) for m in sorted(ramp)]) == OK
            assert inst.do_step(t, 0.005) == OK, inst.log_text()
            hist.append(inst.outputs())
    behind = [o for o in hist if 0.0 < o[PROTRUSION] < OVERJET]
    assert len(behind) >= 3, [(o[PROTRUSION], o[HEIGHT]) for o in hist]
    for o in behind:
        assert o[HEIGHT] <= 0.05, f"through the upper incisors: {o[PROTRUSION]:.2f} mm forward, {o[HEIGHT]:.2f} mm up"
    last = hist[-1]
    assert last[PROTRUSION] > OVERJET + 5.0 and last[HEIGHT] > 0.0, last
    worst = max(o["diagnostics.teethOverlapBeyondRest"] for o in hist)
    assert worst < 0.3, f"lips {worst:.3f} mm into the teeth beyond rest"
