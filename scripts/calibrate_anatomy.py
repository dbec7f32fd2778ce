"""Least-squares calibration of the free anatomy parameters against Tables 1 and 2.

Minimises, over a chosen set of anatomy parameters each inside a box, the sum of squared
residuals (ours − paper) / scale of every cell of experiments 1 and 2 (Pu, Pl, W, H, A of the 16
cases), the scales being the issue's RMS targets (1 mm for protrusion, 4 mm for W, 1.5 mm for H,
15 mm² for A): the cost is the sum of each metric's squared RMS in units of its target times the
number of cases. `--findings-weight w` adds w per failing finding of the two experiments.

Two methods: a compass (coordinate) search, the default, derivative-free, which follows the cost
across the jumps where a lip point comes into contact and W changes by millimetres; and
Levenberg–Marquardt with a forward-difference Jacobian (step `--fd-step` of each box width),
which those jumps stall. `--method oat` is no fit but a one-at-a-time sensitivity screen: each
parameter moved by ±`--fd-step` of its box, the findings gained and lost written to
`<out>/sensitivity.md` (`--all-anatomy` frees every anatomy parameter in its validated range).

Every case is one `lipjaw reproduce --experiment E --case NAME --json` process (the in-process
simulator, the code the FMU runs), `--jobs` at a time; with a findings weight each experiment is
one process. Every evaluation is appended to `<out>/evaluations.csv`; the best point and its
per-cell table go to `<out>/best.json`.

This fits documented anatomical parameters to the paper's tables (calibration); it never touches
the outputs. Whether the result is adopted is a separate decision (findings, stability,
experiment 3's jaw calibration), made and recorded by hand (docs/paper-agreement.md, "Least-squares calibration of the free anatomy").
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import csv
import json
import math
import pathlib
import subprocess
import sys
import time
import xml.etree.ElementTree as ET

import numpy as np

import lipjaw_experiments as lx

ROOT = pathlib.Path(__file__).resolve().parent.parent
METRICS = lx.METRICS
#: The issue's RMS targets, used as residual scales.
SCALE = {"Pu": 1.0, "Pl": 1.0, "W": 4.0, "H": 1.5, "A": 15.0}
#: Findings that `lipjaw reproduce --json` checks within experiments 1 and 2 (8 + 4).
N_FINDINGS = 12
#: Penalty residual (in target units) for a case that does not complete.
FAILED = 10.0

#: Default free parameters and boxes (mm): the rest opening, the rings' geometry, the margin,
#: the incisor edge, the arch, the lip heights and the upper lip's lean (session 8; session 6's
#: fit had the opening width in [20, 40] and no lean). The subject's measured dimensions (mouth
#: width, lip thicknesses, overbite, overjet) are left at their values.
DEFAULT_PARAMS = {
    "restLipGap": (2.0, 5.0),
    "restOpeningWidth": (12.0, 40.0),
    "ooRingWidth": (3.0, 5.0),
    "ooRingBow": (0.0, 4.0),
    "marginTeethGap": (0.0, 6.0),
    "marginGapExtent": (4.0, 12.0),
    "upperIncisorEdge": (-3.0, 0.0),
    "archRadius": (35.0, 60.0),
    "upperLipHeight": (15.0, 20.0),
    "lowerLipHeight": (15.0, 20.0),
    "upperLipSetback": (0.0, 4.0),
}


def paper_cells() -> list[tuple[int, str, dict]]:
    """(experiment, case name, {metric: paper value}) for the 16 cells of Tables 1 and 2."""
    paper = lx.load_paper()
    return [(c.experiment, c.name, lx.paper_values(paper, c)) for c in lx.all_cases((1, 2))]


def _anatomy_reals(xml_path: pathlib.Path):
    """(short name, attributes of its <Real>) of every anatomy parameter in modelDescription.xml."""
    for sv in ET.parse(xml_path).getroot().iter("ScalarVariable"):
        name = sv.get("name", "")
        real = sv.find("Real")
        if name.startswith("anatomy.") and real is not None:
            yield name.removeprefix("anatomy."), real.attrib


def model_defaults(xml_path: pathlib.Path) -> dict[str, float]:
    """The anatomy parameters' start values (the model's defaults) from modelDescription.xml."""
    return {n: float(r["start"]) for n, r in _anatomy_reals(xml_path) if "start" in r}


def model_boxes(xml_path: pathlib.Path) -> dict[str, tuple[float, float]]:
    """Every anatomy parameter's validated range [min, max] from modelDescription.xml."""
    return {n: (float(r["min"]), float(r["max"])) for n, r in _anatomy_reals(xml_path) if "min" in r}


def point_key(z: np.ndarray) -> tuple:
    """The cache key of a point of the unit box."""
    return tuple(np.round(z, 9))


