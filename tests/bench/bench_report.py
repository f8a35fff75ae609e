#!/usr/bin/env python3
"""Combine the outputs of `make bench` into build/bench/bench.json and Markdown tables.

Inputs (all written by tests/bench/run.sh):
  --core FILE      sbms-bench's JSON of the stand-alone run (core.json)
  --callgrind DIR  callgrind dumps: sbms.out.* and, with Pinocchio, pinocchio.out.*;
                   each holds the instructions of --count evaluations of one figure
                   (dump label "<model>/<figure>"); "<model>/loop" is the same loop
                   without the call, subtracted as harness cost
  --rounds DIR     optional: sbms-<r>.json and pinocchio-<r>.json of the alternated
                   rounds; the reported time of a figure is then the median over the
                   rounds of each run's median (p10/p90: medians of the runs' p10/p90)
  --curve-count N  evaluations per figure of the curve.out.* dumps (sbms-bench --curve:
                   random models rand01..rand12); with --png FILE the cost versus n is
                   drawn there (matplotlib), and least-squares fits a + b n + c n^2 say
                   how each figure grows

The ratio is Pinocchio's time (or instruction count) divided by sbms's: > 1 means sbms
is faster. Python standard library only, except matplotlib for --png.
"""
import argparse
import glob
import json
import os
import re
import statistics
import sys

# what each program's "eval" figure computes (the same H*_q and c*, checked)
EVAL = "eval"


def load(path):
    with open(path, encoding="utf-8") as f:
        return json.load(f)


def callgrind_counts(directory, prefix, count):
    """{model: {figure: instructions per evaluation}} from <prefix>.out.* dumps."""
    totals = {}
    for path in glob.glob(os.path.join(directory, prefix + ".out.*")):
        label = summary = None
        with open(path, encoding="utf-8", errors="replace") as f:
            for line in f:
                m = re.match(r"desc: Trigger: Client Request: (\S+)", line)
                if m:
                    label = m.group(1)
                m = re.match(r"summary: (\d+)", line)
                if m:
                    summary = int(m.group(1))
        if label is not None and summary is not None:
            totals[label] = summary
    per_eval = {}
    for label, total in totals.items():
        model, _, figure = label.rpartition("/")
        if figure == "loop" or not model:
            continue
        loop = totals.get(model + "/loop", 0)
        per_eval.setdefault(model, {})[figure] = round((total - loop) / count, 1)
    return per_eval


CURVE_FIGURES = ("eval", "kin", "mass", "bias", "ctrl", "plant")


def fit_quadratic(ns, ys):
    """Least-squares a + b n + c n^2 (normal equations, 3 x 3, by Cramer's rule)."""
    s = [sum(n ** k for n in ns) for k in range(5)]
    t = [sum(y * n ** k for n, y in zip(ns, ys)) for k in range(3)]
    m = [[s[0], s[1], s[2]], [s[1], s[2], s[3]], [s[2], s[3], s[4]]]

    def det(a):
        return (a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1])
                - a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0])
                + a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0]))
    d = det(m)
    coef = []
    for col in range(3):
        a = [row[:] for row in m]
        for r in range(3):
            a[r][col] = t[r]
        coef.append(det(a) / d)
    return coef


def curve(directory, count):
    """{"n": [...], "instructions": {figure: [...]}, "fit": {figure: {a, b, c, ...}}}."""
    counts = callgrind_counts(directory, "curve", count)
    names = sorted(k for k in counts if re.match(r"rand\d+$", k))
    if not names:
        return None
    ns = [int(k[4:]) for k in names]
    out = {"models": "random (sbms-bench --curve, seed BENCH_SEED + n)", "n": ns,
           "instructions": {}, "fit": {}}
    for fig in CURVE_FIGURES:
        ys = [counts[k].get(fig) for k in names]
        if any(y is None for y in ys):
            continue
        out["instructions"][fig] = ys
        a, b, c = fit_quadratic(ns, ys)
        nmax = max(ns)
        share = c * nmax ** 2 / ys[-1]
        growth = "O(n^2)" if share > 0.05 else "O(n)"
        out["fit"][fig] = {"a": round(a, 1), "b": round(b, 2), "c": round(c, 3),
                           "n2_share_at_nmax": round(share, 3), "growth": growth}
    return out


