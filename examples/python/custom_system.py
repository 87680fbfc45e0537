#!/usr/bin/python3
"""A hybrid system of your own, in Python, trained with hybridlearn's batch trainer.

"Diagonal spin" (the same system as examples/custom_system/main.cpp in C++): a point x_I in the
cube [-1, 1]^3 moves with unit speed, dx_I/dt = u, and is rewarded for its angular momentum about
the cube's main diagonal n = (1, 1, 1)/sqrt(3): R = (x_I x u) . n. x_E accumulates R. No policy
can earn more than sqrt(8/3) ~ 1.633 per unit time. The learner sees 6 axis-aligned boundaries
and 48 constant unit-speed controllers, and learns which to switch to at each face.

flow() gets the whole batch at once, (rows, lanes) numpy views: one Python call per right-hand
side, never one per lane. 256 learners train in one batch on Dormand-Prince; segment(), the
closed form, lets the 'analytic' integrator jump straight to the next boundary instead.

  PYTHONPATH=build/release/python /usr/bin/python3 examples/python/custom_system.py [--learners 256]
"""
import argparse
import time

import numpy as np

import hybridlearn as hl

BOUND = np.sqrt(8.0 / 3.0)


def spin(x, u):
    """(x_I x u) . n for every lane: the sum of the cross product's components over sqrt(3)."""
    a, b, c = x[0], x[1], x[2]
    p, q, w = u[0], u[1], u[2]
    return ((b * w - c * q) + (c * p - a * w) + (a * q - b * p)) / np.sqrt(3.0)


class DiagonalSpin(hl.System):
    name = "diagonal-spin-py"
    doc = "a point in a cube spun about its diagonal (examples/python/custom_system.py)"
    n_internal, n_external, n_input = 3, 1, 3
    lower, upper = [-1.0] * 3, [1.0] * 3
    internal_rate_is_input = True
    references = [("unit-speed bound", BOUND)]

    def flow(self, x, u, params):
        e = spin(x, u)
        return np.vstack([u, e, e])  # rows x_I (3), x_E, then the reward accumulator r

    def segment(self, x0, u, params, tau):
        # x_I moves on a line and (x_I x u) . n stays constant along it (u x u = 0).
        e = spin(x0, u) * tau
        return np.vstack([x0[:3] + u * tau, x0[3] + e, x0[4] + e])

    def problem(self, seed):
        # 48 unit-speed controllers, 6 per octant (so every face has controllers pointing back
        # inside: condition (3) of the paper), and a box of faces at random offsets in [0.1, 1].
        rng = np.random.default_rng(seed)
        z = rng.uniform(size=48)
        phi = rng.uniform(0.0, np.pi / 2, size=48)
        rho = np.sqrt(1 - z * z)
        d = np.column_stack([rho * np.cos(phi), rho * np.sin(phi), z])
        octant = np.arange(48) % 8
        signs = np.column_stack([np.where((octant >> j) & 1, -1.0, 1.0) for j in range(3)])
        normals = np.repeat(np.eye(3), 2, axis=0) * np.tile([1.0, -1.0], 3)[:, None]  # +e1, -e1, +e2, ...
        return {"controllers": d * signs, "normals": normals, "centre": np.zeros(3),
                "offsets": rng.uniform(0.1, 1.0, size=6),
                "offset_min": np.full(6, 0.1), "offset_max": np.full(6, 1.0)}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--learners", type=int, default=256)
    a = ap.parse_args()
    hl.register_system(DiagonalSpin(), replace=True)
    keys = dict(sigma_th2=0.1 ** 2, trials=a.learners, seed=7, batch=a.learners, progress=False)
    t0 = time.perf_counter()
    dopri = hl.train("diagonal-spin-py", integrator="dopri", **keys)
    t1 = time.perf_counter()
    analytic = hl.train("diagonal-spin-py", integrator="analytic", **keys)
    t2 = time.perf_counter()
    for name, r, s in (("dopri", dopri, t1 - t0), ("analytic", analytic, t2 - t1)):
        good = (r["periodic"] == 1) & (r["greedy_rate"] > 0) & (r["greedy_rate"] <= BOUND)
        print(f"{name:8s}: {good.sum()} of {len(r)} learners converged to a positive spin below the bound; "
              f"mean rate {r['greedy_rate'].mean():.4f} ({100 * r['greedy_rate'].mean() / BOUND:.0f} % of the bound), "
              f"{r['rhs_evals'].sum()} right-hand sides in {s:.1f} s")
    agree = np.abs(dopri["greedy_rate"] - analytic["greedy_rate"]) < 1e-3
    print(f"dopri and the closed form agree (to 1e-3) on {agree.sum()} of {len(agree)} learners' greedy rates")
    # Checkable: most learners spin the right way and none beats the bound.
    ok = (dopri["greedy_rate"] <= BOUND).all() and (dopri["greedy_rate"] > 0).mean() > 0.9
    raise SystemExit(0 if ok else 1)


if __name__ == "__main__":
    main()
