"""Validation report: the paper's analyses with the C core, free-floating against fixed
base, the core against the reference model, the SIL run, and the model.

  python3 -m sbms_tools.report --eval build/host/bin/sbms-eval --out build/report \\
      [--samples 2000] [--grid 73] [--path-points 1001] [--seed 1] \\
      [--sil-run DIR | --no-sil] [--models models/*.json] [--no-html] [--docs DIR]

Writes OUT/report.md (and OUT/report.html rendered from it), the figures as PNG files
beside it, and OUT/results.json with the numbers the report prints. Every analysis of the
paper is evaluated by the firmware core through `sbms-eval`
(docs/design.md#5-sbms-eval-the-core-as-a-command), each
batch of points in one process; the reference model (sbms_tools.reference) supplies only
what the core does not output (H_q, ellipsoid axes, kinematics for drawings) and the values
the core is compared with.

SIL: --sil-run DIR includes that run (runs/<name>/ of `make sil`: summary.json and PNGs);
without it the newest runs/*/ holding a summary.json is used, if there is one; --no-sil
leaves the section out (it then says so). Exit status 0 on success, 2 when sbms-eval cannot
be run or a model cannot be loaded.
"""

import os

# small matrices: BLAS threads only cost time (set before numpy is imported)
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import glob  # noqa: E402
import json  # noqa: E402
import shutil  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from . import DEFAULT_EVAL, MODELS_DIR, REPO_ROOT, reference  # noqa: E402
from . import report_core as core  # noqa: E402
from . import report_plots as plots  # noqa: E402
from . import report_sil  # noqa: E402
from .model import ModelError, load  # noqa: E402

FIGURES = {
    "fig2": "fig2_H11_vs_q2.png",
    "fig3": "fig3_H21_surface.png",
    "fig4": "fig4_H31_surface.png",
    "fig5": "fig5_ellipsoid.png",
    "ellipsoids": "ellipsoids_free_vs_fixed.png",
    "diag": "hstar_over_hq_diag.png",
    "base": "base_rotation.png",
    "hist": "core_vs_reference_hist.png",
    "arm": "arm_q0_goal.png",
}
"""Every figure the report always writes (SIL figures come on top, when there is a run)."""

DOCS_FIGURES = ("fig2", "fig3", "fig4", "fig5", "hist")
"""The figures --docs copies for the repository page (plus the SIL run's Fig. 9, if any)."""


def copy_docs(out, fig, docs):
    """Copy the key figures into the docs directory; returns the names copied."""
    docs = Path(docs)
    docs.mkdir(parents=True, exist_ok=True)
    names = [fig[k] for k in DOCS_FIGURES]
    # the SIL run's desired-vs-actual joint angles (the paper's Fig. 9)
    names += [v for k, v in fig.items()
              if k.startswith("sil_") and ("fig9" in k.lower() or k == "sil_joints")][:1]
    for name in names:
        shutil.copyfile(Path(out) / name, docs / name)
    return names


# ---- number formatting: a non-finite value prints as 'nan' so that a test catches it ----

def num(x, digits=4):
    """A float with `digits` significant digits (plain notation for moderate magnitudes)."""
    x = float(x)
    if not np.isfinite(x):
        return "nan"
    if x == 0.0:
        return "0"
    if 1e-3 <= abs(x) < 1e5:
        return f"{x:.{digits}g}"
    return f"{x:.{max(digits - 1, 1)}e}"


def fixed(x, decimals=4):
    """A float with a fixed number of decimals."""
    x = float(x)
    return "nan" if not np.isfinite(x) else f"{x:.{decimals}f}"


def sci(x, digits=2):
    """A float in scientific notation."""
    x = float(x)
    return "nan" if not np.isfinite(x) else f"{x:.{digits}e}"


def vec(xs, fmt=num, **kw):
    """A vector as [a, b, c]."""
    return "[" + ", ".join(fmt(x, **kw) for x in np.ravel(xs)) + "]"


def table(header, rows):
    """A markdown table."""
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(out)


def jsonable(x):
    """numpy values to plain JSON types (NaN stays NaN: json writes it as NaN)."""
    if isinstance(x, dict):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return jsonable(x.tolist())
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    return x


# ---- sections ------------------------------------------------------------------------------

