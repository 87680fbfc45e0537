#!/usr/bin/python3
"""Fig. 6-like plot of the scooting robot from two `hybridlearn train --system scooter --trace` CSVs.

Top: position x_E (cm) against time while the forward learner learns, with exploring and
exploiting hits marked. Bottom: the learned forward and backward gaits (the greedy evaluation
phase of each trace), position from the start of the evaluation, over the first `--window` s.

  scripts/plot_scooter.py --forward fwd.csv --backward back.csv [--out docs/figures/scooter_fig6.png]
"""
import argparse
import csv

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def read(path):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    return {
        "t": [float(r["t"]) for r in rows],
        "x": [100.0 * float(r["x_E1"]) for r in rows],  # m -> cm
        "explore": [r["explore"] == "1" for r in rows],
        "eval": [r["phase"] == "eval" for r in rows],
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--forward", required=True)
    ap.add_argument("--backward", required=True)
    ap.add_argument("--out", default="docs/figures/scooter_fig6.png")
    ap.add_argument("--learn-window", type=float, default=120.0, help="seconds of learning shown (top)")
    ap.add_argument("--window", type=float, default=60.0, help="seconds of each learned gait shown (bottom)")
    a = ap.parse_args()
    fw, bw = read(a.forward), read(a.backward)

    fig, (top, bot) = plt.subplots(2, 1, figsize=(9, 7), dpi=100)
    n = [i for i, (t, e) in enumerate(zip(fw["t"], fw["eval"])) if not e and t <= a.learn_window]
    top.plot([fw["t"][i] for i in n], [fw["x"][i] for i in n], "-+", color="navy", ms=4, lw=1, label="position")
    lo, hi = min(fw["x"][i] for i in n), max(fw["x"][i] for i in n)
    band = lo - 0.08 * (hi - lo + 1e-9)
    for i in n:
        top.plot([fw["t"][i]], [band], "|", color="darkred" if fw["explore"][i] else "yellowgreen", ms=8)
    top.plot([], [], "|", color="darkred", label="exploring")
    top.plot([], [], "|", color="yellowgreen", label="exploiting")
    top.set_xlabel("time (s)")
    top.set_ylabel("position x_E (cm)")
    top.set_title("learning to move forward")
    top.legend(loc="upper left", fontsize=8)

    for tr, name, style, colour in ((fw, "forward", "-+", "tab:blue"), (bw, "backward", "-o", "purple")):
        idx = [i for i, e in enumerate(tr["eval"]) if e]
        t0, x0 = tr["t"][idx[0]], tr["x"][idx[0]]
        keep = [i for i in idx if tr["t"][i] - t0 <= a.window]
        ts = [tr["t"][i] - t0 for i in keep]
        xs = [tr["x"][i] - x0 for i in keep]
        speed = (tr["x"][idx[-1]] - x0) / (tr["t"][idx[-1]] - t0)
        bot.plot(ts, xs, style, color=colour, ms=3, lw=1, label=f"learned {name} gait ({speed:+.3f} cm/s)")
    bot.set_xlabel("time since learning stopped (s)")
    bot.set_ylabel("displacement (cm)")
    bot.set_title("learned gaits (greedy, boundaries frozen)")
    bot.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    fig.savefig(a.out)
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
