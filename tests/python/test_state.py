"""FMU state: get/set continues bit-for-bit; serialisation round-trips across instances."""

from __future__ import annotations

import re

import pytest

import lipjaw_experiments as lx
from harness import ERROR, OK, SEMANTICS_STEP, STATUS_NAMES, Instance, drive, same_bits

H = SEMANTICS_STEP
# Inputs that change over the continuation so that a stale input or time would show.
INPUTS = {n: lx.paper_ramp(0.5) for n in lx.upper_lower_all_layers(3, 2)}
N0, N1 = 12, 12


REUSE = [0, 10]
REUSE_IDS = ["factorise", "reuse-factorisation"]


def reused_solves(inst: Instance) -> int:
    """Reused factorisations since instantiation, from the last fmi2DoStep log line."""
    lines = [r.message for r in inst.logs() if "reused" in r.message]
    assert lines, inst.log_text()
    return int(re.search(r"(\d+) reused", lines[-1]).group(1))


@pytest.mark.parametrize("reuse", REUSE, ids=REUSE_IDS)
def test_get_set_state_continues_bit_for_bit(fmu, reuse):
    # With solver.reuseIterations > 0 the solves reuse older factorisations; the state keeps the
    # factorisation the next solve would reuse, so the continuations agree.
    with Instance(fmu, logging_on=True) as inst:
        inst.initialize({lx.MESH_LEVEL_PARAM: 0, "solver.reuseIterations": reuse})
        drive(inst, INPUTS, 0.0, N0)
        st, s = inst.get_state()
        assert st == OK and s.value, inst.log_text()
        before = reused_solves(inst)
        first = drive(inst, INPUTS, N0 * H, N1)
        # The continuation reused factorisations exactly when asked to (else this shows nothing).
        assert (reused_solves(inst) > before) == (reuse > 0)
        assert inst.set_state(s) == OK
        second = drive(inst, INPUTS, N0 * H, N1)
        assert inst.free_state(s) == OK
    for k, (a, b) in enumerate(zip(first, second)):
        assert same_bits(a, b), f"step {k} after restore differs: {a} vs {b}"


@pytest.mark.parametrize("reuse", REUSE, ids=REUSE_IDS)
def test_saving_and_restoring_the_state_at_every_step_leaves_the_run_unchanged(fmu, reuse):
    # A master that saves the state at every communication point and restores it (as it does
    # before retrying a rejected step) must get the run of one that never does. Until session 22
    # fmi2GetFMUstate and fmi2SetFMUstate made the next solve factorise, so with reuse on such
    # a master got another run and no reuse; now the state keeps the factorisation.
    with Instance(fmu, logging_on=True) as inst:
        inst.initialize({lx.MESH_LEVEL_PARAM: 0, "solver.reuseIterations": reuse})
        plain = drive(inst, INPUTS, 0.0, N0)
        plain_reused = reused_solves(inst)
    with Instance(fmu, logging_on=True) as inst:
        inst.initialize({lx.MESH_LEVEL_PARAM: 0, "solver.reuseIterations": reuse})
        saving = []
        for k in range(N0):
            st, s = inst.get_state()
            assert st == OK, inst.log_text()
            assert inst.set_state(s) == OK, inst.log_text()
            saving += drive(inst, INPUTS, k * H, 1)
            assert inst.free_state(s) == OK
        saving_reused = reused_solves(inst)
    assert (plain_reused > 0) == (reuse > 0), plain_reused
    assert saving_reused == plain_reused
    for k, (a, b) in enumerate(zip(plain, saving)):
        assert same_bits(a, b), f"step {k} differs when the state is saved: {a} vs {b}"