def md_curve(cv):
    figs = list(cv["instructions"])
    lines = ["### cost versus n (instructions, random models)", "",
             "| n | " + " | ".join(figs) + " |",
             "| ---: | " + " | ".join("---:" for _ in figs) + " |"]
    for i, n in enumerate(cv["n"]):
        lines.append(f"| {n} | " + " | ".join(f"{cv['instructions'][f][i]:.0f}" for f in figs) + " |")
    lines.append("")
    lines.append("fit a + b n + c n^2: " + "; ".join(
        f"{f}: {cv['fit'][f]['a']:.0f} + {cv['fit'][f]['b']:.0f} n + {cv['fit'][f]['c']:.1f} n^2 "
        f"({cv['fit'][f]['growth']}, n^2 term {100 * cv['fit'][f]['n2_share_at_nmax']:.0f} % at n = {max(cv['n'])})"
        for f in figs))
    return "\n".join(lines)


def plot_curve(cv, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.2))
    for f, style in (("eval", "o-"), ("mass", "s-"), ("bias", "^-"), ("kin", "v-"), ("ctrl", "x--")):
        if f in cv["instructions"]:
            ax1.plot(cv["n"], cv["instructions"][f], style, label=f"{f} ({cv['fit'][f]['growth']})")
    ax1.set_xlabel("n (joints)")
    ax1.set_ylabel("instructions per evaluation")
    ax1.set_title("sbms core (eval = kin + mass (H*) + bias (c*))")
    ax1.grid(True, alpha=0.3)
    ax1.legend()
    if "plant" in cv["instructions"]:
        ax2.plot(cv["n"], cv["instructions"]["plant"], "o-", color="C3",
                 label=f"plant RK4 step ({cv['fit']['plant']['growth']})")
    ax2.set_xlabel("n (joints)")
    ax2.set_ylabel("instructions per step")
    ax2.set_title("plant: one RK4 step (4 articulated-body evaluations)")
    ax2.grid(True, alpha=0.3)
    ax2.legend()
    fig.suptitle("callgrind instruction counts, random models (sbms-bench --curve)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def figures_of_runs(runs):
    """Medians over runs of each model's per-figure median/p10/p90, keeping the runs'."""
    out = {}
    for run in runs:
        for m in run["models"]:
            entry = out.setdefault(m["name"], {"n": m["n"], "figures": {}})
            for key, fig in m["figures"].items():
                e = entry["figures"].setdefault(key, {"what": fig["what"], "runs": []})
                e["runs"].append(fig)
    for entry in out.values():
        for e in entry["figures"].values():
            runs_ = e.pop("runs")
            e["median_ns"] = round(statistics.median(r["median_ns"] for r in runs_), 2)
            e["p10_ns"] = round(statistics.median(r["p10_ns"] for r in runs_), 2)
            e["p90_ns"] = round(statistics.median(r["p90_ns"] for r in runs_), 2)
            e["run_medians_ns"] = [r["median_ns"] for r in runs_]
            e["batches"] = runs_[0]["batches"]
    return out


def side(runs, counts, keys):
    first = runs[0]
    res = {k: first[k] for k in keys if k in first}
    res["runs"] = len(runs)
    res["models"] = figures_of_runs(runs)
    for name, entry in res["models"].items():
        for key, fig in entry["figures"].items():
            fig["instructions"] = counts.get(name, {}).get(key)
    return res


def md_figures(title, data):
    lines = [f"### {title}", "",
             "| model | n | figure | median ns | p10 ns | p90 ns | instructions |",
             "| --- | ---: | --- | ---: | ---: | ---: | ---: |"]
    for name, entry in data["models"].items():
        for key, fig in entry["figures"].items():
            ins = fig.get("instructions")
            lines.append(f"| {name} | {entry['n']} | {key} | {fig['median_ns']:.1f} | "
                         f"{fig['p10_ns']:.1f} | {fig['p90_ns']:.1f} | "
                         f"{'-' if ins is None else f'{ins:.0f}'} |")
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--core", required=True)
    ap.add_argument("--callgrind", required=True)
    ap.add_argument("--count", type=int, required=True)
    ap.add_argument("--rounds")
    ap.add_argument("--curve-count", type=int)
    ap.add_argument("--png")
    ap.add_argument("--out", required=True)
    args = ap.parse_args(argv)

    meta = ("program", "library", "eigen", "compiler", "cflags", "cpu", "clock", "states",
            "seed", "batches", "batch_ms", "check_tolerance")
    sbms_counts = callgrind_counts(args.callgrind, "sbms", args.count)
    result = {
        "method": {
            "time": "ns per evaluation: median (p10, p90) over timed batches of "
                    "clock_gettime(CLOCK_MONOTONIC), cycling through pseudo-random states",
            "aggregate": "stand-alone run" if not args.rounds else
                         "median over alternated rounds of each run's median",
            "instructions": f"valgrind --tool=callgrind, {args.count} evaluations per "
                            "figure, harness loop subtracted",
            "ratio": "Pinocchio / sbms (> 1: sbms is faster)",
        },
    }
    tables = []
    if not args.rounds:
        result["sbms"] = side([load(args.core)], sbms_counts, meta)
        tables.append(md_figures("sbms core per evaluation", result["sbms"]))
    else:
        sbms_runs = [load(p) for p in sorted(glob.glob(os.path.join(args.rounds, "sbms-*.json")))]
        pin_runs = [load(p) for p in sorted(glob.glob(os.path.join(args.rounds, "pinocchio-*.json")))]
        if not sbms_runs or len(sbms_runs) != len(pin_runs):
            sys.exit(f"bench_report: {args.rounds}: need as many sbms-*.json as pinocchio-*.json")
        pin_counts = callgrind_counts(args.callgrind, "pinocchio", args.count)
        result["method"]["rounds"] = len(sbms_runs)
        result["sbms"] = side(sbms_runs, sbms_counts, meta)
        result["pinocchio"] = side(pin_runs, pin_counts, meta)
        for m in pin_runs[0]["models"]:
            entry = result["pinocchio"]["models"][m["name"]]
            entry["joints"] = m["joints"]
            entry["check"] = m["check"]

        comparison = {}
        rows = ["### sbms vs Pinocchio: H*_q + c* at zero total momentum, per evaluation", "",
                "| model | n | sbms ns | Pinocchio ns | ratio | ratio per round | "
                "sbms instr | Pinocchio instr | instr ratio | sbms ctrl_step ns | ctrl_step instr |",
                "| --- | ---: | ---: | ---: | ---: | --- | ---: | ---: | ---: | ---: | ---: |"]
        for name, s_entry in result["sbms"]["models"].items():
            p_entry = result["pinocchio"]["models"].get(name)
            if p_entry is None:
                continue
            s_fig, p_fig = s_entry["figures"][EVAL], p_entry["figures"][EVAL]
            per_round = [round(p / s, 3) for s, p in
                         zip(s_fig["run_medians_ns"], p_fig["run_medians_ns"])]
            si, pi = s_fig["instructions"], p_fig["instructions"]
            c = {
                "n": s_entry["n"],
                "sbms_ns": s_fig["median_ns"],
                "pinocchio_ns": p_fig["median_ns"],
                "ratio": round(p_fig["median_ns"] / s_fig["median_ns"], 3),
                "ratio_per_round": per_round,
                "sbms_instructions": si,
                "pinocchio_instructions": pi,
                "instruction_ratio": round(pi / si, 3) if si and pi else None,
                "sbms_ctrl_ns": s_entry["figures"].get("ctrl", {}).get("median_ns"),
                "sbms_ctrl_instructions": s_entry["figures"].get("ctrl", {}).get("instructions"),
            }
            comparison[name] = c
            def num(x, fmt):
                return "-" if x is None else format(x, fmt)
            rows.append(
                f"| {name} | {c['n']} | {c['sbms_ns']:.1f} | {c['pinocchio_ns']:.1f} | "
                f"{c['ratio']:.2f} | {min(per_round):.2f}..{max(per_round):.2f} | "
                f"{num(si, '.0f')} | {num(pi, '.0f')} | {num(c['instruction_ratio'], '.2f')} | "
                f"{num(c['sbms_ctrl_ns'], '.1f')} | {num(c['sbms_ctrl_instructions'], '.0f')} |")
        result["comparison"] = comparison
        tables.append(md_figures(f"sbms core (medians of {len(sbms_runs)} rounds)", result["sbms"]))
        tables.append(md_figures(f"{result['pinocchio'].get('library', 'pinocchio')} "
                                 f"(medians of {len(pin_runs)} rounds)", result["pinocchio"]))
        tables.append("\n".join(rows))

    if args.curve_count:
        cv = curve(args.callgrind, args.curve_count)
        if cv is not None:
            result["curve"] = cv
            tables.append(md_curve(cv))
            if args.png:
                plot_curve(cv, args.png)
                cv["png"] = args.png
                tables.append(f"written: {args.png}")

    with open(args.out, "w", encoding="utf-8") as f:
        json.dump(result, f, indent=2)
        f.write("\n")
    print("\n\n".join(tables))
    print(f"\nwritten: {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
