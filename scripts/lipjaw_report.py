#!/usr/bin/env python3
"""Tables and figures of LipJaw's agreement with the paper, from runs of the FMU through fmpy.

Used by ``scripts/reproduce`` (which runs experiments 1-3 at the default mesh level and writes
``target/reproduce/``) and by the pytest suite (which prints the same tables at the end of a run).

Every table cell is ``ours | paper | error`` with error = ours - paper, in the paper's units
(mm, mm^2). The RMS error of a metric is sqrt(mean(error^2)) over the cases of a table, and over
all tables together.
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import math
import os
import pathlib
import sys
import time

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))

import lipjaw_experiments as lx  # noqa: E402

TABLE_TITLES = {
    1: "Table 1: one OO ring in one layer (both halves), jaw at rest",
    2: "Table 2: all layers, upper ring u + lower ring l, jaw at rest",
    3: "Table 3: upper 3 + lower 2, all layers, jaw lowered by the openers",
}
UNITS = {"Pu": "mm", "Pl": "mm", "W": "mm", "H": "mm", "A": "mm²", "jaw_opening": "mm"}


def comparison_rows(runs: list, paper: dict) -> list[dict]:
    """One row per (case, metric): ours, the paper's, the error (ours - paper)."""
    rows = []
    for r in runs:
        ref = lx.paper_values(paper, r.case)
        metrics = list(lx.METRICS) + (["jaw_opening"] if r.case.experiment == 3 else [])
        for m in metrics:
            ours = r.final.get(m, float("nan"))
            p = ref.get(m, float("nan"))
            rows.append({
                "experiment": r.case.experiment,
                "case": r.case.name,
                "metric": m,
                "ours": ours,
                "paper": p,
                "error": ours - p,
                "wall_s": r.wall_s,
            })
    return rows


def rms(rows: list[dict]) -> dict[str, float]:
    """RMS error per metric over the given rows."""
    out = {}
    for m in list(lx.METRICS) + ["jaw_opening"]:
        e = [row["error"] for row in rows if row["metric"] == m]
        if e:
            out[m] = math.sqrt(sum(x * x for x in e) / len(e))
    return out


def markdown_table(n: int, runs: list, paper: dict) -> str:
    """Experiment ``n``'s table: per case and metric ours / paper / error, RMS, wall time."""
    runs = [r for r in runs if r.case.experiment == n]
    rows = comparison_rows(runs, paper)
    metrics = list(lx.METRICS) + (["jaw_opening"] if n == 3 else [])
    levels = sorted({str(r.level) for r in runs})
    s = io.StringIO()
    s.write(f"### {TABLE_TITLES[n]} (mesh.level {', '.join(levels)})\n\n")
    s.write("Each cell: ours / paper / error (ours − paper).\n\n")
    s.write("| case | " + " | ".join(f"{m} ({UNITS[m]})" for m in metrics) + " | wall (s) |\n")
    s.write("|---" * (len(metrics) + 2) + "|\n")
    for r in runs:
        cells = []
        for m in metrics:
            row = next(x for x in rows if x["case"] == r.case.name and x["metric"] == m)
            cells.append(f"{row['ours']:.2f} / {row['paper']:.1f} / {row['error']:+.2f}")
        s.write(f"| {r.case.name} | " + " | ".join(cells) + f" | {r.wall_s:.2f} |\n")
    e = rms(rows)
    s.write("| **RMS error** | " + " | ".join(f"{e.get(m, float('nan')):.2f}" for m in metrics)
            + " | |\n")
    return s.getvalue()


def text_table(n: int, runs: list, paper: dict) -> str:
    """A plain-text version of :func:`markdown_table` for terminals."""
    runs = [r for r in runs if r.case.experiment == n]
    rows = comparison_rows(runs, paper)
    metrics = list(lx.METRICS) + (["jaw_opening"] if n == 3 else [])
    s = io.StringIO()
    s.write(f"{TABLE_TITLES[n]}: ours paper error\n")
    s.write(f"{'case':<6}" + "".join(f" | {m:^20}" for m in metrics) + " | wall s\n")
    for r in runs:
        s.write(f"{r.case.name:<6}")
        for m in metrics:
            row = next(x for x in rows if x["case"] == r.case.name and x["metric"] == m)
            s.write(f" | {row['ours']:6.2f} {row['paper']:6.1f} {row['error']:+6.2f}")
        s.write(f" | {r.wall_s:6.2f}\n")
    e = rms(rows)
    s.write(f"{'RMS':<6}" + "".join(f" | {e.get(m, float('nan')):>20.2f}" for m in metrics) + "\n")
    return s.getvalue()


def write_csv(path: os.PathLike, rows: list[dict]) -> None:
    with open(path, "w", newline="", encoding="utf-8") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0].keys()) if rows else ["case"])
        w.writeheader()
        for row in rows:
            w.writerow(row)