def reproduce_json(exe: str, level: int, exp: int, anatomy: dict, case: str | None = None):
    """`lipjaw reproduce --json` of one experiment (or one of its cases), parsed; None if the
    run fails."""
    args = [exe, "reproduce", "--experiment", str(exp), "--level", str(level), "--json"]
    if case is not None:
        args += ["--case", case]
    for k, v in anatomy.items():
        args += ["--anatomy", f"{k}={v:.6g}"]
    p = subprocess.run(args, capture_output=True, text=True)
    if p.returncode != 0:
        return None
    try:
        return json.loads(p.stdout)
    except json.JSONDecodeError:
        return None


def run_case(exe: str, level: int, exp: int, name: str, anatomy: dict) -> dict | None:
    d = reproduce_json(exe, level, exp, anatomy, name)
    return d["cases"][0] if d and d.get("cases") else None


def run_experiment(exe: str, level: int, exp: int, anatomy: dict):
    """All cases of one experiment in one process: ({case: row}, {finding id: holds}) or None."""
    d = reproduce_json(exe, level, exp, anatomy)
    if not d or "findings" not in d:
        return None
    return {c["name"]: c for c in d["cases"]}, {f["id"]: f["holds"] for f in d["findings"]}


class Problem:
    def __init__(self, a):
        self.exe = a.exe
        self.level = a.level
        self.names = list(a.params)
        self.lo = np.array([a.params[n][0] for n in self.names])
        self.hi = np.array([a.params[n][1] for n in self.names])
        self.cells = paper_cells()
        self.pool = cf.ThreadPoolExecutor(max_workers=a.jobs)
        self.out = pathlib.Path(a.out)
        self.out.mkdir(parents=True, exist_ok=True)
        self.log = self.out / "evaluations.csv"
        self.cache: dict[tuple, tuple] = {}
        #: The findings (ids) that hold at each evaluated point (with a findings weight).
        self.held: dict[tuple, set[str]] = {}
        self.n_eval = 0
        #: Cost per finding of experiments 1-2 that fails (0: findings ignored, and every case
        #: runs in its own process).
        self.findings_weight = a.findings_weight

    def anatomy(self, z: np.ndarray) -> dict:
        return {n: float(v) for n, v in zip(self.names, self.lo + z * (self.hi - self.lo))}

    def evaluate(self, z: np.ndarray, tag: str) -> tuple[np.ndarray, list]:
        key = point_key(z)
        if key in self.cache:
            return self.cache[key]
        anat = self.anatomy(z)
        t0 = time.perf_counter()
        held: set[str] = set()
        if self.findings_weight > 0.0:
            futs = [
                self.pool.submit(run_experiment, self.exe, self.level, e, anat) for e in (1, 2)
            ]
            runs = [f.result() for f in futs]
            rows = []
            for e, n, _ in self.cells:
                run = runs[e - 1]
                rows.append(run[0].get(n) if run else None)
            for run in runs:
                if run:
                    held |= {k for k, v in run[1].items() if v}
        else:
            futs = [
                self.pool.submit(run_case, self.exe, self.level, e, n, anat)
                for e, n, _ in self.cells
            ]
            rows = [f.result() for f in futs]
        r, table = [], []
        for (e, n, paper), row in zip(self.cells, rows):
            for m in METRICS:
                if row is None:
                    r.append(FAILED)
                    table.append((e, n, m, None, paper[m]))
                else:
                    r.append((row[m] - paper[m]) / SCALE[m])
                    table.append((e, n, m, row[m], paper[m]))
        if self.findings_weight > 0.0:
            # The 12 findings the two experiments check on their own (T2's "all layers protrude
            # more than one" needs both); a failed run counts all of its findings as failing.
            failing = N_FINDINGS - len(held)
            # One residual per finding (failing: √weight, holding: 0), so the cost is linear in the
            # number failing and the residual vector has a fixed length.
            r += [math.sqrt(self.findings_weight)] * failing + [0.0] * (N_FINDINGS - failing)
        r = np.array(r)
        self.n_eval += 1
        self.write(anat, r, table, rows, held, tag, time.perf_counter() - t0)
        self.cache[key] = (r, table)
        self.held[key] = held
        return r, table

    def rms(self, table, exp):
        out = {}
        for m in METRICS:
            err = [o - p for e, _, mm, o, p in table if e == exp and mm == m and o is not None]
            out[m] = math.sqrt(sum(x * x for x in err) / len(err)) if err else float("nan")
        return out

    def write(self, anat, r, table, rows, held, tag, wall):
        new = not self.log.exists()
        failed = sum(1 for row in rows if row is None)
        rec = {"eval": self.n_eval, "tag": tag, "cost": float(r @ r), "failed": failed}
        rec.update({k: round(v, 6) for k, v in anat.items()})
        for exp in (1, 2):
            rec.update({f"rms{exp}_{m}": round(v, 4) for m, v in self.rms(table, exp).items()})
        if self.findings_weight > 0.0:
            rec["findings_held"] = len(held)
        rec["max_pen_mm"] = max((row["max_penetration_mm"] for row in rows if row), default=0.0)
        rec["wall_s"] = round(wall, 2)
        with self.log.open("a", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(rec))
            if new:
                w.writeheader()
            w.writerow(rec)
        print(
            f"[{self.n_eval:3d} {tag:>5}] cost {rec['cost']:8.2f} failed {failed} "
            + " ".join(f"{k}={v:.3g}" for k, v in anat.items()),
            flush=True,
        )


