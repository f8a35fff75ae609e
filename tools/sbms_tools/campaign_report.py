"""The report of a campaign: campaign.md, campaign.html and PNGs beside results.parquet.

  percentiles   p50, p95, p99 and max of every outcome over the runs that finished (ok)
  requirements  each requirement of the spec: the share of runs within its limit against
                the rate asked (a run that failed counts as outside)
  histograms    hist_<outcome>.png for the outcomes of the requirements and worst_by
  scatter       scatter_<outcome>.png: that outcome against each dispersed parameter
                (the 6 with the largest rank correlation), one panel each
  worst runs    the 5 runs with the largest worst_by, each with the one command that runs
                it again alone with its full log and plots (campaign --rerun K)
"""

import html
import math
import shlex
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .campaign_spec import OUTCOMES, columns  # noqa: E402

PCTS = (50, 95, 99)


def percentiles(rows, outcomes=OUTCOMES):
    """{outcome: (p50, p95, p99, max, count)} over the ok runs (NaN dropped)."""
    out = {}
    for o in outcomes:
        v = np.array([r[o] for r in rows if r["status"] == "ok" and r[o] is not None], float)
        v = v[np.isfinite(v)]
        if v.size == 0:
            out[o] = (math.nan,) * 4 + (0,)
        else:
            out[o] = tuple(float(np.percentile(v, p)) for p in PCTS) + (float(v.max()), int(v.size))
    return out


def pass_rates(rows, reqs):
    """[(requirement, share within, passed)]."""
    res = []
    for r in reqs:
        o = r["outcome"]
        within = 0
        for row in rows:
            v = row[o]
            if row["status"] != "ok" or v is None or not math.isfinite(v):
                continue
            if ("max" in r and v <= r["max"]) or ("min" in r and v >= r["min"]):
                within += 1
        share = within / len(rows) if rows else 0.0
        res.append((r, share, share >= r.get("rate", 1.0)))
    return res


def _rank(x):
    order = np.argsort(x, kind="mergesort")
    rk = np.empty(len(x))
    rk[order] = np.arange(len(x))
    return rk


def spearman(x, y):
    x, y = np.asarray(x, float), np.asarray(y, float)
    m = np.isfinite(x) & np.isfinite(y)
    if m.sum() < 3 or np.ptp(x[m]) == 0 or np.ptp(y[m]) == 0:
        return 0.0
    return float(np.corrcoef(_rank(x[m]), _rank(y[m]))[0, 1])