def _outline_outputs(run) -> dict[str, list[str]]:
    """Outline output variables, if the FMU declares any (names starting with ``outline.``)."""
    names = [k for k in run.outputs_final if k.startswith("outline.")]
    groups: dict[str, list[str]] = {}
    for k in names:
        groups.setdefault(k.rsplit("[", 1)[0].rsplit(".", 1)[0], []).append(k)
    return groups


def figures(runs: list, paper: dict, out: pathlib.Path) -> list[str]:
    """Writes the figures; returns notes about what could and could not be drawn."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Ellipse

    notes = []
    out.mkdir(parents=True, exist_ok=True)
    # Our values against the paper's, per table: one panel per metric, a bar pair per case.
    for n in sorted({r.case.experiment for r in runs}):
        rs = [r for r in runs if r.case.experiment == n]
        metrics = list(lx.METRICS) + (["jaw_opening"] if n == 3 else [])
        fig, axes = plt.subplots(1, len(metrics), figsize=(3.2 * len(metrics), 3.4))
        for ax, m in zip(axes, metrics):
            ours = [r.final.get(m, float("nan")) for r in rs]
            ref = [lx.paper_values(paper, r.case).get(m, float("nan")) for r in rs]
            x = range(len(rs))
            ax.bar([i - 0.2 for i in x], ref, 0.4, label="paper", color="0.6")
            ax.bar([i + 0.2 for i in x], ours, 0.4, label="LipJaw", color="tab:blue")
            ax.set_xticks(list(x), [r.case.name for r in rs], rotation=90, fontsize=7)
            ax.set_title(f"{m} ({UNITS[m]})")
        axes[0].legend(fontsize=7)
        fig.suptitle(TABLE_TITLES[n], fontsize=9)
        fig.tight_layout()
        fig.savefig(out / f"table{n}_bars.png", dpi=120)
        plt.close(fig)
        # Scatter: ours against the paper's, all metrics of the table, with the identity line.
        fig, ax = plt.subplots(figsize=(4.2, 4.2))
        lo, hi = 0.0, 1.0
        for m in metrics:
            ours = [r.final.get(m, float("nan")) for r in rs]
            ref = [lx.paper_values(paper, r.case).get(m, float("nan")) for r in rs]
            ax.scatter(ref, ours, label=m, s=14)
            finite = [v for v in ours + ref if math.isfinite(v)]
            if finite:
                lo, hi = min(lo, min(finite)), max(hi, max(finite))
        ax.plot([lo, hi], [lo, hi], "k--", lw=0.8)
        ax.set_xscale("symlog", linthresh=1.0)
        ax.set_yscale("symlog", linthresh=1.0)
        ax.set_xlabel("paper")
        ax.set_ylabel("LipJaw")
        ax.legend(fontsize=7)
        ax.set_title(TABLE_TITLES[n], fontsize=8)
        fig.tight_layout()
        fig.savefig(out / f"table{n}_scatter.png", dpi=120)
        plt.close(fig)

    # Lip shapes at rest and at 500 ms per case.
    has_outline = any(_outline_outputs(r) for r in runs)
    if not has_outline:
        notes.append(
            "The FMU exports no lip-outline outputs (no variable named outline.*), so the lip "
            "figures are schematics drawn from the metrics: frontal view = an ellipse of the "
            "opening's width W and height H (its area pi*W*H/4 is not the measured area A); "
            "lateral view = the lips' most anterior points displaced by Pu and Pl from rest.")
    for r in runs:
        fig, (axf, axl) = plt.subplots(1, 2, figsize=(7.5, 3.4))
        w, h = r.final.get("W", 0.0), r.final.get("H", 0.0)
        pu, pl = r.final.get("Pu", 0.0), r.final.get("Pl", 0.0)
        ref = lx.paper_values(paper, r.case)
        # Frontal: rest is the model's resting opening (metrics are relative to rest: 0 size).
        axf.add_patch(Ellipse((0, 0), max(w, 1e-3), max(h, 1e-3), fill=False, color="tab:blue",
                              lw=2, label=f"LipJaw 500 ms: W {w:.1f}, H {h:.1f}, A {r.final.get('A', 0):.1f}"))
        axf.add_patch(Ellipse((0, 0), ref["W"], ref["H"], fill=False, color="0.5", ls="--",
                              label=f"paper: W {ref['W']:.1f}, H {ref['H']:.1f}, A {ref['A']:.1f}"))
        w0 = r.history.get(lx.METRIC_OUTPUTS["W"], [0.0])[0]
        h0 = r.history.get(lx.METRIC_OUTPUTS["H"], [0.0])[0]
        if w0 > 0 and h0 > 0:
            axf.add_patch(Ellipse((0, 0), w0, h0, fill=False, color="k", lw=1,
                                  label=f"LipJaw rest: W {w0:.1f}, H {h0:.1f}"))
        else:
            axf.plot([0], [0], "k+", label="LipJaw rest: no opening")
        lim = max(30.0, w, ref["W"]) * 0.6
        axf.set_xlim(-lim, lim)
        axf.set_ylim(-lim / 2, lim / 2)
        axf.set_aspect("equal")
        axf.set_title("frontal (schematic from W, H)", fontsize=8)
        axf.set_xlabel("mm")
        axf.legend(fontsize=6, loc="upper right")
        # Lateral: upper lip point at +6 mm height, lower at -6 mm; x = protrusion.
        axl.plot([0, 0], [6, -6], "ko", label="rest")
        axl.plot([pu, pl], [6, -6], "o-", color="tab:blue", label=f"LipJaw 500 ms: Pu {pu:.1f}, Pl {pl:.1f}")
        axl.plot([ref["Pu"], ref["Pl"]], [6, -6], "s--", color="0.5",
                 label=f"paper: Pu {ref['Pu']:.1f}, Pl {ref['Pl']:.1f}")
        axl.axvline(0, color="0.8", lw=0.8)
        axl.set_xlabel("anterior displacement (mm)")
        axl.set_yticks([6, -6], ["upper lip", "lower lip"])
        axl.set_title("lateral (schematic from Pu, Pl)", fontsize=8)
        axl.legend(fontsize=6)
        fig.suptitle(f"Experiment {r.case.experiment}, {r.case.name}", fontsize=9)
        fig.tight_layout()
        fig.savefig(out / f"lips_exp{r.case.experiment}_{r.case.name}.png", dpi=110)
        plt.close(fig)
        # Time histories of every metric.
    fig, axes = plt.subplots(len(lx.METRICS), 1, figsize=(7, 9), sharex=True)
    for ax, m in zip(axes, lx.METRICS):
        v = lx.METRIC_OUTPUTS[m]
        for r in runs:
            if v in r.history:
                ax.plot(r.history["time"], r.history[v], lw=0.8, label=r.case.name)
        ax.set_ylabel(f"{m} ({UNITS[m]})")
    axes[-1].set_xlabel("time (s)")
    axes[0].legend(fontsize=5, ncol=7)
    fig.tight_layout()
    fig.savefig(out / "histories.png", dpi=110)
    plt.close(fig)
    return notes


def write_report(runs: list, paper: dict, out: pathlib.Path, fmu: str, wall_total: float) -> None:
    """Writes every table (Markdown and CSV), the RMS errors, the wall times and the figures."""
    out.mkdir(parents=True, exist_ok=True)
    rows = comparison_rows(runs, paper)
    notes = figures(runs, paper, out / "figures")
    md = io.StringIO()
    levels = sorted({str(r.level) for r in runs})
    md.write("# LipJaw against the paper (through the FMU with fmpy)\n\n")
    md.write(f"FMU: `{fmu}`; mesh.level {', '.join(levels)}; {len(runs)} runs; "
             f"total wall time {wall_total:.1f} s.\n\n")
    for n in sorted({r.case.experiment for r in runs}):
        md.write(markdown_table(n, runs, paper) + "\n")
        write_csv(out / f"table{n}.csv", [x for x in rows if x["experiment"] == n])
    md.write("### RMS error per metric\n\n| table | " + " | ".join(
        list(lx.METRICS) + ["jaw_opening"]) + " |\n" + "|---" * 7 + "|\n")
    for n in sorted({r.case.experiment for r in runs}):
        e = rms([x for x in rows if x["experiment"] == n])
        md.write(f"| {n} | " + " | ".join(
            f"{e[m]:.2f}" if m in e else "" for m in list(lx.METRICS) + ["jaw_opening"]) + " |\n")
    e = rms([x for x in rows if x["metric"] in lx.METRICS])
    md.write("| all | " + " | ".join(f"{e[m]:.2f}" for m in lx.METRICS) + " | |\n\n")
    md.write("### Wall time per run\n\n| experiment | case | wall (s) |\n|---|---|---|\n")
    for r in runs:
        md.write(f"| {r.case.experiment} | {r.case.name} | {r.wall_s:.2f} |\n")
    md.write("\n### Figures\n\n")
    for n in sorted({r.case.experiment for r in runs}):
        md.write(f"- `figures/table{n}_bars.png`, `figures/table{n}_scatter.png`\n")
    md.write("- `figures/lips_exp<N>_<case>.png` (one per case), `figures/histories.png`\n")
    for note in notes:
        md.write(f"\nNote: {note}\n")
    (out / "report.md").write_text(md.getvalue(), encoding="utf-8")
    write_csv(out / "all_tables.csv", rows)
    (out / "wall_times.csv").write_text(
        "experiment,case,wall_s\n" + "".join(
            f"{r.case.experiment},{r.case.name},{r.wall_s:.4f}\n" for r in runs), encoding="utf-8")
    with open(out / "runs.json", "w", encoding="utf-8") as f:
        json.dump([r.to_json() for r in runs], f)


def outline_figures(cases: list, out: pathlib.Path, level, jobs: int) -> list[str]:
    """Frontal and lateral lip outlines at rest and at 500 ms for every case, from the library
    runner (`lipjaw outline`, the same code path as the FMU, whose results the suite checks to be
    identical). Returns notes."""
    import concurrent.futures as cf
    import subprocess

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cli = os.environ.get("LIPJAW_CLI", str(lx.REPO / "target/release/lipjaw"))
    if not os.path.exists(cli):
        return [f"no lipjaw CLI at {cli}: real lip outlines were not drawn"]

    def one(case):
        cmd = [cli, "outline", "--experiment", str(case.experiment), "--case", case.name]
        if level is not None:
            cmd += ["--level", str(level)]
        p = subprocess.run(cmd, capture_output=True, text=True)
        return case, (json.loads(p.stdout) if p.returncode == 0 else p.stderr.strip())

    notes = []
    with cf.ThreadPoolExecutor(max_workers=max(1, jobs)) as ex:
        for case, d in ex.map(one, cases):
            if isinstance(d, str):
                notes.append(f"outline of {case.name} failed: {d}")
                continue
            fig, (axf, axl) = plt.subplots(1, 2, figsize=(9, 3.6), gridspec_kw={"width_ratios": [2, 1]})
            for snap, col, lab in [(d["rest"], "0.55", "rest"), (d["end"], "tab:blue", "500 ms")]:
                fr = snap["frontal_x_upper_lower"]
                xs = [c[0] for c in fr]
                axf.plot(xs, [c[1] for c in fr], "-", color=col, label=f"upper lip margin, {lab}")
                axf.plot(xs, [c[2] for c in fr], "--", color=col, label=f"lower lip margin, {lab}")
                pr = snap["profile_z_y"]
                axl.plot([p[0] for p in pr], [p[1] for p in pr], "o-", ms=2, color=col, label=lab)
            axf.set_aspect("equal")
            axf.set_xlim(-32, 32)
            axf.set_ylim(-12, 12)
            axf.set_xlabel("x (mm, lateral)")
            axf.set_ylabel("y (mm)")
            axf.set_title("frontal: lip margins in projection", fontsize=8)
            axf.legend(fontsize=6, loc="lower center", ncol=2)
            axl.set_aspect("equal")
            axl.set_xlabel("z (mm, anterior)")
            axl.set_title("lateral: midsagittal skin profile", fontsize=8)
            axl.legend(fontsize=6)
            fig.suptitle(f"Experiment {case.experiment}, {case.name}", fontsize=9)
            fig.tight_layout()
            fig.savefig(out / f"outline_exp{case.experiment}_{case.name}.png", dpi=110)
            plt.close(fig)
    return notes


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--fmu", default=os.environ.get("LIPJAW_FMU", str(lx.REPO / "target/fmu/LipJaw.fmu")))
    ap.add_argument("--level", type=int, default=None,
                    help="mesh.level (default: the FMU's start value, the default level)")
    ap.add_argument("--experiments", default="1,2,3")
    ap.add_argument("--jobs", type=int, default=int(os.environ.get("LIPJAW_JOBS", "2")))
    ap.add_argument("--out", default=str(lx.REPO / "target/reproduce"))
    a = ap.parse_args(argv)
    fmu = pathlib.Path(a.fmu)
    if not fmu.exists():
        print(f"error: no FMU at {fmu} (run scripts/build-fmu)", file=sys.stderr)
        return 2
    cases = lx.all_cases(int(x) for x in a.experiments.split(","))
    paper = lx.load_paper()
    t0 = time.perf_counter()

    def progress(i, n, r):
        f = r.final
        print(f"[{i:2d}/{n}] experiment {r.case.experiment} {r.case.name:<6} {r.wall_s:7.2f} s  "
              + "  ".join(f"{m}={f.get(m, float('nan')):.2f}" for m in lx.METRICS)
              + (f"  jaw={f.get('jaw_opening', float('nan')):.1f}" if r.case.experiment == 3 else ""),
              flush=True)

    runs = lx.run_cases(fmu, cases, a.level, jobs=a.jobs, progress=progress)
    wall = time.perf_counter() - t0
    out = pathlib.Path(a.out)
    write_report(runs, paper, out, str(fmu), wall)
    for note in outline_figures(cases, out / "figures", a.level, a.jobs):
        print("note:", note)
    for n in sorted({c.experiment for c in cases}):
        print(text_table(n, runs, paper))
    print(f"wrote {out}/report.md, table*.csv, figures/ ({len(runs)} runs, {wall:.1f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