def levenberg_marquardt(evaluate, z0: np.ndarray, iterations: int, h: float):
    """Box-constrained Levenberg–Marquardt in the unit box: `evaluate(z, tag)` returns the
    residual vector and a payload; returns (cost, z, payload) of the best point evaluated."""
    z = z0.copy()
    r, table = evaluate(z, "start")
    cost, lam = float(r @ r), 1e-2
    best = (cost, z.copy(), table)
    for it in range(iterations):
        cols = []
        for j in range(len(z)):
            step = h if z[j] + h <= 1.0 else -h
            zj = z.copy()
            zj[j] += step
            rj, _ = evaluate(zj, f"J{it}.{j}")
            cols.append((rj - r) / step)
        jac = np.array(cols).T
        jtj, g = jac.T @ jac, jac.T @ r
        improved = False
        # Coordinates on a face of the box whose descent direction points out of it stay
        # there (the active set); the step is solved on the others.
        free = ~(((z <= 0.0) & (g > 0.0)) | ((z >= 1.0) & (g < 0.0)))
        if not free.any():
            break
        for _ in range(6):
            a = jtj + lam * np.diag(np.diag(jtj) + 1e-9)
            dz = np.zeros_like(z)
            dz[free] = -np.linalg.solve(a[np.ix_(free, free)], g[free])
            # Trust region in the unit box: no coordinate moves more than a quarter box per step.
            big = np.max(np.abs(dz))
            if big > 0.25:
                dz *= 0.25 / big
            zn = np.clip(z + dz, 0.0, 1.0)
            rn, tn = evaluate(zn, f"step{it}")
            cn = float(rn @ rn)
            if cn < cost:
                z, r, cost, table, lam = zn, rn, cn, tn, lam / 3.0
                improved = True
                break
            lam *= 4.0
        if cost < best[0]:
            best = (cost, z.copy(), table)
        if not improved:
            print("no step lowers the cost; stopping", flush=True)
            break
    return best


def compass_search(evaluate, z0: np.ndarray, sweeps: int, h: float, h_min: float = 0.01):
    """Coordinate (compass) search in the unit box: each sweep tries z ± h·e_j for every
    coordinate in turn and keeps any point that lowers the cost; a sweep without a gain halves
    h. Derivative-free, so it follows the cost across the jumps that defeat a Jacobian (a lip
    point coming into contact changes W by millimetres). Returns (cost, z, payload) of the
    best point evaluated."""
    z = z0.copy()
    r, payload = evaluate(z, "start")
    cost = float(r @ r)
    for sweep in range(sweeps):
        gained = False
        for j in range(len(z)):
            for sign in (1.0, -1.0):
                zn = z.copy()
                zn[j] = min(1.0, max(0.0, z[j] + sign * h))
                if zn[j] == z[j]:
                    continue
                rn, pn = evaluate(zn, f"c{sweep}.{j}{'+' if sign > 0 else '-'}")
                cn = float(rn @ rn)
                if cn < cost:
                    z, cost, payload, gained = zn, cn, pn, True
                    break
        if not gained:
            h *= 0.5
            if h < h_min:
                break
    return cost, z, payload