def _fmt(v):
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "—"
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def _hist(path, name, v, reqs):
    fig, ax = plt.subplots(figsize=(6, 3.6))
    v = v[np.isfinite(v)]
    if v.size and v.min() > 0 and v.max() / v.min() > 100:
        bins = np.logspace(np.log10(v.min()), np.log10(v.max()), 40)
        ax.set_xscale("log")
    else:
        bins = 40
    ax.hist(v, bins=bins, color="#4477aa")
    for r in reqs:
        if r["outcome"] == name:
            ax.axvline(r.get("max", r.get("min")), color="#cc3311", ls="--", label="requirement")
            ax.legend()
    for p, ls in ((50, ":"), (99, "-.")):
        if v.size:
            ax.axvline(np.percentile(v, p), color="k", ls=ls, lw=0.8)
    ax.set_xlabel(name)
    ax.set_ylabel("runs")
    ax.set_title(f"{name} over {v.size} runs (dotted p50, dash-dot p99)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _scatter(path, name, rows, pcols):
    y = np.array([r[name] for r in rows], float)
    ranked = sorted(pcols, key=lambda c: -abs(spearman([r[c] for r in rows], y)))[:6]
    if not ranked:
        return []
    cols = 3 if len(ranked) > 2 else len(ranked)
    nr = math.ceil(len(ranked) / cols)
    fig, axs = plt.subplots(nr, cols, figsize=(4 * cols, 3.2 * nr), squeeze=False)
    for ax in axs.flat[len(ranked):]:
        ax.axis("off")
    for ax, c in zip(axs.flat, ranked):
        x = np.array([r[c] for r in rows], float)
        ax.scatter(x, y, s=6, alpha=0.6, color="#228833")
        ax.set_xlabel(c, fontsize=8)
        ax.set_ylabel(name, fontsize=8)
        ax.set_title(f"rank corr {spearman(x, y):+.2f}", fontsize=8)
        ax.tick_params(labelsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return ranked


def write_report(out, camp, rows, stats, spec_path):
    """Writes campaign.md, campaign.html and the PNGs into out; returns the worst runs."""
    out = Path(out)
    rows = sorted(rows, key=lambda r: r["run"])
    pcols = [c for c in columns(camp) if c != "controller.real"]
    pct = percentiles(rows)
    rates = pass_rates(rows, camp["requirements"])
    wb = camp["worst_by"]
    ok = [r for r in rows if r["status"] == "ok"]
    failed = [r for r in rows if r["status"] != "ok"]
    key = lambda r: (r["status"] == "ok", -(r[wb] if r[wb] is not None and math.isfinite(r[wb]) else math.inf))  # noqa: E731
    worst = [r["run"] for r in sorted(rows, key=key)[:5]]
    plot_outcomes = []
    for o in [q["outcome"] for q in camp["requirements"]] + [wb, "base_att_max_rad", "tau_peak_Nm"]:
        if o not in plot_outcomes:
            plot_outcomes.append(o)
    figs = []
    for o in plot_outcomes:
        v = np.array([r[o] for r in ok], float)
        _hist(out / f"hist_{o}.png", o, v, camp["requirements"])
        figs.append((f"hist_{o}.png", f"histogram of {o}"))
        if pcols and ok:
            if _scatter(out / f"scatter_{o}.png", o, ok, pcols):
                figs.append((f"scatter_{o}.png", f"{o} against the dispersed parameters"))
    spec_abs = Path(spec_path).resolve()
    cmd = lambda i: " ".join(["python", "-m", "sbms_tools.campaign", shlex.quote(str(spec_abs)),  # noqa: E731
                              "--out", shlex.quote(str(out.resolve())), "--runs", str(camp["runs"]), "--rerun", str(i)])
    # markdown
    md = [f"# Campaign {camp['name']}", ""]
    if camp["description"]:
        md += [camp["description"], ""]
    md += [f"{len(rows)} runs ({len(ok)} ok, {len(failed)} failed), master seed {camp['seed']}, "
           f"scenario `{camp['scenario'].get('name', '?')}`; results in `results.parquet`.", ""]
    if stats.get("runs_per_s"):
        md += [f"Engine: {stats.get('workers')} Dask workers, batches of {stats.get('batch_size')} runs, "
               f"{stats['runs_per_s']:.1f} runs/s, scheduling overhead about "
               f"{1e3 * stats.get('overhead_per_task_s', 0):.1f} ms per task (the invocation that ran them).", ""]
    if stats.get("skipped"):
        md += [f"Resumed: {stats['skipped']} runs were already in the results, {stats.get('executed', 0)} run "
               "by the last invocation.", ""]
    md += ["## Outcomes", "", "| outcome | p50 | p95 | p99 | max |", "| --- | ---: | ---: | ---: | ---: |"]
    for o in OUTCOMES:
        p = pct[o]
        md.append(f"| {o} | {_fmt(p[0])} | {_fmt(p[1])} | {_fmt(p[2])} | {_fmt(p[3])} |")
    modes = {}
    faults = {}
    for r in ok:
        modes[r["modes_seen"]] = modes.get(r["modes_seen"], 0) + 1
        faults[r["faults_seen"] or "none"] = faults.get(r["faults_seen"] or "none", 0) + 1
    md += ["", "Modes seen: " + ", ".join(f"{k or 'none'} ({v} runs)" for k, v in sorted(modes.items())),
           "", "Faults seen: " + ", ".join(f"{k} ({v} runs)" for k, v in sorted(faults.items())), ""]
    md += ["## Requirements", ""]
    if rates:
        md += ["| requirement | outcome | limit | asked | within | verdict |", "| --- | --- | --- | ---: | ---: | --- |"]
        for r, share, passed in rates:
            lim = f"<= {r['max']:g}" if "max" in r else f">= {r['min']:g}"
            md.append(f"| {r.get('name', r['outcome'])} | {r['outcome']} | {lim} | {100 * r.get('rate', 1.0):.1f} % "
                      f"| {100 * share:.2f} % | {'PASS' if passed else 'FAIL'} |")
    else:
        md.append("The spec states none.")
    md += ["", f"## The 5 worst runs (by {wb})", "", "| run | seed | status | " + wb + " | re-run alone with its full log and plots |",
           "| ---: | ---: | --- | ---: | --- |"]
    byrun = {r["run"]: r for r in rows}
    for i in worst:
        r = byrun[i]
        md.append(f"| {i} | {r['seed']} | {r['status']} | {_fmt(r[wb])} | `{cmd(i)}` |")
    md += ["", "(from `tools/`, or with `sbms-campaign` in place of `python -m sbms_tools.campaign`)", "",
           "## Figures", ""]
    for f, cap in figs:
        md += [f"![{cap}]({f})", ""]
    if failed:
        md += ["## Failed runs", ""] + [f"- run {r['run']}: {r['status']}" for r in failed[:20]] + [""]
    (out / "campaign.md").write_text("\n".join(md) + "\n")
    # html
    h = ["<!doctype html><html><head><meta charset='utf-8'><title>campaign " + html.escape(camp["name"]) + "</title>",
         "<style>body{font-family:sans-serif;max-width:1100px;margin:2em auto}table{border-collapse:collapse}"
         "td,th{border:1px solid #ccc;padding:2px 8px;text-align:right}td:first-child{text-align:left}"
         "code{font-size:85%}.fail{color:#c31}.pass{color:#283}</style></head><body>",
         f"<h1>Campaign {html.escape(camp['name'])}</h1>",
         f"<p>{len(rows)} runs ({len(ok)} ok, {len(failed)} failed), master seed {camp['seed']}.</p>",
         "<h2>Outcomes</h2><table><tr><th>outcome</th><th>p50</th><th>p95</th><th>p99</th><th>max</th></tr>"]
    for o in OUTCOMES:
        p = pct[o]
        h.append(f"<tr><td>{o}</td>" + "".join(f"<td>{_fmt(x)}</td>" for x in p[:4]) + "</tr>")
    h.append("</table><h2>Requirements</h2>")
    if rates:
        h.append("<table><tr><th>requirement</th><th>limit</th><th>asked</th><th>within</th><th>verdict</th></tr>")
        for r, share, passed in rates:
            lim = f"&le; {r['max']:g}" if "max" in r else f"&ge; {r['min']:g}"
            cls = "pass" if passed else "fail"
            h.append(f"<tr><td>{html.escape(r.get('name', r['outcome']))} ({r['outcome']})</td><td>{lim}</td>"
                     f"<td>{100 * r.get('rate', 1.0):.1f} %</td><td>{100 * share:.2f} %</td>"
                     f"<td class='{cls}'>{'PASS' if passed else 'FAIL'}</td></tr>")
        h.append("</table>")
    h.append(f"<h2>The 5 worst runs (by {wb})</h2><table><tr><th>run</th><th>status</th><th>{wb}</th><th>command</th></tr>")
    for i in worst:
        r = byrun[i]
        h.append(f"<tr><td>{i}</td><td>{html.escape(r['status'])}</td><td>{_fmt(r[wb])}</td>"
                 f"<td style='text-align:left'><code>{html.escape(cmd(i))}</code></td></tr>")
    h.append("</table><h2>Figures</h2>")
    for f, cap in figs:
        h.append(f"<figure><img src='{f}' alt='{html.escape(cap)}'><figcaption>{html.escape(cap)}</figcaption></figure>")
    h.append("</body></html>")
    (out / "campaign.html").write_text("\n".join(h) + "\n")
    return worst