def section_paper(pa, fig):
    """Section 1: the paper's Figs. 2-5 and c*, with the core."""
    f2, f34, f5, cs = pa["fig2"], pa["fig34"], pa["fig5"], pa["cstar"]
    grid = f34["H21"].shape[0]
    i_max = int(np.argmax(f2["H11"]))
    i_min = int(np.argmin(f2["H11"]))
    H21, H31 = f34["H21"], f34["H31"]
    paper_r = f5["paper"]
    sym = f34["H31_sym_max"]
    sym_text = ("(H*_q)31 vanishes on the lines q2 = 0 and q2 = ±180 deg (largest |value| "
                f"there {sci(sym)} kg m²), where the arm lies in a plane of mirror symmetry "
                "through the joint-1 axis." if np.isfinite(sym) else "")
    rows5 = [
        ["paper (printed in the text)", vec(paper_r), num(paper_r[2] / paper_r[0], 3)],
        ["core, J* (H*_q)^-1 (free-floating, `radii`)", vec(f5["radii"]),
         num(f5["radii"][2] / f5["radii"][0], 3)],
        ["reference, J* (H*_q)^-1", vec(f5["radii_ref"]),
         num(f5["radii_ref"][2] / f5["radii_ref"][0], 3)],
        ["core, J (H*_q)^-1 (the paper's literal eq. 7, `radii_fixed`)",
         vec(f5["radii_fixed"]), num(f5["radii_fixed"][2] / f5["radii_fixed"][0], 3)],
        ["reference, J (H_q)^-1 (base fixed)", vec(f5["radii_fixed_base_ref"]),
         num(f5["radii_fixed_base_ref"][2] / f5["radii_fixed_base_ref"][0], 3)],
    ]
    n = len(cs["core"])
    rows_c = [["core (`cstar`)"] + [fixed(v, 6) for v in cs["core"]],
              ["reference, Newton-Euler/Kane"] + [fixed(v, 6) for v in cs["ref"]],
              ["reference, Christoffel symbols of H*_q"] + [fixed(v, 6) for v in cs["christoffel"]],
              ["reference, base fixed (C(q, q̇) q̇ of H_q)"]
              + [fixed(v, 6) for v in cs["fixed_base"]]]
    return f"""## 1. The paper's analyses, evaluated with the C core

All values in this section come from the firmware core through `sbms-eval` on
`models/table1.json`: {pa['lines']} input lines in one process run. Each H*_q entry plotted
was also computed with the reference model; the largest relative difference is given under
each figure. The paper prints no axis values for Figs. 2-4, so only their shape can be
compared; its numbers appear only for Fig. 5 and c*. The paper omits the joint axes (its
Fig. 6 is not in the text); the axes used here are those of section 5, so none of the
numbers below can be expected to equal the paper's.

### Fig. 2: inertia seen by joint 1 against q2

![Fig. 2]({fig['fig2']})

(H*_q)11 over q2 in [-180, 180] deg ({len(f2['q2'])} points, the other joints at 0) ranges
from {num(f2['H11'][i_min])} kg m² (q2 = {fixed(np.degrees(f2['q2'][i_min]), 1)} deg) to
{num(f2['H11'][i_max])} kg m² (q2 = {fixed(np.degrees(f2['q2'][i_max]), 1)} deg); at q2 = 0 it is
{num(pa['Hstar_q0'][0, 0])} kg m². Core against reference: largest relative difference
{sci(f2['rel_err_vs_ref'])}. The paper's Fig. 2 has no printed numbers to compare with.

### Figs. 3-4: coupling inertias (H*_q)21 and (H*_q)31 over (q2, q3)

![Fig. 3]({fig['fig3']})

![Fig. 4]({fig['fig4']})

Grid {grid} x {grid} over [-180, 180]² deg ({fixed(f34['step_deg'], 2)} deg steps), the other
joints at 0.

{table(["quantity", "min (kg m²)", "max (kg m²)", "core vs reference (max rel. diff.)"], [
        ["(H*_q)21", num(H21.min()), num(H21.max()), sci(f34['rel_err_vs_ref_21'])],
        ["(H*_q)31", num(H31.min()), num(H31.max()), sci(f34['rel_err_vs_ref_31'])]])}

Both couplings vary over the whole grid, as the paper's surfaces do; with a classic elbow
(joints 2 and 3 parallel) they would be identically zero (models/README.md), which is why
joint 3 is about x here. {sym_text} The paper's figures carry no numbers, so the
comparison is qualitative only.

### Fig. 5: translational acceleration ellipsoid at q = [0 π/2 0 0 π/2 0]

![Fig. 5]({fig['fig5']})

Radii (m/s², ascending) for unit joint torques (eqs. 5-7):

{table(["source", "radii (m/s²)", "largest / smallest"], rows5)}

The core's radii equal the reference's to {sci(f5['rel_err_radii'])} (largest relative
difference). `sbms-eval` outputs the radii only, so the drawing uses the core's radii along
the principal axes of the reference model (its left singular vectors of J* (H*_q)^-1).
No variant of ours reproduces the paper's radii: the paper's ellipsoid is much more
elongated (ratio {num(paper_r[2] / paper_r[0], 3)}) than ours
({num(f5['radii'][2] / f5['radii'][0], 3)} with J*, {num(f5['radii_fixed'][2] / f5['radii_fixed'][0], 3)} with the literal eq. 7). With the
joint axes unknown this cannot be settled; the paper also does not say whether its J in
eq. (7) is the fixed-base Jacobian (as written) or the generalized Jacobian J*.

### The velocity term c* at q = 0, q̇ = 0.5·1

{table(["source"] + [f"joint {i + 1}" for i in range(n)], rows_c)}

(N m, zero total momentum.) Core against reference: largest relative difference
{sci(cs['rel_err'])}. The paper prints "C coriolis = {vec(cs['paper'], fmt=lambda v: f'{v:g}')}":
four numbers for a six-joint arm, after a q and q̇ with five entries each, so the line is
garbled in the source and cannot be matched to joints. Its values are all multiples of
0.125 and positive, whereas our c* has both signs, with or without the base fixed; no
comparison beyond this is possible.
"""


