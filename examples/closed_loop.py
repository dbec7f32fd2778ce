#!/usr/bin/env python3
"""The FMU in a feedback loop: an integral controller sets the rounding synergy's activation so
that the lip opening's area follows a target, as a speech-motor controller would drive it.

The plant is the LipJaw FMU (fmpy, co-simulation). The command u ∈ [0, 1] drives the six OO
inputs of "upper ring 3 + lower ring 2, all layers" (the paper's rounding configuration); the
controlled output is `lips.openingArea`. More activation closes the lips (at rest the opening is
about 60 mm², at u = 0.5 about 20 mm², level 0), so the controller integrates the area's excess:

    u ← clamp(u + ki · (A − A*) · Δt, 0, 1)

with the clamp as anti-windup. Each communication step reads the outputs, sets the inputs and
calls fmi2DoStep once; a fmi2Discard ends the run (the FMU keeps its last good state).

    scripts/build-fmu
    target/venv/bin/python examples/closed_loop.py [--fmu target/fmu/LipJaw.fmu] [--level 0]
        [--comm-ms 10] [--ki 0.1] [--targets 0.3:40,0.3:25,0.4:50] [--csv FILE]
        [--lips rounding|all] [--jaw-mm J [--kj 0.05]] [--rate R] [--param NAME=VALUE]...

`--targets` is a list of duration_s:area_mm2 holds. With `--jaw-mm J` the jaw is dynamic and a
second integral loop holds its opening at J mm with the openers (bilabial closure at a given jaw
height: `--lips all --targets 0.6:0`). `LOOP_LOG=1` in the environment switches the FMU's
logging on (fmpy prints it), including the solver line of every fmi2DoStep with its halvings by
cause. It prints, at the end of every hold, the area
against its target and the command, and the run's wall time against the simulated time.
"""

from __future__ import annotations

import argparse
import os
import pathlib
import shutil
import sys
import tempfile
import time
from dataclasses import dataclass, field

import fmpy
from fmpy.fmi2 import FMU2Slave

REPO = pathlib.Path(__file__).resolve().parent.parent
#: "Upper ring 3 + lower ring 2, all layers" (experiment 2's rounding case), FMU input names.
ROUNDING = [f"OO.{half}.{layer}{ring}" for half, ring in (("upper", 3), ("lower", 2)) for layer in "DMS"]
#: Every OO input (all 24 sets), for a closure with every ring and layer.
ALL_OO = [f"OO.{half}.{layer}{ring}" for half in ("upper", "lower") for layer in "SMD" for ring in (1, 2, 3, 4)]
#: The jaw openers of the study (anterior digastric, inferior lateral pterygoid).
OPENERS = ["jaw.anteriorDigastric", "jaw.inferiorLateralPterygoid"]
AREA = "lips.openingArea"
JAW = "jaw.opening"
OUTPUTS = (AREA, "lips.openingWidth", "lips.openingHeight", "lips.upperProtrusion",
           "lips.lowerProtrusion", JAW)
#: Solver effort of the last communication step (Integer outputs): internal steps, halvings.
EFFORT = ("diagnostics.internalSteps", "diagnostics.substeps")


@dataclass
class Run:
    """One closed-loop run: per communication point t, target, command and outputs."""

    t: list[float] = field(default_factory=list)
    target: list[float] = field(default_factory=list)
    u: list[float] = field(default_factory=list)
    #: The openers' command (with a jaw target; 0 otherwise).
    v: list[float] = field(default_factory=list)
    y: dict[str, list[float]] = field(default_factory=lambda: {n: [] for n in OUTPUTS + EFFORT})
    status: str = "ok"
    wall_s: float = 0.0


def target_at(holds: list[tuple[float, float]], t: float) -> float:
    """The target area at time t of a list of (duration, area) holds (the last one continues)."""
    end = 0.0
    for duration, area in holds:
        end += duration
        if t < end - 1e-12:
            return area
    return holds[-1][1]


def run(fmu: str | pathlib.Path, holds: list[tuple[float, float]], level: int = 0,
        comm: float = 0.01, ki: float = 0.1, lips: list[str] = ROUNDING,
        jaw_mm: float | None = None, kj: float = 0.05, params: dict | None = None,
        rate: float = float("inf")) -> Run:
    """Runs the loop for the holds' total duration; `ki` in 1/(mm²·s). `lips`: the OO inputs the
    command drives. With `jaw_mm` the jaw is dynamic (`scene.jaw`) and a second integral loop
    holds its opening there with the openers, v ← clamp(v + kj·(J* − J)·Δt, 0, 1), `kj` in
    1/(mm·s). `params`: other FMU parameters (name: value; Real, Integer or Boolean). `rate`
    limits how fast the lip command may change (1/s; a step input of the OO is an impact the
    contact cannot follow, so fast gains need it)."""
    md = fmpy.read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzip = tempfile.mkdtemp(prefix="lipjaw-loop-")
    out = Run()
    try:
        fmpy.extract(str(fmu), unzip)
        slave = FMU2Slave(guid=md.guid, unzipDirectory=unzip,
                          modelIdentifier=md.coSimulation.modelIdentifier, instanceName="loop")
        slave.instantiate(loggingOn=bool(os.environ.get("LOOP_LOG")))
        slave.setInteger([vr["mesh.level"]], [level])
        if jaw_mm is not None:
            slave.setBoolean([vr["scene.jaw"]], [True])
        types = {v.name: v.type for v in md.modelVariables}
        for name, value in (params or {}).items():
            setter = {"Real": slave.setReal, "Integer": slave.setInteger,
                      "Boolean": slave.setBoolean}[types[name]]
            setter([vr[name]], [float(value) if types[name] == "Real" else value])
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        slave.exitInitializationMode()
        duration = sum(d for d, _ in holds)
        steps = round(duration / comm)
        u = v = 0.0
        t0 = time.perf_counter()
        for k in range(steps + 1):
            t = k * comm
            y = dict(zip(OUTPUTS, slave.getReal([vr[n] for n in OUTPUTS])))
            y.update(zip(EFFORT, slave.getInteger([vr[n] for n in EFFORT])))
            target = target_at(holds, t)
            out.t.append(t)
            out.target.append(target)
            out.u.append(u)
            out.v.append(v)
            for n in OUTPUTS + EFFORT:
                out.y[n].append(y[n])
            if k == steps:
                break
            du = ki * (y[AREA] - target) * comm
            u = min(1.0, max(0.0, u + max(-rate * comm, min(rate * comm, du))))
            slave.setReal([vr[n] for n in lips], [u] * len(lips))
            if jaw_mm is not None:
                v = min(1.0, max(0.0, v + kj * (jaw_mm - y[JAW]) * comm))
                slave.setReal([vr[n] for n in OPENERS], [v] * len(OPENERS))
            try:
                slave.doStep(currentCommunicationPoint=t, communicationStepSize=comm)
            except Exception as e:  # fmpy raises on fmi2Discard / fmi2Error
                out.status = f"stopped at t = {t:.3f} s: {e}"
                break
        out.wall_s = time.perf_counter() - t0
        slave.terminate()
        slave.freeInstance()
    finally:
        shutil.rmtree(unzip, ignore_errors=True)
    return out


