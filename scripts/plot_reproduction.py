#!/usr/bin/python3
"""Figures and tables of docs/reproduction.md from the sweep directories that scripts/reproduce writes.

    /usr/bin/python3 scripts/plot_reproduction.py OUTDIR [--figures docs/figures] [--tables FILE.md]

OUTDIR holds one directory per sweep (results.csv, manifest.json, traces/). Each known sweep name
has a function in PLOTS; a sweep directory that is missing is skipped with a note, so a new config
needs one entry there (and a Table I row per grid point appears by itself: a new learner.mode in
table1.toml is a new row with no change here).
"""
import argparse
import csv
import json
import os
import statistics
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.ticker  # noqa: E402

DPI = 100
# The paper's Table I (100 trials): (eta, k) -> (mean iterations, % of optimal mean, sd).
PAPER_TABLE1 = {(4, 32): (420, 90.3, 3.8), (8, 64): (3377, 96.1, 2.7)}
# Ceilings of the policy class (paper-readings note: best stable cycle for these controllers with the
# boundaries at the box edges, % of the sinusoid, mean +- sd over instances).
CEILING = {(4, 32): (85.6, 4.4), (8, 64): (96.3, 1.2)}
SIGMA_TH2_DEFAULT = 0.025 ** 2  # LearnerParams::sigma_th2
PAPER_FIG5_UPDATES = 8e4


# ---- reading ---------------------------------------------------------------------------------