def section_free_vs_fixed(pa, hv, es, br, fig, sil=None):
    """Section 2: free-floating against fixed base."""
    f5 = pa["fig5"]
    n = len(hv["ratio_q0"])
    rows = [["q = 0"] + [fixed(v, 4) for v in hv["ratio_q0"]],
            [f"min over {hv['samples']} random q"] + [fixed(v, 4) for v in hv["ratio_min"]],
            ["median"] + [fixed(v, 4) for v in hv["ratio_median"]],
            ["max"] + [fixed(v, 4) for v in hv["ratio_max"]]]
    ax = br["final_axis"]
    sil_rad = (report_sil.get(sil["summary"], "base.attitude_change_final_rad")
               if sil and sil.get("available") else None)
    if isinstance(sil_rad, (int, float)) and not isinstance(sil_rad, bool):
        sil_deg = float(np.degrees(sil_rad))
        sil_txt = (f" The SIL run of section 4, whose plant integrates the full floating-base "
                   f"dynamics under the closed-loop controller, ends at {fixed(sil_deg, 6)} deg: "
                   f"{sci(abs(sil_deg - br['final_angle_deg']))} deg from this prediction.")
    else:
        sil_txt = ""
    lo, hi = int(np.argmin(hv["ratio_median"])), int(np.argmax(hv["ratio_median"]))
    if np.max(hv["ratio_max"]) <= 1.0:
        below = ("Every ratio is at most 1: a joint of the floating arm sees less inertia, "
                 "because the base gives way.")
    else:
        below = (f"The largest ratio is {fixed(np.max(hv['ratio_max']), 4)}, above 1, "
                 "which the Schur complement of eq. 4 does not allow: look into it.")
    return f"""## 2. Free-floating against fixed base

### Joint-space inertia: H*_q against H_q

H*_q (eq. 4) is the joint-space inertia of the free-floating system; H_q (eq. 2) that of
the same arm with the base welded. H*_q is the core's, H_q the reference model's (the core
does not output it). Diagonal ratios (H*_q)ii / (H_q)ii (random q ~ U[-π, π]^6, the samples
of section 3):

{table(["(H*_q)ii / (H_q)ii", *[f"joint {i + 1}" for i in range(n)]], rows)}

![H*_q over H_q]({fig['diag']})

{below} H_q - H*_q is positive semidefinite (the Schur complement of eq. 4 subtracts a
positive semidefinite term): its smallest eigenvalue over the samples is
{sci(hv['gap_min_eig'])} kg m² ({sci(hv['gap_min_eig_rel'])} of the largest H_q entry). Most
affected is joint {lo + 1} (median ratio {fixed(hv['ratio_median'][lo], 3)}), least joint {hi + 1}
(median ratio {fixed(hv['ratio_median'][hi], 3)}).

### Acceleration ellipsoids: J* vs the literal eq. (7) vs fixed base

![Ellipsoids]({fig['ellipsoids']})

Left: free-floating (J*) and fixed base at their own scale; right: with the literal eq. (7)
added. Axes from the reference model (its left singular vectors), radii as in the table.

At q = [0 π/2 0 0 π/2 0] (m/s², ascending):

{table(["ellipsoid", "radii (m/s²)", "volume ∝ product"], [
        ["J* (H*_q)^-1, free-floating (core `radii`)", vec(f5['radii']),
         num(np.prod(f5['radii']))],
        ["J (H*_q)^-1, the paper's literal eq. 7 (core `radii_fixed`)", vec(f5['radii_fixed']),
         num(np.prod(f5['radii_fixed']))],
        ["J (H_q)^-1, base fixed (reference)", vec(f5['radii_fixed_base_ref']),
         num(np.prod(f5['radii_fixed_base_ref']))]])}

Over {es['samples']} random configurations the median ratio of ellipsoid volumes
(free-floating / fixed base) is {num(es['vol_ratio_free_median'], 3)} with J* and
{num(es['vol_ratio_literal_median'], 3)} with the literal eq. 7; of the largest radius,
{num(es['max_ratio_free_median'], 3)} and {num(es['max_ratio_literal_median'], 3)}. The literal
form pairs the fixed-base Jacobian with the free-floating inertia: (H*_q)^-1 τ is the joint
acceleration of the floating arm, but J q̈ is then the end-effector acceleration relative to
the base. The inertial acceleration J* q̈ adds the base's own acceleration, which the
momentum balance (eq. 3) sets against the arm's, so the literal form overstates what the
end effector can do in inertial space. J* accounts for both effects (less inertia, base
recoil); in {fixed(100 * es['free_larger_frac'], 1)} % of the samples its ellipsoid is larger
than the fixed-base one.

### How far the base turns during the paper's joint motion

The joints follow the quintic of the core's trajectory module from q0 = 0 to
q_d = {vec(br['q_goal'], fmt=lambda v: f'{v:g}')} rad in {num(br['duration_s'])} s (the paper's
Fig. 8). At {br['points']} instants the core gives the base twist that keeps the total
momentum zero (one `sbms-eval` run); the base attitude is integrated as a quaternion
(exact rotation of the mean angular rate over each step) and the base CoM position by the
trapezoid rule.

![Base rotation]({fig['base']})

{table(["quantity", "value"], [
        ["final base rotation angle", f"**{fixed(br['final_angle_deg'], 3)} deg**"],
        ["rotation axis (base frame at t = 0)", vec(ax, fmt=fixed, decimals=3)],
        ["largest rotation angle along the way", f"{fixed(br['max_angle_deg'], 3)} deg"],
        ["peak base angular rate", f"{num(br['peak_rate_deg_s'])} deg/s"],
        ["base CoM displacement (inertial)",
         f"{vec(1e3 * br['final_pos'], fmt=fixed, decimals=2)} mm, "
         f"‖Δr‖ = {fixed(1e3 * br['final_pos_norm'], 2)} mm"],
        ["integration error (vs half the samples)", f"{sci(br['integration_err_deg'])} deg"],
        ["core vs reference base twist (mid path)", sci(br['twist_rel_err_mid'])]])}

A fixed-base arm would leave the base where it is; here the free base turns by
{fixed(br['final_angle_deg'], 1)} deg for a joint motion of at most 0.6 rad, and does not turn
back when the joints stop (angular momentum is zero, but the attitude is not a function of q:
the constraint is non-holonomic). The paper's controller (eq. 8) tracks joint angles only, so
this base rotation is what its Fig. 9 scenario leaves behind.{sil_txt}
"""


