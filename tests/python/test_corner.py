"""The mouth-corner outputs: the commissure's skin point followed from rest as a flesh point
(`lips.cornerForward`, `lips.cornerUp`, `lips.cornerLateral`, mm), what a marker on the lip
corner records in an optical or articulograph study of rounding and spreading."""

from __future__ import annotations

import lipjaw_experiments as lx
from harness import Instance, drive

CORNER = ("lips.cornerForward", "lips.cornerUp", "lips.cornerLateral")


def test_the_corner_is_at_rest_before_any_input(fmu):
    with Instance(fmu) as inst:
        inst.initialize({lx.MESH_LEVEL_PARAM: 0})
        rest = inst.outputs()
        assert all(rest[n] == 0.0 for n in CORNER), rest
        # With no input the face stays near rest (the jaw held, no gravity on the face); the
        # rest mesh is not exactly in equilibrium with its contacts: in 25 ms at level 0 Pu
        # moves 0.012 mm and the corner 0.008 mm forward, 0.0003 mm up, 0.001 mm out (session 23).
        last = drive(inst, {}, 0.0, 5)[-1]
        assert all(abs(last[n]) < 0.05 for n in CORNER), last


def test_rounding_draws_the_corners_in_and_forward(fmu):
    # Upper ring 3 + lower ring 2, all layers, the paper's ramp (experiment 2's rounding case).
    # Measured here at level 0 (session 23): forward 7.04, up 0.30, lateral -7.24 mm (level 1,
    # lipjaw reproduce --experiment 2 --json: 7.02 / 0.29 / -7.31).
    inputs = {n: lx.paper_ramp(lx.OO_LEVEL) for n in lx.upper_lower_all_layers(3, 2)}
    with Instance(fmu) as inst:
        inst.initialize({lx.MESH_LEVEL_PARAM: 0})
        last = drive(inst, inputs, 0.0, 50, h=0.01)[-1]
    assert last["lips.cornerLateral"] < -3.0, last
    assert last["lips.cornerForward"] > 3.0, last
    assert abs(last["lips.cornerUp"]) < 1.5, last


def test_the_corner_drops_with_the_jaw_but_less_than_the_incisors(fmu):
    # The openers at experiment 3's top level with the OO inactive: the corners hang from the
    # cheeks and the lower lip, so they drop with the jaw by a part of the incisors' drop
    # (measured here at level 0, session 23: 11.0 mm for the incisors' 24.6 mm).
    openers = {m: [(0.0, 0.0), (0.3, 0.1875)] for m in lx.JAW_OPENERS}
    with Instance(fmu) as inst:
        inst.initialize({lx.MESH_LEVEL_PARAM: 0, lx.SCENE_JAW_PARAM: True})
        last = drive(inst, openers, 0.0, 40, h=0.01)[-1]
    drop, incisor = -last["lips.cornerUp"], -last["jaw.incisorHeight"]
    assert incisor > 10.0, last
    assert 0.2 * incisor < drop < incisor, last