def log_axis_labels(ax, axis="y"):
    """A log axis labelled at 1, 2 and 5 times the powers of ten (matplotlib's default labels only
    the powers, which left one label on a short range)."""
    a = ax.yaxis if axis == "y" else ax.xaxis
    a.set_major_locator(matplotlib.ticker.LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
    a.set_major_formatter(matplotlib.ticker.FuncFormatter(lambda v, _: f"{v:g}"))
    a.set_minor_formatter(matplotlib.ticker.NullFormatter())


def boxplot_legend_handles():
    """Legend entries for what a boxplot with showmeans draws."""
    from matplotlib.lines import Line2D
    return [Line2D([], [], color="tab:orange", label="median (box: quartiles)"),
            Line2D([], [], marker="^", ls="", color="tab:green", label="mean"),
            Line2D([], [], marker="o", ls="", mfc="none", color="k", label="outlier (> 1.5 IQR)")]


def read_results(d):
    with open(os.path.join(d, "results.csv"), newline="") as f:
        return list(csv.DictReader(f))


def read_manifest(d):
    with open(os.path.join(d, "manifest.json")) as f:
        return json.load(f)


def read_trace(path, columns, every=1, stop_hit=None):
    """Selected columns of a trace, as lists; every n-th row (plus the last), up to stop_hit."""
    out = {c: [] for c in columns}
    with open(path, newline="") as f:
        r = csv.reader(f)
        header = next(r)
        idx = [header.index(c) for c in columns]
        last = None
        for n, row in enumerate(r):
            if stop_hit is not None and int(row[0]) > stop_hit:
                break
            if n % every == 0:
                for c, i in zip(columns, idx):
                    out[c].append(row[i])
                last = None
            else:
                last = row
        if last is not None:
            for c, i in zip(columns, idx):
                out[c].append(last[i])
    return out


def floats(xs):
    return [float(x) for x in xs]


def mean_sd(xs):
    if not xs:
        return float("nan"), float("nan")
    return statistics.fmean(xs), (statistics.stdev(xs) if len(xs) > 1 else 0.0)


def group_by_point(rows):
    groups = {}
    for r in rows:
        groups.setdefault(int(r["point"]), []).append(r)
    return [groups[k] for k in sorted(groups)]


def chunk_seconds_per_learner(rows):
    """wall_s is the wall time of the batch (chunk) a learner ran in: sum each chunk once."""
    chunks = {float(r["wall_s"]) for r in rows if r.get("wall_s")}
    return sum(chunks) / len(rows) if rows else float("nan")


# ---- Table I ---------------------------------------------------------------------------------

def table1(d, figdir, tables):
    rows = read_results(d)
    lines = [
        "| mode | η / k | converged | mean iterations (median) | % of sinusoid (12), mean ± sd | "
        "% of 1.0603 bound, mean ± sd | paper: iterations / % |",
        "|---|---|---|---|---|---|---|",
    ]
    stats = []
    for pts in group_by_point(rows):
        mode = pts[0].get("learner.mode", "value")
        eta, k = int(pts[0]["system.boundaries"]), int(pts[0]["system.controllers"])
        conv = [int(r["periodic_iterations"]) for r in pts if r["periodic"] == "1"]
        ok = [r for r in pts if r["status"] == "ok"]
        pref = floats(r["pct_reference"] for r in ok)
        pbound = floats(r["pct_bound"] for r in ok)
        m_ref, s_ref = mean_sd(pref)
        m_b, s_b = mean_sd(pbound)
        it = f"{statistics.fmean(conv):.0f} ({statistics.median(conv):.0f})" if conv else "—"
        not_conv = len(pts) - len(conv)
        conv_txt = f"{len(conv)} / {len(pts)}" + (f" ({not_conv} not within the cap)" if not_conv else "")
        paper = PAPER_TABLE1.get((eta, k))
        paper_txt = f"{paper[0]} / {paper[1]} ± {paper[2]}" if paper else ""
        lines.append(f"| {mode} | {eta} / {k} | {conv_txt} | {it} | {m_ref:.1f} ± {s_ref:.1f} | "
                     f"{m_b:.1f} ± {s_b:.1f} | {paper_txt} |")
        stats.append((mode, eta, k, pref, conv))
    failed = sum(1 for r in rows if r["status"] != "ok")
    tables.append(("Table I (Brockett, " + str(len(rows)) + " learners, " + str(failed) + " failed)", lines))

    # A figure of the same numbers: % of the sinusoid per learner, and iterations of the converged.
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(13, 4.6))
    labels = [f"{m}\n{e} / {k}" for m, e, k, _, _ in stats]  # mode, then η / k
    a1.boxplot([s[3] for s in stats], labels=labels, showmeans=True)
    for i, (_, e, k, _, _) in enumerate(stats, start=1):
        if (e, k) in PAPER_TABLE1:
            p = PAPER_TABLE1[(e, k)]
            a1.errorbar(i + 0.3, p[1], yerr=p[2], fmt="s", color="tab:red", ms=5, capsize=3,
                        label="paper (mean ± sd)" if i == 1 else None)
        if (e, k) in CEILING:
            c = CEILING[(e, k)]
            a1.errorbar(i - 0.3, c[0], yerr=c[1], fmt="D", color="tab:gray", ms=4, capsize=3,
                        label="policy-class ceiling" if i == 1 else None)
    a1.set_ylabel("% of the sinusoid (12)")
    a1.set_xlabel("learner mode, η / k")
    a1.set_title("greedy long-run rate")
    handles, _ = a1.get_legend_handles_labels()
    a1.legend(handles=handles + boxplot_legend_handles(), fontsize=7, loc="lower right")
    a1.tick_params(axis="x", labelsize=8)
    conv_sets = [(lab, s[4]) for lab, s in zip(labels, stats) if s[4]]
    if conv_sets:
        a2.boxplot([c for _, c in conv_sets], labels=[lab for lab, _ in conv_sets], showmeans=True)
        for i, (lab, _) in enumerate(conv_sets, start=1):
            e, k = [s for s in stats if f"{s[0]}\n{s[1]} / {s[2]}" == lab][0][1:3]
            if (e, k) in PAPER_TABLE1:
                a2.plot(i + 0.3, PAPER_TABLE1[(e, k)][0], "s", color="tab:red",
                        label="paper (mean)" if i == 1 else None)
        a2.set_yscale("log")
        log_axis_labels(a2)
        a2.legend(fontsize=8, loc="upper left")
        a2.tick_params(axis="x", labelsize=8)
    a2.set_xlabel("learner mode, η / k")
    a2.set_ylabel("iterations to convergence")
    a2.set_title("converged learners only")
    fig.tight_layout()
    fig.savefig(os.path.join(figdir, "table1.png"), dpi=DPI)
    plt.close(fig)