def section_core_vs_ref(results, samples, seed, fig):
    """Section 3: the core against the reference model."""
    keys = core.COMPARED
    rows = []
    for res in results:
        for k in keys:
            e = res["errors"][k]
            rows.append([res["model"], str(res["n"]), f"`{k}`", sci(np.max(e)),
                         sci(np.median(e)), sci(np.percentile(e, 99))])
    others = [k for k in reference.EVAL_KEYS if k not in keys]
    other_txt = ", ".join(f"`{k}` {sci(max(float(np.max(r['errors'][k])) for r in results))}"
                          for k in others)
    eps = np.finfo(float).eps
    worst_rows = []
    overall = None
    for k in keys:
        val, res = max(((float(np.max(r["errors"][k])), r) for r in results),
                       key=lambda t: t[0])
        i = int(np.argmax(res["errors"][k]))
        cond = float(np.linalg.cond(res["core"]["Hstar"][i]))
        ref = core.reference_fast(load(res["path"]), res["q"][i], res["qd"][i])
        size = float(np.max(np.abs(ref[k])))
        absdiff = float(np.max(np.abs(res["core"][k][i] - ref[k])))
        worst_rows.append([f"`{k}`", res["model"], f"**{sci(val)}**", sci(absdiff),
                           sci(size), str(i), vec(res["q"][i], fmt=fixed, decimals=4),
                           vec(res["qd"][i], fmt=fixed, decimals=4), sci(cond)])
        if overall is None or val > overall[0]:
            overall = (val, k, res["model"], res["q"][i], cond)
    total = sum(r["samples"] for r in results)
    radii_note = (" The ellipsoid radii carry the largest errors: both programs solve with"
                  " H*_q before the SVD (eq. 7), and `radii_fixed` shows errors of the same"
                  " size." if overall[1] == "radii" else "")
    agree = (" (the error is below cond · eps: the two agree to rounding)"
             if overall[0] <= overall[4] * eps
             else " (above cond · eps: more than rounding explains; see the worst-case rows)")
    return f"""## 3. The C core against the reference model

For every model in `models/*.json`, {samples} random samples (seed {seed}; q ~ U[-π, π]^n,
q̇ ~ U[-1, 1]^n, zero total momentum; {total} in all) went through one `sbms-eval` process
per model and through the reference model (`tools/sbms_tools/reference.py`, written
literally from the paper's equations, with none of the core's recursions). The error of one
quantity in one sample is norm-wise relative, ‖C − R‖∞ / ‖R‖∞ (largest absolute entry), as
in `sbms_tools.compare`; for c* the denominator is at least ‖H*_q‖∞ ‖q̇‖∞² · 10⁻³, since c*
is quadratic in the velocities and may vanish while its rounding does not.

![Error histograms]({fig['hist']})

(Errors of 10⁻¹⁸ or less, exact agreement included, are drawn in the leftmost bin.)

{table(["model", "n", "quantity", "max", "median", "99th percentile"], rows)}

The other outputs of `sbms-eval`, largest error over all models and samples: {other_txt}.

Worst case of each quantity:

{table(["quantity", "model", "rel. error", "abs. error", "‖R‖∞", "sample", "q (rad)",
        "q̇ (rad/s)", "cond(H*_q)"], worst_rows)}

(abs. error: largest absolute entry of C − R, in the quantity's SI unit; ‖R‖∞: largest
absolute entry of the reference value. A small c* is a sum of much larger terms, so its
relative error is bounded by its floor rather than by cond(H*_q).)

The worst of all is `{overall[1]}` of {overall[2]}, {sci(overall[0])}, at
q = {vec(overall[3], fmt=fixed, decimals=4)} rad: {num(overall[0] / eps, 3)} machine
epsilons, where H*_q has the condition number {sci(overall[4])}{agree}.{radii_note}
"""


