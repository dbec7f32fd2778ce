"""The README's Python example, run as a newcomer would paste it: it must run as written (with
the FMU path pointed at the FMU under test), print no fmpy warnings, and give the paper run's
upper ring 3 + lower ring 2 (the same inputs, at the example's 5 ms communication steps against
the suite's 10 ms: within the 0.18 mm the README's step study gives, and 2 mm² of area)."""

from __future__ import annotations

import ast
import subprocess
import sys

from conftest import REPO


def _example() -> str:
    text = (REPO / "README.md").read_text(encoding="utf-8")
    start = text.index("## Driving the FMU from Python")
    begin = text.index("```python\n", start) + len("```python\n")
    return text[begin:text.index("```", begin)]


def test_readme_example_runs_cleanly_and_agrees_with_the_paper_run(fmu_file, level, request):
    code = _example()
    assert '"target/fmu/LipJaw.fmu"' in code, "the example no longer names the FMU it builds"
    code = code.replace('"target/fmu/LipJaw.fmu"', repr(str(fmu_file)))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=300, cwd=REPO)
    assert out.returncode == 0, out.stderr
    printed = out.stdout + out.stderr
    assert "Warning" not in printed, printed
    t, pu, pl, a = ast.literal_eval(out.stdout.strip().splitlines()[-1])
    assert t == 0.5
    if level != 1:
        return  # the example runs the FMU's default mesh level, 1
    # Only now the paper runs (the suite's shared fixture): below level 1 they are not needed.
    ref = request.getfixturevalue("paper_runs")["U3L2"].final
    assert abs(pu - ref["Pu"]) < 0.18 and abs(pl - ref["Pl"]) < 0.18, (pu, pl, ref)
    assert abs(a - ref["A"]) < 2.0, (a, ref)