def sensitivity(pb: Problem, z0: np.ndarray, h: float) -> str:
    """One-at-a-time screen: every parameter moved by ±h of its box from the start point, the
    others held; returns a Markdown table of the findings gained and lost against the start,
    each experiment's RMS per metric and upper 3 + lower 2's metrics."""
    case = (2, "U3L2")

    def cells(table):
        return {m: o for e, n, m, o, _ in table if (e, n) == case}

    def row(label, r, table, held):
        rms = [pb.rms(table, e) for e in (1, 2)]
        c = cells(table)
        gained, lost = sorted(held - base), sorted(base - held)
        failed = any(o is None for *_, o, _ in table)
        return (
            f"| {label} | {'run failed' if failed else len(held)} | {', '.join(gained) or '–'} "
            f"| {', '.join(lost) or '–'} | "
            + " | ".join("/".join(f"{x[m]:.2f}" for m in METRICS) for x in rms)
            + " | "
            + "/".join("–" if c.get(m) is None else f"{c[m]:.2f}" for m in METRICS)
            + " |"
        )

    r0, t0 = pb.evaluate(z0, "start")
    base = pb.held[point_key(z0)]
    lines = [
        f"Findings of experiments 1-2 that hold (of {N_FINDINGS}), gained and lost against the "
        f"start point; RMS Pu/Pl/W/H/A per experiment; {case[1]}'s Pu/Pl/W/H/A (mm, mm²). Mesh "
        f"level {pb.level}; each parameter moved by ±{h:g} of its box, the others at the start.",
        "",
        "Holding at the start: " + ", ".join(sorted(base)) + ".",
        "",
        "| anatomy | held | gained | lost | RMS exp. 1 | RMS exp. 2 | " + case[1] + " |",
        "|---|---|---|---|---|---|---|",
        row("start", r0, t0, base),
    ]
    for j, name in enumerate(pb.names):
        for sign in (-1.0, 1.0):
            z = z0.copy()
            z[j] = min(1.0, max(0.0, z0[j] + sign * h))
            if z[j] == z0[j]:
                continue
            r, t = pb.evaluate(z, f"s{j}{'+' if sign > 0 else '-'}")
            value = pb.anatomy(z)[name]
            lines.append(row(f"{name} = {value:.4g}", r, t, pb.held[point_key(z)]))
    return "\n".join(lines) + "\n"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--level", type=int, default=0)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument(
        "--method",
        choices=["compass", "lm", "oat"],
        default="compass",
        help="compass search, Levenberg-Marquardt, or a one-at-a-time sensitivity screen "
        "(oat: needs --findings-weight > 0; writes OUT/sensitivity.md)",
    )
    ap.add_argument("--iterations", type=int, default=5, help="LM iterations or compass sweeps")
    ap.add_argument(
        "--fd-step",
        type=float,
        default=0.1,
        help="LM difference step / first compass step, as a fraction of each box width",
    )
    ap.add_argument("--exe", default=str(ROOT / "target/release/lipjaw"))
    ap.add_argument("--out", default=str(ROOT / "target/calibration"))
    ap.add_argument(
        "--param",
        action="append",
        default=[],
        metavar="NAME=LO:HI",
        help="free parameter and its box (repeatable; default: the built-in set)",
    )
    ap.add_argument(
        "--start",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="starting value (default: the model's, from --model-description)",
    )
    ap.add_argument(
        "--findings-weight",
        type=float,
        default=0.0,
        help="cost per failing finding of experiments 1-2 (runs each experiment in one "
        "process; 0: findings ignored)",
    )
    ap.add_argument(
        "--model-description", default=str(ROOT / "target/fmu/modelDescription.xml")
    )
    ap.add_argument(
        "--all-anatomy",
        action="store_true",
        help="every anatomy parameter of the FMU free, in its validated range (for --method oat)",
    )
    a = ap.parse_args()
    params = {}
    for p in a.param:
        name, box = p.split("=")
        lo, hi = (float(x) for x in box.split(":"))
        params[name] = (lo, hi)
    if a.all_anatomy:
        params = {**model_boxes(pathlib.Path(a.model_description)), **params}
    a.params = params or DEFAULT_PARAMS
    pb = Problem(a)
    start = model_defaults(pathlib.Path(a.model_description))
    start.update({k: float(v) for k, v in (s.split("=") for s in a.start)})
    z0 = []
    for n, lo, hi in zip(pb.names, pb.lo, pb.hi):
        if n not in start:
            sys.exit(f"no start value for {n}: give --start {n}=VALUE")
        z0.append((start[n] - lo) / (hi - lo))
    z0 = np.clip(np.array(z0), 0.0, 1.0)
    if a.method == "oat":
        if a.findings_weight <= 0.0:
            sys.exit("--method oat needs --findings-weight > 0 (it reports the findings)")
        md = sensitivity(pb, z0, a.fd_step)
        (pb.out / "sensitivity.md").write_text(md)
        print(md)
        return 0
    solver = compass_search if a.method == "compass" else levenberg_marquardt
    cost, z, table = solver(pb.evaluate, z0, a.iterations, a.fd_step)
    best = {
        "cost": cost,
        "anatomy": pb.anatomy(z),
        "rms": {str(e): pb.rms(table, e) for e in (1, 2)},
        "cells": [
            {"experiment": e, "case": n, "metric": m, "ours": o, "paper": p}
            for e, n, m, o, p in table
        ],
    }
    (pb.out / "best.json").write_text(json.dumps(best, indent=1))
    print(json.dumps({"cost": cost, "anatomy": best["anatomy"], "rms": best["rms"]}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
