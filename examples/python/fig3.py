#!/usr/bin/python3
"""Fig. 3 of the paper from Python: one Brockett learner (eta = 4, k = 32, value reading), its
per-hit trace as a numpy array, drawn with matplotlib.

The learner is the one of examples/sweeps/fig3.toml (its learner 0: seed derive_seed(1, 0)), so the figure matches
docs/figures/fig3.png, which scripts/plot_reproduction.py draws from the CSV trace.

  PYTHONPATH=build/release/python /usr/bin/python3 examples/python/fig3.py [--out fig3.png]
"""
import argparse

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import hybridlearn as hl  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="fig3.png")
    a = ap.parse_args()
    results, trace = hl.train("brockett", trials=1, seed=1, boundaries=4, controllers=32, mode="value",
                              integrator="analytic", trace=0)
    r = results[0]
    conv = int(r["periodic_iterations"]) if r["periodic"] == 1 else None
    learn = trace[trace["phase"] == "learn"]
    shown = learn[: (conv + max(300, conv // 2)) if conv else 2000]
    t = shown["t"]
    fig, ax = plt.subplots(4, 1, figsize=(9, 9), sharex=True)
    ax[0].plot(t, shown["x_I1"], color="navy", lw=0.8, label="$x_{I1}$")
    ax[0].plot(t, shown["x_I2"], color="yellowgreen", lw=0.8, label="$x_{I2}$")
    for b in (-1, 1):
        ax[0].axhline(b, color="k", ls="--", lw=0.8)
    ax[0].set_ylabel("$x_I$")
    ax[1].plot(t, shown["x_E1"], color="darkorange", lw=1.0, label="$x_E$")
    ax[1].twinx().step(t, shown["reward"], where="pre", color="deepskyblue", lw=0.6)
    ax[1].set_ylabel("$x_E$ (R: right axis)")
    ax[2].step(t, shown["xi"], where="post", color="mediumvioletred", lw=0.7, label="ξ (controller)")
    ax[2].twinx().step(t, shown["beta"], where="post", color="goldenrod", lw=0.9)
    ax[2].set_ylabel("ξ (β: right axis)")
    sigma_th2 = 0.025 ** 2  # the schema's default learner.sigma_th2 (hl.train.__doc__)
    ax[3].semilogy(t, np.maximum(shown["sigma2"], sigma_th2 * 1e-4), color="indigo", lw=0.8, label="σ²(β)")
    ax[3].axhline(sigma_th2, color="k", lw=1.0, label="σ_th²")
    ax[3].set_ylabel("σ²")
    ax[3].set_xlabel("time")
    explore = shown["explore"]
    for panel in ax:
        lo, _ = panel.get_ylim()
        panel.plot(t[explore], np.full(explore.sum(), lo), "|", color="darkred", ms=5)
        if conv:
            panel.axvline(t[min(conv, len(t)) - 1], color="gray", ls=":", lw=1.0)
    ax[0].legend(fontsize=7, loc="upper left", ncol=2)
    ax[3].legend(fontsize=7, loc="upper right")
    ax[0].set_title(f"Brockett, η=4, k=32, seed {r['seed']}: "
                    + (f"converged after {conv} iterations, greedy rate {r['pct_reference']:.1f} % of the sinusoid"
                       if conv else "not converged"), fontsize=9)
    fig.tight_layout()
    fig.savefig(a.out, dpi=110)
    print(f"fig3: {len(trace)} hits traced ({explore.sum()} of the shown ones explored); "
          f"converged after {conv} iterations at {r['pct_reference']:.1f} % of the sinusoid; wrote {a.out}")


if __name__ == "__main__":
    main()