def hold_ends(holds: list[tuple[float, float]], comm: float) -> list[int]:
    """Index of the last communication point of every hold."""
    ends, end = [], 0.0
    for duration, _ in holds:
        end += duration
        ends.append(round(end / comm))
    return ends


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fmu", default=str(REPO / "target" / "fmu" / "LipJaw.fmu"))
    ap.add_argument("--level", type=int, default=0)
    ap.add_argument("--comm-ms", type=float, default=10.0)
    ap.add_argument("--ki", type=float, default=0.1, help="integral gain, 1/(mm²·s)")
    ap.add_argument("--targets", default="0.3:40,0.3:25,0.4:50",
                    help="holds as duration_s:area_mm2, comma separated")
    ap.add_argument("--lips", choices=["rounding", "all"], default="rounding",
                    help="the OO inputs the command drives: upper 3 + lower 2 (all layers) or all 24")
    ap.add_argument("--jaw-mm", type=float, help="dynamic jaw, its opening held here by the openers")
    ap.add_argument("--kj", type=float, default=0.05, help="the jaw loop's integral gain, 1/(mm·s)")
    ap.add_argument("--rate", type=float, default=float("inf"),
                    help="largest rate of change of the lip command, 1/s (default: no limit)")
    ap.add_argument("--param", action="append", default=[], metavar="NAME=VALUE",
                    help="another FMU parameter, e.g. solver.contactAugmentations=1 (repeatable)")
    ap.add_argument("--csv", help="write t, target, u and the outputs at every communication point")
    a = ap.parse_args()
    holds = [tuple(float(x) for x in h.split(":")) for h in a.targets.split(",")]
    comm = a.comm_ms * 1e-3
    lips = ROUNDING if a.lips == "rounding" else ALL_OO
    params = {}
    for p in a.param:
        name, value = p.split("=")
        params[name] = (value.lower() in ("1", "true")) if value.lower() in ("true", "false") else (
            int(value) if value.lstrip("-").isdigit() else float(value))
    r = run(a.fmu, holds, a.level, comm, a.ki, lips, a.jaw_mm, a.kj, params, a.rate)
    jaw = "" if a.jaw_mm is None else f", jaw held at {a.jaw_mm:g} mm (kj {a.kj:g})"
    print(f"level {a.level}, communication step {a.comm_ms:g} ms, ki {a.ki:g} /(mm²·s), "
          f"{a.lips} OO{jaw}: {r.status}")
    print("| hold ends at (s) | target A (mm²) | A (mm²) | W (mm) | H (mm) | command u | "
          "jaw (mm) | openers v |")
    print("|---|---|---|---|---|---|---|---|")
    for i, (_, area) in zip(hold_ends(holds, comm), holds):
        if i >= len(r.t):
            break
        print(f"| {r.t[i]:.2f} | {area:.1f} | {r.y[AREA][i]:.2f} | "
              f"{r.y['lips.openingWidth'][i]:.2f} | {r.y['lips.openingHeight'][i]:.2f} | {r.u[i]:.3f} | "
              f"{r.y[JAW][i]:.2f} | {r.v[i]:.3f} |")
    if a.csv:
        with open(a.csv, "w") as f:
            f.write(",".join(["t", "target", "u", "v", *OUTPUTS, *EFFORT]) + "\n")
            for k in range(len(r.t)):
                row = [r.t[k], r.target[k], r.u[k], r.v[k], *(r.y[n][k] for n in OUTPUTS + EFFORT)]
                f.write(",".join(f"{x:.6g}" for x in row) + "\n")
    sim = r.t[-1]
    print(f"{sum(r.y[EFFORT[0]])} internal steps, {sum(r.y[EFFORT[1]])} of them halvings")
    print(f"wall {r.wall_s:.2f} s for {sim:.2f} s simulated (real-time factor, simulated / wall: "
          f"{sim / r.wall_s:.2f})")
    return 0 if r.status == "ok" else 1


if __name__ == "__main__":
    sys.exit(main())