def test_the_audit_outputs_follow_a_restored_state(fmu):
    # diagnostics.lipOverlap, .teethOverlapBeyondRest and .teethOverlap are computed when read.
    # The state is saved before they are read at N0 (so it holds no computed value), and read
    # back after fmi2SetFMUstate with no step between: they must be the restored posture's.
    audit = ["diagnostics.teethOverlapBeyondRest", "diagnostics.lipOverlap", "diagnostics.teethOverlap"]
    with Instance(fmu) as inst:
        inst.initialize({lx.MESH_LEVEL_PARAM: 0})
        st, at_rest = inst.get_real(audit)
        # At rest nothing overlaps beyond the rest chords, which dip 0.093 mm into the teeth at
        # level 0 (tests/penetration_audit.rs).
        assert st == OK and at_rest[:2] == [0.0, 0.0] and 0.05 < at_rest[2] < 0.1, at_rest
        drive(inst, INPUTS, 0.0, N0 - 1)
        t = (N0 - 1) * H
        names = sorted(INPUTS)
        assert inst.set_real(names, [lx.profile_at(INPUTS[n], t) for n in names]) == OK
        assert inst.do_step(t, H) == OK
        st, s = inst.get_state()
        assert st == OK
        st, a0 = inst.get_real(audit)
        assert st == OK and a0[0] > 0.0, a0
        drive(inst, INPUTS, N0 * H, N1)
        st, a1 = inst.get_real(audit)
        assert st == OK and a1 != a0, (a0, a1)
        assert inst.set_state(s) == OK
        st, a2 = inst.get_real(audit)
        assert st == OK and same_bits(a2, a0), (a0, a2)
        assert inst.free_state(s) == OK


def test_get_state_twice_updates_in_place(fmu):
    with Instance(fmu) as inst:
        inst.initialize({lx.MESH_LEVEL_PARAM: 0})
        st, s = inst.get_state()
        assert st == OK
        before = inst.outputs()
        drive(inst, INPUTS, 0.0, 4)
        # FMI 2.0: passing an existing state overwrites it.
        assert inst.call("fmi2GetFMUstate", __import__("ctypes").byref(s)) == OK
        after = inst.outputs()
        drive(inst, INPUTS, 4 * H, 2)
        assert inst.set_state(s) == OK
        assert same_bits(inst.outputs(), after)
        assert inst.free_state(s) == OK
        assert before.keys() == after.keys()


@pytest.mark.parametrize("reuse", REUSE, ids=REUSE_IDS)
def test_serialized_state_restores_in_another_instance(fmu, reuse):
    with Instance(fmu) as a:
        a.initialize({lx.MESH_LEVEL_PARAM: 0, "solver.reuseIterations": reuse})
        drive(a, INPUTS, 0.0, N0)
        st, s = a.get_state()
        assert st == OK
        st, data = a.serialize(s)
        assert st == OK and len(data) > 0
        first = drive(a, INPUTS, N0 * H, N1)
        a.free_state(s)
    with Instance(fmu) as b:
        b.initialize({lx.MESH_LEVEL_PARAM: 0, "solver.reuseIterations": reuse})
        st, s2 = b.deserialize(data)
        assert st == OK, b.log_text()
        assert b.set_state(s2) == OK, b.log_text()
        second = drive(b, INPUTS, N0 * H, N1)
        st, again = b.serialize(s2)
        assert st == OK and again == data, "serialise(deserialise(x)) must be x"
        b.free_state(s2)
    for k, (x, y) in enumerate(zip(first, second)):
        assert same_bits(x, y), f"step {k} after deserialise differs"


def _set_inputs_at(inst, t):
    names = sorted(INPUTS)
    assert inst.set_real(names, [lx.profile_at(INPUTS[m], t) for m in names]) == OK


def _to_mid_run(inst):
    """Initialises, steps four times and sets the next step's inputs (the point at which the
    refusal tests refuse a buffer)."""
    inst.initialize({lx.MESH_LEVEL_PARAM: 0})
    drive(inst, INPUTS, 0.0, 4)
    _set_inputs_at(inst, 4 * H)


def _mid_run_reference(fmu):
    """The outputs after the fifth step of an untouched instance."""
    with Instance(fmu) as ref:
        _to_mid_run(ref)
        assert ref.do_step(4 * H, H) == OK
        return ref.outputs()