def section_model(model, readme, geo_q0, geo_goal, fig):
    """Section 5: the model (Table 1, axes, drawings)."""
    rows = []
    for i in range(model.n + 1):
        I = model.inertia[i]
        a = "-" if i == 0 else vec(model.a[i], fmt=lambda v: f"{v:g}")
        axis = "-" if i == 0 else vec(model.axis[i], fmt=lambda v: f"{v:g}")
        rows.append([str(i), num(model.mass[i]), a, vec(model.b[i], fmt=lambda v: f"{v:g}"),
                     num(I[0, 0]), num(I[1, 1]), num(I[2, 2]), axis])
    axes_text = readme.get("axes_table") or "(models/README.md has no axes table)"
    why = readme.get("why", "")
    return f"""## 5. The model: Table 1 and the chosen joint axes

`models/{Path(model.source.get('_path', 'table1.json')).name}` (total mass
{num(model.total_mass)} kg). Masses and inertias are the paper's Table 1; the vectors a_i
(joint i → CoM i) and b_i (CoM i → joint i+1, for link 6 the end-effector point; b_0: base
CoM → joint 1) have the table's lengths, 0.5 m, along each link's slender axis (its small
principal moment). Body frames at the CoM, parallel to the base frame at q = 0.

{table(["body", "mass (kg)", "a_i (m)", "b_i (m)", "Ixx", "Iyy", "Izz (kg m²)",
        "joint axis k_i"], rows)}

The joint axes are not in the paper (its Fig. 6 is missing from the text). The choice, from
`models/README.md`:

{axes_text}

{why}

![Arm]({fig['arm']})

The arm at q = 0 (left) and at the scenario's goal q_d = {vec(PAPER_GOAL_TXT)} rad (right),
drawn in the base frame from the reference kinematics: base CoM (red), joints with their
axes (blue, numbered), link CoMs (orange), end effector (green) at
{vec(geo_q0['ee'], fmt=fixed, decimals=3)} m and {vec(geo_goal['ee'], fmt=fixed, decimals=3)} m.
"""


