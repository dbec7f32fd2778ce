"""Logging: declared categories, unknown category is an error, '%' stays literal, errors always."""

from __future__ import annotations

import ctypes

import lipjaw_experiments as lx
from harness import ERROR, OK, Instance, run_isolated


def _set_logging(inst, on, cats):
    arr = (ctypes.c_char_p * max(len(cats), 1))(*[c.encode() for c in cats])
    return inst.call("fmi2SetDebugLogging", 1 if on else 0, len(cats), arr if cats else None)


def test_every_declared_category_is_accepted(fmu):
    cats = [c.name for c in fmu.md.logCategories]
    assert cats
    with Instance(fmu) as inst:
        for c in cats:
            assert _set_logging(inst, True, [c]) == OK, c
        assert _set_logging(inst, True, cats) == OK
        assert _set_logging(inst, False, []) == OK
        assert _set_logging(inst, True, []) == OK, "zero categories switches all"


def test_unknown_category_is_error(fmu):
    with Instance(fmu) as inst:
        assert _set_logging(inst, True, ["noSuchCategory"]) == ERROR
        assert any("noSuchCategory" in r.message for r in inst.logs()), inst.log_text()


def test_category_name_that_is_not_utf8_is_named_as_such(fmu):
    with Instance(fmu) as inst:
        arr = (ctypes.c_char_p * 1)(b"log\xff")
        assert inst.call("fmi2SetDebugLogging", 1, 1, arr) == ERROR
        assert any("a category name is not UTF-8" in r.message for r in inst.logs()), \
            inst.log_text()


def test_percent_in_message_stays_literal(fmu):
    """The unknown category's name is echoed; printf directives in it must not be expanded."""
    name = "bogus%d%%x%s"

    def body():
        with Instance(fmu) as inst:
            assert _set_logging(inst, True, [name]) == ERROR
            msgs = [r.message for r in inst.logs()]
            assert any(name in m for m in msgs), f"'{name}' not literal in {msgs}"
    assert run_isolated(body) == 0


def test_logging_on_produces_messages_with_declared_categories(fmu):
    cats = {c.name for c in fmu.md.logCategories}
    with Instance(fmu, logging_on=True) as inst:
        assert _set_logging(inst, True, []) == OK
        inst.initialize({lx.MESH_LEVEL_PARAM: 0})
        assert inst.do_step(0.0, lx.COMM_STEP) == OK
        recs = inst.logs()
        assert recs, "logging on, but nothing logged through init and a step"
        for r in recs:
            assert r.category in cats, f"message in undeclared category {r.category!r}: {r}"
            assert r.instance_name == "lipjaw"


def test_errors_are_logged_with_logging_off(fmu):
    with Instance(fmu, logging_on=False) as inst:
        inst.initialize({lx.MESH_LEVEL_PARAM: 0})
        quiet = list(inst.logs())
        st, _ = inst.get_real([999_999])
        assert st == ERROR
        new = [r for r in inst.logs() if r not in quiet]
        assert any(r.status == ERROR for r in new), "an error must be logged even with logging off"
        assert all(r.status != OK for r in quiet), "debug messages leaked with logging off"


def test_component_environment_is_passed_back(fmu):
    with Instance(fmu) as inst:
        inst.get_real([999_999])  # forces an error message
        assert inst.logs() and all(r.env == inst.env_id for r in inst.logs())


def test_the_solver_line_names_what_halved_the_steps(fmu):
    """logSolver's line counts the halvings by cause: with a 0.01 mm error bound the first 10 ms
    of upper 3 + lower 2 at 0.1 is halved for the local error estimate, and only for it."""
    with Instance(fmu, logging_on=True) as inst:
        assert _set_logging(inst, True, ["logSolver"]) == OK
        inst.initialize({lx.MESH_LEVEL_PARAM: 0, "solver.maxStepError": 0.01,
                         "solver.maxPenetrationIncrease": 1e9, "solver.maxPenetration": 1e9})
        names = lx.upper_lower_all_layers(3, 2)
        assert inst.set_real(names, [0.1] * len(names)) == OK
        assert inst.do_step(0.0, lx.COMM_STEP) == OK
        lines = [r.message for r in inst.logs() if r.category == "logSolver"]
        assert len(lines) == 1, lines
        n = int(lines[0].split(" halved")[0].split(", ")[-1])
        assert n > 0, lines[0]
        assert f"{n} halved ({n} maxStepError)" in lines[0], lines[0]


def _debug_categories(inst, since):
    """Categories of the non-error messages logged after the first `since` records."""
    return {r.category for r in inst.logs()[since:] if r.status < ERROR}


def test_set_debug_logging_follows_the_standard(fmu):
    """FMI 2.0 §2.1.5: loggingOn with no categories switches every category on, with categories
    only those are logged, and loggingOn false switches debug logging off."""
    with Instance(fmu, logging_on=False) as inst:
        assert _set_logging(inst, True, []) == OK
        n = len(inst.logs())
        inst.initialize({lx.MESH_LEVEL_PARAM: 0})
        assert "logCalls" in _debug_categories(inst, n), "zero categories must switch all on"
        assert _set_logging(inst, True, ["logSolver"]) == OK
        n = len(inst.logs())
        assert inst.do_step(0.0, lx.COMM_STEP) == OK
        assert _debug_categories(inst, n) == {"logSolver"}, inst.log_text()
        assert _set_logging(inst, False, ["logSolver"]) == OK
        n = len(inst.logs())
        assert inst.do_step(lx.COMM_STEP, lx.COMM_STEP) == OK
        assert _debug_categories(inst, n) == set(), inst.log_text()


def test_callbacks_are_copied_at_instantiate(fmu):
    """FMI.md: the FMU copies the logger and componentEnvironment out of the callbacks struct in
    fmi2Instantiate (the importer may reuse or free the struct afterwards). Clobber the struct
    after instantiation: later messages still reach the original logger with the original
    environment."""
    from fmpy.fmi2 import fmi2CallbackLoggerTYPE

    def body():
        with Instance(fmu) as inst:
            assert inst.component
            env = inst.env_id
            inst.callbacks.logger = fmi2CallbackLoggerTYPE()  # NULL
            inst.callbacks.componentEnvironment = None
            inst.clear_logs()
            st, _ = inst.get_real([999_999])  # an error, always logged
            assert st == ERROR
            assert any(r.status == ERROR and r.env == env for r in inst.logs()), inst.log_text()
    assert run_isolated(body) == 0
