"""Fixtures of the fmpy suite: the FMU under test, its extracted copy, the paper runs.

Environment:
- ``LIPJAW_FMU``: the FMU to test (default ``target/fmu/LipJaw.fmu`` of this repository).
- ``LIPJAW_TEST_LEVEL``: ``mesh.level`` of the paper and stability runs (default 1, the default level,
  which keeps the suite to a few minutes).
- ``LIPJAW_JOBS``: processes for the independent paper runs (default 2).
- ``LIPJAW_CLI``: the library runner binary (default ``target/release/lipjaw``; built with cargo
  when missing).
"""

from __future__ import annotations

import os
import pathlib
import sys

import pytest

HERE = pathlib.Path(__file__).resolve().parent
REPO = HERE.parent.parent
sys.path.insert(0, str(REPO / "scripts"))
sys.path.insert(0, str(HERE))

import lipjaw_experiments as lx  # noqa: E402
from harness import Fmu  # noqa: E402

_PAPER_RUNS: dict = {}


def fmu_path() -> pathlib.Path:
    return pathlib.Path(os.environ.get("LIPJAW_FMU", REPO / "target" / "fmu" / "LipJaw.fmu"))


def test_level() -> int:
    return int(os.environ.get("LIPJAW_TEST_LEVEL", "1"))


test_level.__test__ = False  # not a test


@pytest.fixture(scope="session")
def fmu_file() -> pathlib.Path:
    p = fmu_path()
    if not p.is_file():
        pytest.fail(f"no FMU at {p}: run scripts/build-fmu or set LIPJAW_FMU", pytrace=False)
    return p


@pytest.fixture(scope="session")
def fmu(fmu_file, tmp_path_factory) -> Fmu:
    import fmpy

    d = tmp_path_factory.mktemp("fmu")
    fmpy.extract(str(fmu_file), str(d))
    return Fmu(d)


@pytest.fixture(scope="session")
def level() -> int:
    return test_level()


@pytest.fixture(scope="session")
def paper() -> dict:
    return lx.load_paper()


@pytest.fixture(scope="session")
def paper_runs(fmu, level) -> dict:
    """Every case of experiments 1-3 through fmpy.simulate_fmu at the test level, by name."""
    if not _PAPER_RUNS:
        jobs = int(os.environ.get("LIPJAW_JOBS", "2"))
        runs = lx.run_cases(fmu.dir, lx.all_cases(), level, jobs=jobs)
        _PAPER_RUNS.update({r.case.name: r for r in runs})
    return _PAPER_RUNS


def pytest_terminal_summary(terminalreporter, exitstatus, config):
    """Prints the tables beside the paper's values with per-cell errors (and saves them)."""
    if not _PAPER_RUNS:
        return
    import lipjaw_report as rep

    paper = lx.load_paper()
    runs = list(_PAPER_RUNS.values())
    tr = terminalreporter
    tr.section(f"LipJaw against the paper (FMU via fmpy, mesh.level {test_level()})")
    md = []
    for n in lx.EXPERIMENTS:
        if any(r.case.experiment == n for r in runs):
            tr.write_line(rep.text_table(n, runs, paper))
            md.append(rep.markdown_table(n, runs, paper))
    out = REPO / "target" / "pytest-paper-tables.md"
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text("\n".join(md), encoding="utf-8")
        tr.write_line(f"(saved to {out})")
    except OSError:
        pass