PAPER_GOAL_TXT = [f"{v:g}" for v in core.PAPER_GOAL]


def section_trace():
    """Section 6: the requirements trace (tools/sbms_tools/trace.py), both ways."""
    from . import trace
    try:
        reqs, gaps, by_req, by_test = trace.run(REPO_ROOT)
    except (trace.TraceError, SyntaxError) as e:
        return f"## 6. Requirements trace\n\nThe trace could not be made: {e}\n", {"error": str(e)}
    n_traced = sum(1 for t in by_test if by_test[t])
    status = "complete" if not gaps else f"**{len(gaps)} gaps**"
    gap_list = "".join(f"- {g.removeprefix('trace: ')}\n" for g in gaps)
    text = f"""## 6. Requirements trace

Every behaviour sbms promises is a requirement of `docs/requirements.md`; every test names
the requirements it verifies (a `/* Verifies: ... */` line above a CMocka test or a fuzz
target, `@pytest.mark.req(...)` on a pytest test, `"verifies"` in a fault scenario).
{len(reqs)} requirements, {len(by_test)} tests ({n_traced} naming a requirement): the trace is
{status} (`python -m sbms_tools.trace`, also run by `make test`).

{gap_list}
{trace.matrix_md(reqs, by_req, by_test)}"""
    numbers = {"requirements": len(reqs), "tests": len(by_test), "traced": n_traced, "gaps": gaps,
               "by_method": {m: sum(1 for r in reqs.values() if r["method"] == m) for m in trace.METHODS}}
    return text, numbers


def read_readme(path):
    """The joint-axes table and the paragraph explaining it, from models/README.md."""
    try:
        lines = Path(path).read_text(encoding="utf-8").splitlines()
    except OSError:
        return {}
    out = {}
    for i, line in enumerate(lines):
        if line.startswith("| joint | axis"):
            j = i
            while j < len(lines) and lines[j].startswith("|"):
                j += 1
            out["axes_table"] = "\n".join(lines[i:j])
        if line.startswith("Why joint 3") and "why" not in out:
            j = i
            while j < len(lines) and lines[j].strip():
                j += 1
            out["why"] = " ".join(s.strip() for s in lines[i:j])
    return out


def git_describe():
    """The commit the report was made from (and whether the tree had local changes)."""
    try:
        rev = subprocess.run(["git", "-C", str(REPO_ROOT), "rev-parse", "--short", "HEAD"],
                             capture_output=True, text=True, timeout=10)
        dirty = subprocess.run(["git", "-C", str(REPO_ROOT), "status", "--porcelain",
                                "--untracked-files=no"], capture_output=True, text=True,
                               timeout=10)
    except (OSError, subprocess.TimeoutExpired):
        return "not a git checkout"
    if rev.returncode != 0:
        return "not a git checkout"
    return rev.stdout.strip() + (" with local changes" if dirty.stdout.strip() else "")


