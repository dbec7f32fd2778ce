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

`--targets` is a list of duration_s:area_mm2 holds. It prints, at the end of every hold, the area
against its target and the command, and the run's wall time against the simulated time.
"""

from __future__ import annotations

import argparse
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
AREA = "lips.openingArea"
OUTPUTS = (AREA, "lips.openingWidth", "lips.openingHeight", "lips.upperProtrusion",
           "lips.lowerProtrusion")


@dataclass
class Run:
    """One closed-loop run: per communication point t, target, command and outputs."""

    t: list[float] = field(default_factory=list)
    target: list[float] = field(default_factory=list)
    u: list[float] = field(default_factory=list)
    y: dict[str, list[float]] = field(default_factory=lambda: {n: [] for n in OUTPUTS})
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
        comm: float = 0.01, ki: float = 0.1) -> Run:
    """Runs the loop for the holds' total duration; `ki` in 1/(mm²·s)."""
    md = fmpy.read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzip = tempfile.mkdtemp(prefix="lipjaw-loop-")
    out = Run()
    try:
        fmpy.extract(str(fmu), unzip)
        slave = FMU2Slave(guid=md.guid, unzipDirectory=unzip,
                          modelIdentifier=md.coSimulation.modelIdentifier, instanceName="loop")
        slave.instantiate()
        slave.setInteger([vr["mesh.level"]], [level])
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        slave.exitInitializationMode()
        duration = sum(d for d, _ in holds)
        steps = round(duration / comm)
        u = 0.0
        t0 = time.perf_counter()
        for k in range(steps + 1):
            t = k * comm
            y = dict(zip(OUTPUTS, slave.getReal([vr[n] for n in OUTPUTS])))
            target = target_at(holds, t)
            out.t.append(t)
            out.target.append(target)
            out.u.append(u)
            for n in OUTPUTS:
                out.y[n].append(y[n])
            if k == steps:
                break
            u = min(1.0, max(0.0, u + ki * (y[AREA] - target) * comm))
            slave.setReal([vr[n] for n in ROUNDING], [u] * len(ROUNDING))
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
    ap.add_argument("--csv", help="write t, target, u and the outputs at every communication point")
    a = ap.parse_args()
    holds = [tuple(float(x) for x in h.split(":")) for h in a.targets.split(",")]
    comm = a.comm_ms * 1e-3
    r = run(a.fmu, holds, a.level, comm, a.ki)
    print(f"level {a.level}, communication step {a.comm_ms:g} ms, ki {a.ki:g} /(mm²·s): {r.status}")
    print("| hold ends at (s) | target A (mm²) | A (mm²) | W (mm) | H (mm) | command u |")
    print("|---|---|---|---|---|---|")
    for i, (_, area) in zip(hold_ends(holds, comm), holds):
        if i >= len(r.t):
            break
        print(f"| {r.t[i]:.2f} | {area:.1f} | {r.y[AREA][i]:.2f} | "
              f"{r.y['lips.openingWidth'][i]:.2f} | {r.y['lips.openingHeight'][i]:.2f} | {r.u[i]:.3f} |")
    if a.csv:
        with open(a.csv, "w") as f:
            f.write(",".join(["t", "target", "u", *OUTPUTS]) + "\n")
            for k in range(len(r.t)):
                row = [r.t[k], r.target[k], r.u[k], *(r.y[n][k] for n in OUTPUTS)]
                f.write(",".join(f"{x:.6g}" for x in row) + "\n")
    sim = r.t[-1]
    print(f"wall {r.wall_s:.2f} s for {sim:.2f} s simulated (real-time factor, simulated / wall: "
          f"{sim / r.wall_s:.2f})")
    return 0 if r.status == "ok" else 1


if __name__ == "__main__":
    sys.exit(main())