@pytest.mark.parametrize("kind", ["garbage", "truncated", "empty"])
def test_bad_serialized_state_is_refused(fmu, kind):
    """README: a buffer this binary did not write "is refused with fmi2Error and leaves the
    instance as it was": refused mid-run, between setting the inputs and the step, the step
    equals an untouched instance's bit for bit (time, state and the inputs just set kept)."""
    want = _mid_run_reference(fmu)
    with Instance(fmu) as inst:
        _to_mid_run(inst)
        st, s = inst.get_state()
        st, data = inst.serialize(s)
        bad = {"garbage": b"\x5a" * len(data), "truncated": data[: len(data) // 2],
               "empty": b""}[kind]
        st, s2 = inst.deserialize(bad)
        assert st == ERROR, f"{kind} state accepted"
        assert inst.logs(), "refusal not logged"
        assert inst.do_step(4 * H, H) == OK, "the instance stays usable"
        assert same_bits(inst.outputs(), want), "the refusal changed the instance"
        inst.free_state(s)


# The serialized layout (fmi/src/instance.rs, Instance::serialize): the magic "LIPJAWF1", the
# GUID's length (u32, little-endian) and its bytes, the FMU state, and at the end the
# simulation's own block, which starts with the magic "LIPJAWS1" (src/simulation.rs).
OUTER_MAGIC, SIM_MAGIC = b"LIPJAWF1", b"LIPJAWS1"


def _other_guid(guid: str) -> str:
    """A well-formed GUID of the same length that is not ``guid`` (every hex digit changed)."""
    flip = {c: "0123456789abcdef"[(int(c, 16) + 7) % 16] for c in "0123456789abcdefABCDEF"}
    other = "".join(flip.get(c, c) for c in guid)
    assert other != guid and len(other) == len(guid)
    return other


def _patched(data: bytes, guid: str, kind: str) -> bytes:
    assert data[:8] == OUTER_MAGIC, f"the serialized layout changed: header {data[:8]!r}"
    n = int.from_bytes(data[8:12], "little")
    assert data[12:12 + n] == guid.encode(), "the serialized layout changed: no GUID at 12"
    rest = data[12 + n:]
    if kind == "other-guid":
        # Another build's state: the same layout, another GUID of the same length.
        return data[:12] + _other_guid(guid).encode() + rest
    if kind == "other-guid-length":
        # The same GUID without its braces, the length field matching: a valid layout.
        g = guid.strip("{}").encode()
        assert len(g) != n
        return OUTER_MAGIC + len(g).to_bytes(4, "little") + g + rest
    if kind == "other-format-version":
        return b"LIPJAWF2" + data[8:]
    if kind == "other-simulation-header":
        # After the GUID: state tag, time, start time, stop flag, stop time, the value count
        # and 9 bytes per value, the simulation flag and the block's length (u64).
        nv_at = 12 + n + 1 + 8 + 8 + 1 + 8
        nv = int.from_bytes(data[nv_at:nv_at + 4], "little")
        flag = nv_at + 4 + 9 * nv
        at = flag + 1 + 8
        assert data[flag] == 1 and data[at:at + 8] == SIM_MAGIC, \
            "the serialized layout changed: no simulation block where expected"
        return data[:at] + b"LIPJAWS2" + data[at + 8:]
    raise AssertionError(kind)


@pytest.mark.parametrize("kind", ["other-guid", "other-guid-length", "other-format-version",
                                  "other-simulation-header"])
def test_state_with_another_guid_or_header_is_refused(fmu, kind):
    """A real serialized state whose header says it is from another FMU build (another GUID, of
    the same or another length) or another format (the outer or the simulation block's magic)
    is refused by fmi2DeSerializeFMUstate with fmi2Error and a log line, returns no state, and
    leaves the instance as it was: mid-run, between setting the inputs and the step, the step
    equals an untouched instance's bit for bit. The unpatched buffer is accepted (control)."""
    want = _mid_run_reference(fmu)
    with Instance(fmu) as inst:
        _to_mid_run(inst)
        st, s = inst.get_state()
        assert st == OK
        st, data = inst.serialize(s)
        assert st == OK
        assert inst.free_state(s) == OK
        st, good = inst.deserialize(data)
        assert st == OK and good.value, f"the unpatched buffer is refused:\n{inst.log_text()}"
        assert inst.free_state(good) == OK
        bad = _patched(data, fmu.md.guid, kind)
        assert len(bad) != len(data) or bad != data
        inst.clear_logs()
        st, s2 = inst.deserialize(bad)
        assert st == ERROR, f"{kind}: a state from another build or format was accepted " \
                            f"({STATUS_NAMES[st]})"
        assert not s2.value, f"{kind}: a refused buffer returned a state"
        errors = [r for r in inst.logs() if r.status == ERROR and "DeSerialize" in r.message]
        assert errors, f"{kind}: refusal not logged:\n{inst.log_text()}"
        if kind.startswith("other-guid"):
            assert any("GUID" in r.message for r in errors), inst.log_text()
        assert inst.do_step(4 * H, H) == OK, f"the instance stays usable:\n{inst.log_text()}"
        assert same_bits(inst.outputs(), want), f"{kind}: the refusal changed the instance"


def test_state_of_another_mesh_level(fmu):
    """A level-0 state given to a level-1 instance is refused, or it turns the instance into the
    level-0 one exactly (a state is the whole FMU state, parameters included): never a mixture."""
    with Instance(fmu) as a:
        a.initialize({lx.MESH_LEVEL_PARAM: 0})
        drive(a, INPUTS, 0.0, 4)
        st, s = a.get_state()
        st, data = a.serialize(s)
        a.free_state(s)
        ref = drive(a, INPUTS, 4 * H, 4)
    with Instance(fmu) as b:
        b.initialize({lx.MESH_LEVEL_PARAM: 1})
        st, s2 = b.deserialize(data)
        if st == OK and b.set_state(s2) == OK:
            assert b.get_integer([lx.MESH_LEVEL_PARAM]) == (OK, [0])
            got = drive(b, INPUTS, 4 * H, 4)
            assert all(same_bits(x, y) for x, y in zip(got, ref)), "restored state is a mixture"
        else:
            assert b.do_step(0.0, H) == OK, "after refusing, the instance goes on as before"


def test_state_restores_bit_for_bit_in_the_closed_loop_setting(fmu):
    """50 ms steps with one contact augmentation in experiment 3's jaw16: the multiplier passes
    change the contact state within steps, so a restored state must carry the multipliers; the
    continuation after fmi2SetFMUstate equals the original bit for bit. (Until session 8 this
    ran U3L2 with the jaw at rest; on the session-8 anatomy no 20 ms step of U3L2 takes a pass,
    while jaw16's lower lip on the moving lower teeth did, at 20 ms steps (session 5's closed-loop
    setting) until the teeth contact's slave lattice of session 19, and does at 50 ms.)
    The contact iteration (session 12's default) is off: it would take those steps first and
    leave no pass to test; it keeps no state of its own."""
    h = 0.05
    params = {lx.MESH_LEVEL_PARAM: 0, lx.SCENE_JAW_PARAM: True, "solver.stepSize": h,
              "solver.contactAugmentations": 1, "solver.contactIterations": 0}
    openers = dict(lx.EXPERIMENT3_OPENER_LEVELS)[16.0]
    inputs = {**INPUTS, **{m: lx.paper_ramp(openers) for m in lx.JAW_OPENERS}}
    with Instance(fmu, logging_on=True) as inst:
        inst.initialize(params)
        drive(inst, inputs, 0.0, 2, h)
        st, s = inst.get_state()
        assert st == OK, inst.log_text()
        first = drive(inst, inputs, 2 * h, 8, h)
        assert inst.set_state(s) == OK
        second = drive(inst, inputs, 2 * h, 8, h)
        assert inst.free_state(s) == OK
        # The continuation took a multiplier pass, else this shows nothing: a step with more
        # solves than its internal steps and halvings, one each (session 20: 8 solves, 4 steps,
        # 3 halvings at 0.2 s; until then the test looked for a step of two solves and no
        # halving, which the session's deep surface no longer has: its passes fall in halved
        # steps).
        passes = [o["diagnostics.newtonIterations"] - o["diagnostics.internalSteps"]
                  - o["diagnostics.substeps"] for o in first]
        assert any(p > 0 for p in passes), passes
    for k, (a, b) in enumerate(zip(first, second)):
        assert same_bits(a, b), f"step {k} after restore differs: {a} vs {b}"


#: Non-default jaw parameters (value references 3400-3402) and the openers' ramp that drives it.
JAW_PARAMS = {lx.SCENE_JAW_PARAM: True, "jaw.gravity": 3.0, "jaw.forceVelocity": True,
              "jaw.maxShorteningVelocity": 2.0}
JAW_INPUTS = {m: [(0.0, 0.0), (0.1, 0.15)] for m in lx.JAW_OPENERS}


def test_a_state_carries_its_parameters_into_a_default_instance(fmu):
    """A state is the whole FMU state, parameters included: one taken from an instance with
    non-default jaw parameters, deserialised into a default one, reads those parameters back and
    continues bit for bit, where the default jaw (gravity 9.81, no force-velocity factor) would
    not (the check that the continuation differs keeps the test from passing on a default
    restore)."""
    with Instance(fmu) as a:
        a.initialize({lx.MESH_LEVEL_PARAM: 0, **JAW_PARAMS})
        drive(a, JAW_INPUTS, 0.0, 4)
        st, s = a.get_state()
        assert st == OK
        st, data = a.serialize(s)
        assert st == OK
        a.free_state(s)
        ref = drive(a, JAW_INPUTS, 4 * H, 6)
    with Instance(fmu) as d:
        d.initialize({lx.MESH_LEVEL_PARAM: 0, lx.SCENE_JAW_PARAM: True})
        drive(d, JAW_INPUTS, 0.0, 4)
        default = drive(d, JAW_INPUTS, 4 * H, 6)
    assert not same_bits(default[-1], ref[-1]), "the jaw parameters do not change the run"
    with Instance(fmu) as b:
        b.initialize({lx.MESH_LEVEL_PARAM: 0})
        st, s2 = b.deserialize(data)
        assert st == OK, b.log_text()
        assert b.set_state(s2) == OK, b.log_text()
        b.free_state(s2)
        for name, value in JAW_PARAMS.items():
            st, got = b.get_value(name)
            assert st == OK and got == value, (name, got)
        got = drive(b, JAW_INPUTS, 4 * H, 6)
    for k, (x, y) in enumerate(zip(ref, got)):
        assert same_bits(x, y), f"step {k} after restoring differs"


def test_parameters_set_before_initialisation_survive_a_state_round_trip_and_reset(fmu):
    """A state taken in the instantiated mode, after the jaw parameters were set, restores them
    after fmi2Reset (which returns every variable to its start value); initialised from it the
    instance runs the non-default jaw, bit for bit as one given the parameters directly. A reset
    without the restore runs the default jaw (checked against the first)."""
    with Instance(fmu) as a:
        assert a.setup() == OK
        for name, value in {lx.MESH_LEVEL_PARAM: 0, **JAW_PARAMS}.items():
            assert a.set_value(name, value) == OK
        st, s = a.get_state()
        assert st == OK
        assert a.call("fmi2Reset") == OK
        assert a.setup() == OK
        assert a.set_state(s) == OK, a.log_text()
        a.free_state(s)
        assert a.call("fmi2EnterInitializationMode") == OK
        assert a.call("fmi2ExitInitializationMode") == OK, a.log_text()
        # (Parameters are read back after initialisation: before it only outputs are defined.)
        for name, value in JAW_PARAMS.items():
            st, got = a.get_value(name)
            assert st == OK and got == value, (name, got)
        got = drive(a, JAW_INPUTS, 0.0, 10)
    with Instance(fmu) as r:
        r.initialize({lx.MESH_LEVEL_PARAM: 0, **JAW_PARAMS})
        ref = drive(r, JAW_INPUTS, 0.0, 10)
    assert all(same_bits(x, y) for x, y in zip(got, ref))
    with Instance(fmu) as z:
        assert z.setup() == OK
        for name, value in {lx.MESH_LEVEL_PARAM: 0, **JAW_PARAMS}.items():
            assert z.set_value(name, value) == OK
        assert z.call("fmi2Reset") == OK
        z.initialize({lx.MESH_LEVEL_PARAM: 0, lx.SCENE_JAW_PARAM: True})
        assert z.get_value("jaw.gravity") == (OK, 9.81)
        plain = drive(z, JAW_INPUTS, 0.0, 10)
    assert not same_bits(plain[-1], ref[-1]), "fmi2Reset kept the jaw parameters"