def build(args):
    """Compute everything, draw every figure, write report.md (+ html) and results.json."""
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.time()
    table1_path = Path(args.table1)
    table1 = load(table1_path)
    table1.source["_path"] = str(table1_path)
    fig = dict(FIGURES)

    # 1. the paper's analyses with the core
    pa = core.paper_analyses(args.eval, table1_path, table1, args.grid)
    f2, f34, f5 = pa["fig2"], pa["fig34"], pa["fig5"]
    plots.fig2(f2["q2"], f2["H11"], out / fig["fig2"])
    plots.surface(f34["q2"], f34["q3"], f34["H21"], "(H*_q)21",
                  "Fig. 3: coupling inertia joint 2 → joint 1 (core)", out / fig["fig3"])
    plots.surface(f34["q2"], f34["q3"], f34["H31"], "(H*_q)31",
                  "Fig. 4: coupling inertia joint 3 → joint 1 (core)", out / fig["fig4"])
    plots.fig5(f5["radii"], f5["axes_ref"], out / fig["fig5"], paper=f5["paper"])

    # 3. the core against the reference on every model (table1's samples also feed section 2)
    results = []
    for path in args.models:
        m = load(path)
        results.append(core.core_vs_reference(args.eval, path, m, args.samples, args.seed))
    plots.error_histograms(results, core.COMPARED, out / fig["hist"])
    cmp_t1 = next((r for r in results if Path(r["path"]).resolve() == table1_path.resolve()),
                  None)
    if cmp_t1 is None:
        cmp_t1 = core.core_vs_reference(args.eval, table1_path, table1, args.samples, args.seed)

    # 2. free-floating against fixed base
    Hq_q0 = reference.evaluate(table1, np.zeros(table1.n))["Hq"]
    hv = core.hstar_vs_hq(cmp_t1, pa["Hstar_q0"], Hq_q0)
    es = core.ellipsoid_stats(cmp_t1)
    plots.diag_ratios(hv["ratios"], hv["ratio_q0"], out / fig["diag"])
    plots.ellipsoids_compared([
        ("J* (H*)⁻¹ free-floating", f5["radii"], f5["axes_ref"]),
        ("J (H_q)⁻¹ base fixed", f5["radii_fixed_base_ref"], f5["axes_fixed_base_ref"]),
        ("J (H*)⁻¹ literal eq. 7", f5["radii_fixed"], f5["axes_fixed_ref"])],
        out / fig["ellipsoids"])
    br = core.base_rotation(args.eval, table1_path, table1, args.path_points)
    plots.base_rotation(br["t"], br["angles_deg"], br["twist"], br["pos"], out / fig["base"])

    # 4. the SIL run
    sil = report_sil.collect(args, out)
    fig.update(sil.get("figures", {}))

    # 5. the model
    geo_q0 = core.model_geometry(table1, np.zeros(table1.n))
    geo_goal = core.model_geometry(table1, core.PAPER_GOAL)
    plots.arm([geo_q0, geo_goal], ["q = 0", "goal q_d = [0.3 0.2 0.1 0.6 0.5 0.4]"],
              out / fig["arm"])
    readme = read_readme(MODELS_DIR / "README.md")

    # 6. the requirements trace
    trace_md, trace_numbers = section_trace()

    elapsed = time.time() - t0
    worst = max(((float(np.max(r["errors"][k])), k, r["model"],
                  r["q"][int(np.argmax(r["errors"][k]))]) for r in results
                 for k in core.COMPARED), key=lambda t: t[0])
    head = f"""# sbms validation report

Generated by `python3 -m sbms_tools.report` (`make report`) from commit {git_describe()},
core evaluated by `{Path(args.eval).name}`; {args.samples} random samples per model, a
{args.grid} x {args.grid} grid for Figs. 3-4, {args.path_points} points along the path;
{fixed(elapsed, 1)} s. Units SI; angles in rad unless marked deg.

## Summary

{table(["item", "paper", "ours (C core)"], [
        ["Fig. 5 radii at q = [0 π/2 0 0 π/2 0] (m/s²)", vec(core.PAPER_RADII),
         f"{vec(f5['radii'])} (J*); {vec(f5['radii_fixed'])} (literal eq. 7)"],
        ["c* at q = 0, q̇ = 0.5·1 (N m)", vec(core.PAPER_CSTAR, fmt=lambda v: f"{v:g}") +
         " (4 numbers for 6 joints)", vec(pa['cstar']['core'], fmt=fixed, decimals=4)],
        ["(H*_q)21 range over (q2, q3) (kg m²)", "surface, no numbers",
         f"{num(f34['H21'].min())} .. {num(f34['H21'].max())}"],
        ["(H*_q)31 range over (q2, q3) (kg m²)", "surface, no numbers",
         f"{num(f34['H31'].min())} .. {num(f34['H31'].max())}"],
        ["base rotation for q = 0 → q_d in 10 s", "not reported",
         f"{fixed(br['final_angle_deg'], 3)} deg"],
        ["worst core-vs-reference relative error", "-",
         f"{sci(worst[0])} (`{worst[1]}`, {worst[2]})"],
        ["SIL run (Fig. 9): joint tracking", "'good control effect'", sil['summary_cell']]])}

The paper's joint axes are unknown (section 5), so agreement with its printed numbers is not
expected; what is checked is that the C core reproduces the paper's analyses exactly as the
independent reference model computes them.
"""
    parts = [head, section_paper(pa, fig), section_free_vs_fixed(pa, hv, es, br, fig, sil),
             section_core_vs_ref(results, args.samples, args.seed, fig),
             report_sil.section(sil, fmt_num=num, fmt_table=table, ours={
                 "angle_deg": br["final_angle_deg"], "pos_mm": 1e3 * br["final_pos"],
                 "rotvec": np.radians(br["final_angle_deg"]) * br["final_axis"]}),
             section_model(table1, readme, geo_q0, geo_goal, fig), trace_md]
    md = "\n".join(p.rstrip() + "\n" for p in parts)
    (out / "report.md").write_text(md, encoding="utf-8")
    if not args.no_html:
        from . import report_html
        (out / "report.html").write_text(report_html.render(md, "sbms validation report"),
                                         encoding="utf-8")

    numbers = {
        "fig2": {"H11_min": f2["H11"].min(), "H11_max": f2["H11"].max(),
                 "rel_err_vs_ref": f2["rel_err_vs_ref"]},
        "fig34": {"H21_range": [f34["H21"].min(), f34["H21"].max()],
                  "H31_range": [f34["H31"].min(), f34["H31"].max()],
                  "rel_err_vs_ref_21": f34["rel_err_vs_ref_21"],
                  "rel_err_vs_ref_31": f34["rel_err_vs_ref_31"]},
        "fig5": {k: f5[k] for k in ("radii", "radii_ref", "radii_fixed",
                                    "radii_fixed_base_ref", "paper", "rel_err_radii")},
        "cstar": {k: pa["cstar"][k] for k in ("core", "ref", "christoffel", "fixed_base",
                                              "paper", "rel_err")},
        "hstar_vs_hq": {k: hv[k] for k in ("ratio_q0", "ratio_min", "ratio_median",
                                           "ratio_max", "gap_min_eig")},
        "ellipsoids": es,
        "base_rotation": {k: br[k] for k in ("final_angle_deg", "final_axis", "max_angle_deg",
                                             "final_pos", "integration_err_deg",
                                             "peak_rate_deg_s", "points")},
        "core_vs_reference": {r["model"]: {k: {"max": float(np.max(e)),
                                               "median": float(np.median(e))}
                                           for k, e in r["errors"].items()} for r in results},
        "worst": {"value": worst[0], "quantity": worst[1], "model": worst[2], "q": worst[3]},
        "sil": sil.get("numbers", {}),
        "trace": trace_numbers,
        "samples": args.samples, "grid": args.grid, "seed": args.seed,
        "figures": sorted(fig.values()),
    }
    (out / "results.json").write_text(json.dumps(jsonable(numbers), indent=1) + "\n",
                                      encoding="utf-8")
    if args.docs:
        copy_docs(out, fig, args.docs)
    return out / "report.md", numbers


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--eval", default=str(DEFAULT_EVAL),
                    help="sbms-eval executable or command line (default: %(default)s)")
    ap.add_argument("--out", default=str(REPO_ROOT / "build" / "report"),
                    help="output directory (default: %(default)s)")
    ap.add_argument("--samples", type=int, default=2000,
                    help="random samples per model for section 3 (default: %(default)s)")
    ap.add_argument("--grid", type=int, default=73,
                    help="points per axis of the (q2, q3) grid of Figs. 3-4 "
                         "(default: %(default)s, 5 deg steps)")
    ap.add_argument("--path-points", type=int, default=1001,
                    help="instants along the 10 s path for the base rotation "
                         "(default: %(default)s)")
    ap.add_argument("--seed", type=int, default=1, help="random seed (default: %(default)s)")
    ap.add_argument("--models", nargs="+", default=sorted(glob.glob(str(MODELS_DIR / "*.json"))),
                    help="models for section 3 (default: models/*.json)")
    ap.add_argument("--table1", default=str(MODELS_DIR / "table1.json"),
                    help="the paper's model (default: %(default)s)")
    sil = ap.add_mutually_exclusive_group()
    sil.add_argument("--sil-run", help="a SIL run directory (runs/<name>/ of `make sil`)")
    sil.add_argument("--no-sil", action="store_true", help="leave the SIL section out")
    ap.add_argument("--runs-dir", default=str(REPO_ROOT / "runs"),
                    help="where to look for SIL runs without --sil-run (default: %(default)s)")
    ap.add_argument("--no-html", action="store_true", help="do not write report.html")
    ap.add_argument("--docs", help="also copy the key figures (Figs. 2-5, the error "
                                   "histograms, the SIL Fig. 9) into this directory")
    args = ap.parse_args(argv)
    if args.samples < 1 or args.grid < 3 or args.path_points < 3:
        ap.error("--samples must be >= 1, --grid and --path-points >= 3")
    try:
        md, numbers = build(args)
    except (core.CoreError, ModelError, OSError) as exc:
        print(f"report: {exc}", file=sys.stderr)
        return 2
    w = numbers["worst"]
    print(f"report: wrote {md}; worst core-vs-reference error {w['value']:.2e} "
          f"({w['quantity']}, {w['model']}); base rotation "
          f"{numbers['base_rotation']['final_angle_deg']:.3f} deg")
    return 0


if __name__ == "__main__":
    sys.exit(main())