# ---- Fig. 3 ----------------------------------------------------------------------------------

def fig3(d, figdir, tables):
    rows = read_results(d)
    man = read_manifest(d)
    r0 = rows[0]
    point = man["config"]["points"][0]
    sigma_th2 = float(point.get("learner.sigma_th2", SIGMA_TH2_DEFAULT))
    conv = int(r0["periodic_iterations"]) if r0["periodic"] == "1" else None
    # Convergence and a stretch of the post-convergence learning, as in the paper's figure.
    stop = (conv + max(300, conv // 2)) if conv else 2000
    cols = ["hit", "t", "x_I1", "x_I2", "x_E1", "reward", "xi", "beta", "sigma2", "explore", "phase"]
    tr = read_trace(os.path.join(d, "traces", "learner-0.csv"), cols, stop_hit=stop)
    learn = [i for i, p in enumerate(tr["phase"]) if p == "learn"]
    g = {c: [tr[c][i] for i in learn] for c in cols}
    t = floats(g["t"])
    explore = [x == "1" for x in g["explore"]]
    fig, ax = plt.subplots(5, 1, figsize=(9, 11), sharex=True)
    # Under a constant controller x_I moves on a line and dx_E/dt is constant: lines between hits are exact.
    ax[0].plot(t, floats(g["x_I1"]), color="navy", lw=0.8, label="$x_{I1}$")
    ax[0].plot(t, floats(g["x_I2"]), color="yellowgreen", lw=0.8, label="$x_{I2}$")
    for b in (-1, 1):
        ax[0].axhline(b, color="k", ls="--", lw=0.8)
    ax[0].set_ylabel("$x_I$")
    ax[1].plot(t, floats(g["x_E1"]), color="darkorange", lw=1.0, label="$x_E$")
    ax1r = ax[1].twinx()
    ax1r.step(t, floats(g["reward"]), where="pre", color="deepskyblue", lw=0.6, label="R (segment mean)")
    ax1r.set_ylabel("R")
    ax[1].set_ylabel("$x_E$")
    # One dot per segment (its controller, the boundary it started from), each in a panel of its
    # own: drawn as steps on one panel the two hid each other.
    ax[2].plot(t, floats(g["xi"]), ".", color="mediumvioletred", ms=2.5, label="ξ (controller of the segment)")
    ax[2].set_ylabel("ξ")
    ax[3].plot(t, floats(g["beta"]), ".", color="goldenrod", ms=2.5, label="β (boundary state of the decision)")
    ax[3].set_ylabel("β")
    betas = sorted({int(float(b)) for b in g["beta"]})
    ax[3].set_yticks(betas)
    ax[3].set_ylim(betas[0] - 0.5, betas[-1] + 1.0)  # room above the top row for the legend
    # A value that has not changed over the window has variance 0 (or round-off): clip to a floor.
    floor = sigma_th2 * 1e-4
    ax[4].semilogy(t, [max(v, floor) for v in floats(g["sigma2"])], color="indigo", lw=0.8,
                   label="σ²(β) at the decision")
    ax[4].axhline(sigma_th2, color="k", lw=1.0, label=f"σ_th² = {sigma_th2:.2e}")
    ax[4].set_ylabel("σ²")
    ax[4].set_xlabel("time")
    for a in ax:
        # Explore (red) / exploit (green) marks in a strip added below the data of every panel.
        lo, hi = a.get_ylim()
        if a.get_yscale() == "linear":
            a.set_ylim(lo - 0.1 * (hi - lo), hi)
            y = lo - 0.05 * (hi - lo)
        else:
            lo = floor
            a.set_ylim(lo / (hi / lo) ** 0.1, hi)
            y = lo / (hi / lo) ** 0.05
        te = [x for x, e in zip(t, explore) if e]
        tx = [x for x, e in zip(t, explore) if not e]
        a.plot(te, [y] * len(te), "|", color="darkred", ms=5, label="explore")
        a.plot(tx, [y] * len(tx), "|", color="limegreen", ms=5, label="exploit")
        if conv:
            tc = t[min(conv, len(t)) - 1]
            a.axvline(tc, color="gray", ls=":", lw=1.0)
    for a in (ax1r,):  # the right-hand axis leaves the same strip free
        lo, hi = a.get_ylim()
        a.set_ylim(lo - 0.1 * (hi - lo), hi)
    h0, l0 = ax[1].get_legend_handles_labels()
    h1, l1 = ax1r.get_legend_handles_labels()
    ax[1].legend(h0[:1] + h1, l0[:1] + l1, fontsize=7, loc="upper left")
    for a in (ax[2], ax[3]):
        h, lab = a.get_legend_handles_labels()
        a.legend(h[:1], lab[:1], fontsize=7, loc="upper right", markerscale=3)
    ax[0].legend(fontsize=7, loc="upper left", ncol=4)
    ax[4].legend(fontsize=7, loc="upper right", ncol=4)
    title = (f"Brockett, η=4, k=32, seed {r0['seed']}: converged after {conv} iterations (dotted line), "
             f"greedy rate {float(r0['pct_reference']):.1f} % of the sinusoid" if conv else
             "Brockett: not converged")
    ax[0].set_title(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(os.path.join(figdir, "fig3.png"), dpi=DPI)
    plt.close(fig)
    tables.append(("Fig. 3 learner", [
        "| seed | converged | iterations | learning hits | explore hits | % of sinusoid | % of bound |",
        "|---|---|---|---|---|---|---|",
        f"| {r0['seed']} | {r0['periodic']} | {r0['periodic_iterations'] or '—'} | {r0['learning_hits']} | "
        f"{r0['explore_hits']} | {float(r0['pct_reference']):.1f} | {float(r0['pct_bound']):.1f} |"]))


# ---- Fig. 5 ----------------------------------------------------------------------------------

def fig5(d, figdir, tables, window=2000):
    rows = read_results(d)
    r0 = rows[0]
    tr = read_trace(os.path.join(d, "traces", "learner-0.csv"), ["hit", "t", "x_E1", "explore", "phase"])
    learn = [i for i, p in enumerate(tr["phase"]) if p == "learn"]
    hit = [int(tr["hit"][i]) for i in learn]
    t = [float(tr["t"][i]) for i in learn]
    x = [float(tr["x_E1"][i]) for i in learn]
    ex = [tr["explore"][i] == "1" for i in learn]
    # Windowed forward rate dx/dt, progress per update and the share of exploring decisions.
    wh, rate, prog, exf = [], [], [], []
    csum = [0]
    for e in ex:
        csum.append(csum[-1] + e)
    step = max(1, window // 4)
    for j in range(window, len(x), step):
        i = j - window
        wh.append(hit[j])
        rate.append((x[j] - x[i]) / (t[j] - t[i]) if t[j] > t[i] else float("nan"))
        prog.append((x[j] - x[i]) / window)
        exf.append((csum[j] - csum[i]) / window)
    every = max(1, len(hit) // 4000)
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    a1.plot(hit[::every], x[::every], color="navy", lw=1.0)
    a1.set_ylabel("forward position $x_{E1}$")
    a2.plot(wh, rate, color="darkorange", lw=1.0, label=f"dx/dt over {window} updates")
    greedy = float(r0["greedy_rate"])
    a2.axhline(greedy, color="darkorange", ls="--", lw=0.8, label=f"greedy rate (frozen evaluation) {greedy:.3f}")
    a2r = a2.twinx()
    a2r.plot(wh, exf, color="darkred", lw=0.7, alpha=0.6, label="share of exploring decisions")
    a2r.set_ylim(0, 1)
    a2r.set_ylabel("explore share")
    a2.set_ylabel("forward rate dx/dt")
    a2.set_xlabel("update (boundary hit)")
    conv = r0["periodic"] == "1"
    for a in (a1, a2):
        a.axvline(PAPER_FIG5_UPDATES, color="gray", ls=":", lw=1.0,
                  label="paper: limit cycle at ≈ 8×10⁴" if a is a2 else None)
        if conv:
            a.axvline(int(r0["periodic_iterations"]), color="green", lw=1.2,
                      label=f"limit cycle at {r0['periodic_iterations']}" if a is a2 else None)
        if r0.get("steady") == "1":
            a.axvline(int(r0["steady_iterations"]), color="purple", ls="--", lw=1.2,
                      label=f"steady from {r0['steady_iterations']}" if a is a2 else None)
    h0, l0 = a2.get_legend_handles_labels()
    h1, l1 = a2r.get_legend_handles_labels()
    a2.legend(h0 + h1, l0 + l1, fontsize=7, loc="lower right")
    note = (f"limit cycle after {r0['periodic_iterations']} updates" if conv else
            f"no limit cycle within {r0['learning_hits']} updates")
    note += (f", steady from {r0['steady_iterations']} (dashed)" if r0.get("steady") == "1" else ", not steady")
    mode = r0.get("learner.mode", "")
    if mode:
        note = f"mode {mode}: " + note
    a1.set_title(f"15-link serpent, k = 315, 30 boundaries, seed {r0['seed']}: {note}", fontsize=9)
    fig.tight_layout()
    fig.savefig(os.path.join(figdir, "fig5.png"), dpi=DPI)
    plt.close(fig)
    last = [p for h, p in zip(wh, prog) if h > hit[-1] - 20000]
    tables.append(("Fig. 5 learner (serpent, N = 15)", [
        "| seed | periodic (converged) | iterations | steady | steady from hit | learning hits | explore hits | "
        "greedy rate | mean progress per update, last 2·10⁴ | wall s |",
        "|---|---|---|---|---|---|---|---|---|---|",
        f"| {r0['seed']} | {r0['periodic']} | {r0['periodic_iterations'] or '—'} | {r0.get('steady', '—')} | "
        f"{r0.get('steady_iterations') or '—'} | {r0['learning_hits']} | "
        f"{r0['explore_hits']} | {greedy:.3f} | {statistics.fmean(last) if last else float('nan'):.4f} | "
        f"{float(r0['wall_s']):.1f} |"]))


# ---- the serpent sweep -----------------------------------------------------------------------

def serpent_sweep(d, figdir, tables):
    rows = read_results(d)
    pts = group_by_point(rows)
    ns = [int(p[0]["system.links"]) for p in pts]
    lines = ["| N | k | boundaries | seeds | periodic (converged) | steady | failed | "
             "greedy rate, mean ± sd (min … max) | forward (> 0) | wall s per learner |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 3.8))
    means, sds, costs = [], [], []
    for n, p in zip(ns, pts):
        ok = [r for r in p if r["status"] == "ok"]
        g = floats(r["greedy_rate"] for r in ok)
        m, s = mean_sd(g)
        means.append(m)
        sds.append(s)
        c = chunk_seconds_per_learner(p)
        costs.append(c)
        jit = [n + 0.25 * n * ((i / max(1, len(g) - 1)) - 0.5) * 0.3 for i in range(len(g))]
        a1.plot(jit, g, "o", color="tab:blue", ms=3, alpha=0.6, label="one seed" if n == ns[0] else None)
        conv = sum(1 for r in p if r["periodic"] == "1")
        steady = sum(1 for r in p if r.get("steady") == "1") if "steady" in p[0] else "—"
        lines.append(f"| {n} | {21 * n} | {2 * n} | {len(p)} | {conv} | {steady} | {len(p) - len(ok)} | "
                     f"{m:.3f} ± {s:.3f} ({min(g):.3f} … {max(g):.3f}) | {sum(1 for v in g if v > 0)} / {len(g)} | "
                     f"{c:.1f} |")
    a1.errorbar(ns, means, yerr=sds, fmt="s-", color="k", capsize=4, label="mean ± sd")
    a1.axhline(0, color="gray", lw=0.6)
    for a in (a1, a2):
        a.set_xscale("log")
        a.set_xticks(ns)
        a.set_xticklabels([str(n) for n in ns])
        a.minorticks_off()
        a.set_xlabel("links N (k = 21 N controllers, 2 N boundaries)")
    a1.set_ylabel("greedy forward rate dx/dt")
    a1.legend(fontsize=8)
    a1.set_title("learned gait (frozen greedy evaluation)", fontsize=9)
    a2.plot(ns, costs, "o-", color="tab:red")
    a2.set_yscale("log")
    log_axis_labels(a2)
    a2.margins(x=0.08, y=0.12)  # room for the last point's label
    for i, (n, c) in enumerate(zip(ns, costs)):
        last = i == len(ns) - 1  # labelled on its left, inside the axes
        a2.annotate(f"{c:.1f} s", (n, c), textcoords="offset points", xytext=(-30 if last else 6, 4), fontsize=8)
    a2.set_ylabel("wall s per learner (batch wall ÷ lanes)")
    hits = statistics.fmean(int(r["learning_hits"]) for r in rows)
    a2.set_title(f"cost per learner ({hits:.0f} learning hits on average, one thread)", fontsize=9)
    fig.tight_layout()
    fig.savefig(os.path.join(figdir, "serpent_sweep.png"), dpi=DPI)
    plt.close(fig)
    tables.append(("Serpent sweep", lines))


PLOTS = {
    "table1": table1,
    "fig3": fig3,
    "fig5": fig5,
    "serpent_sweep": serpent_sweep,
}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("outdir", nargs="?", default="build/reproduce")
    ap.add_argument("--figures", default="docs/figures")
    ap.add_argument("--tables", default="docs/reproduction_tables.md")
    ap.add_argument("--only", nargs="*", help="sweep names (default: all in PLOTS); tables are then only printed")
    a = ap.parse_args()
    os.makedirs(a.figures, exist_ok=True)
    tables = []
    for name in (a.only or PLOTS):
        d = os.path.join(a.outdir, name)
        if not os.path.exists(os.path.join(d, "results.csv")):
            print(f"plot_reproduction: {d}: no results.csv, skipped", file=sys.stderr)
            continue
        man = read_manifest(d)
        if man.get("status") != "complete":
            print(f"plot_reproduction: {d}: sweep is {man.get('status')}, plotted as it is", file=sys.stderr)
        PLOTS[name](d, a.figures, tables)
        tables[-1] = (tables[-1][0] + f" — `{man.get('config_file')}`, config {man.get('config_hash')}, "
                      f"git {man.get('git_commit')}", tables[-1][1])
        print(f"plot_reproduction: {name}: {os.path.join(a.figures, name + '.png')}")
    text = ["<!-- Written by scripts/plot_reproduction.py from the sweeps of scripts/reproduce; do not edit. -->", ""]
    for title, lines in tables:
        text += [f"### {title}", ""] + lines + [""]
    if a.only:  # a partial run would leave the tables file incomplete: print only
        print(f"plot_reproduction: --only given, {a.tables} left as it is", file=sys.stderr)
    else:
        with open(a.tables, "w") as f:
            f.write("\n".join(text))
    print("\n".join(text))


if __name__ == "__main__":
    main()
