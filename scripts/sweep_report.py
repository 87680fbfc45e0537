#!/usr/bin/python3
"""A self-contained HTML report of one sweep's output directory (docs/sweeps.md, "Report page").

  scripts/report DIR [--out FILE]        (default: DIR/report.html)

DIR is what `hybridlearn sweep CONFIG --out DIR` (or `hybridlearn merge`) writes: results.csv,
manifest.json, optionally traces/learner-<i>.csv. The page holds the manifest's fields, one row
per grid point with the mean +- sd of every numeric results.csv column (the columns come from the
file's header, none is named here but the row's identity, the status and the failure text), every
failed learner with its reason, and figures as inline PNGs: the main rate per grid point (box
plot), learning curves from the traces, and evaluation curves where evaluation rates exist
(DIR/evaluations.csv in `hybridlearn train --evaluations`' format, or an evaluation_rates column).
No external resources and no JavaScript.

Exit status: 0 written; 2 bad input (no results.csv, a malformed CSV, an unwritable output), the
message naming the file.
"""
import argparse
import base64
import csv
import datetime
import html
import io
import json
import math
import os
import re
import sys

# numpy, pandas and matplotlib are imported once the input has been checked (load_libraries), so
# that bad input is refused in a fraction of a second.
np = pd = plt = None


def load_libraries():
    global np, pd, plt
    if plt is None:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot
        import numpy
        import pandas
        np, pd, plt = numpy, pandas, matplotlib.pyplot

DASH = "\u2013"  # shown for a missing field or a NaN
IDENTITY = ("learner", "point", "trial", "seed")  # the row's identity (sweep/src/results.cpp), not results
MAIN_RATE = "greedy_rate"  # the box plot's column when results.csv has it
MAX_TRACES_PER_POINT = 12


class ReportError(Exception):
    """Bad input: the report exits 2 with this message."""


# ---------------------------------------------------------------------------------------------
# Reading


def read_csv_strict(path):
    """(header, rows) of a CSV whose every row has the header's field count; ReportError otherwise."""
    try:
        with open(path, newline="", encoding="utf-8") as f:
            reader = csv.reader(f, strict=True)
            try:
                header = next(reader)
            except StopIteration:
                raise ReportError(f"{path}: malformed CSV: empty file (no header)") from None
            rows = []
            for row in reader:
                if not row:
                    continue  # a blank line
                if len(row) != len(header):
                    raise ReportError(f"{path}: malformed CSV: line {reader.line_num} has {len(row)} fields, "
                                      f"the header has {len(header)}")
                rows.append(row)
    except csv.Error as e:
        raise ReportError(f"{path}: malformed CSV: {e}") from None
    except UnicodeDecodeError as e:
        raise ReportError(f"{path}: malformed CSV: not UTF-8 text ({e.reason} at byte {e.start})") from None
    except OSError as e:
        raise ReportError(f"{path}: cannot read: {e.strerror}") from None
    if not header or any(h == "" for h in header):
        raise ReportError(f"{path}: malformed CSV: empty column name in the header")
    dup = sorted({h for h in header if header.count(h) > 1})
    if dup:
        raise ReportError(f"{path}: malformed CSV: duplicate column {', '.join(dup)}")
    return header, rows


def _is_number(s):
    try:
        float(s)
        return True
    except ValueError:
        return False


def numeric(series):
    """The column as floats (empty: NaN), or None when a non-empty value is not a number."""
    vals = series.astype(str)
    filled = vals != ""
    as_num = pd.to_numeric(vals.where(filled, None), errors="coerce")
    unparsed = vals[as_num.isna() & filled]
    if len(unparsed) and not unparsed.str.strip().str.lower().isin(("nan", "+nan", "-nan")).all():
        return None
    return as_num.astype(float)


def read_manifest(path, warnings):
    if not os.path.exists(path):
        warnings.append(f"{os.path.basename(path)} is missing: the header fields are unknown.")
        return {}
    try:
        with open(path, encoding="utf-8") as f:
            m = json.load(f)
    except (OSError, ValueError) as e:
        warnings.append(f"{path} could not be read ({e}): the header fields are unknown.")
        return {}
    if not isinstance(m, dict):
        warnings.append(f"{path} is not a JSON object: the header fields are unknown.")
        return {}
    return m


def get(d, *keys):
    """d[k1][k2]..., or None where any level is missing."""
    for k in keys:
        if not isinstance(d, dict) or k not in d:
            return None
        d = d[k]
    return d


class Sweep:
    """One sweep directory, read: the results as text, its columns classified, its grid points."""

    def __init__(self, directory):
        self.dir = directory
        self.warnings = []
        if not os.path.isdir(directory):
            raise ReportError(f"{directory}: not a directory")
        path = os.path.join(directory, "results.csv")
        if not os.path.isfile(path):
            shards = sorted(d for d in os.listdir(directory) if d.startswith("shard-"))
            hint = (f" (it holds {len(shards)} shard directories: `hybridlearn merge {directory}` joins them)"
                    if shards else " (not a sweep output directory?)")
            raise ReportError(f"{path}: missing{hint}")
        self.results_path = path
        self.header, rows = read_csv_strict(path)
        load_libraries()
        self.df = pd.DataFrame(rows, columns=self.header, dtype=object)
        self.manifest = read_manifest(os.path.join(directory, "manifest.json"), self.warnings)
        self._classify()
        self._group()
        self._check_manifest()

    # -- columns ------------------------------------------------------------------------------
    def _classify(self):
        h = self.header
        coords = get(self.manifest, "config", "coords")
        if isinstance(coords, list) and all(isinstance(c, str) and c in h for c in coords):
            self.coords = list(coords)
        elif "seed" in h and "status" in h and h.index("seed") < h.index("status"):
            self.coords = h[h.index("seed") + 1:h.index("status")]  # the grid's columns follow seed
        else:
            self.coords = [c for c in h if "." in c]  # a grid key is section.key
        self.status_col = "status" if "status" in h else None
        num = {c: numeric(self.df[c]) for c in h}
        text_cols = [c for c in h if num[c] is None]
        fail = [c for c in h if c == "failure"]
        if not fail:
            fail = [c for c in text_cols if re.search(r"fail|reason|error", c, re.I) and c != self.status_col]
        self.failure_col = fail[0] if fail else None
        if self.status_col:
            self.failed = (self.df[self.status_col].astype(str) == "failed").to_numpy()
        elif self.failure_col:
            self.failed = (self.df[self.failure_col].astype(str) != "").to_numpy()
        else:
            self.failed = np.zeros(len(self.df), dtype=bool)
        skip = set(IDENTITY) | set(self.coords) | {self.status_col, self.failure_col}
        self.stat_cols, self.empty_cols, self.text_cols = [], [], []
        self.values = {}
        for c in h:
            if c in skip:
                continue
            v = num[c]
            if v is None:
                self.text_cols.append(c)
            elif v.notna().any():
                self.stat_cols.append(c)
                self.values[c] = v
            else:
                self.empty_cols.append(c)
        self.learner = num.get("learner")
        if self.learner is None:
            self.learner = pd.Series(np.arange(len(self.df), dtype=float))

    # -- grid points ----------------------------------------------------------------------------
    def _group(self):
        point = numeric(self.df["point"]) if "point" in self.header else None
        cols = [self.df[c].astype(str).tolist() for c in self.coords]
        pts = point.fillna(-1).tolist() if point is not None else [-1] * len(self.df)
        groups = {}  # key -> row indices, in order of first appearance
        for i in range(len(self.df)):
            groups.setdefault((pts[i], tuple(c[i] for c in cols)), []).append(i)
        order = sorted(groups, key=lambda k: k[0])  # stable: by point, then as they come
        self.points = []  # [{"point": n or None, "coords": {...}, "rows": index array}]
        self.point_of_row = np.zeros(len(self.df), dtype=int)
        for n, k in enumerate(order):
            idx = np.array(groups[k], dtype=int)
            self.point_of_row[idx] = n
            self.points.append({"point": int(k[0]) if k[0] >= 0 else None,
                                "coords": dict(zip(self.coords, k[1])), "rows": idx})
        if not self.points:
            self.points.append({"point": None, "coords": {c: DASH for c in self.coords}, "rows": np.array([], dtype=int)})
            self.warnings.append("results.csv has no rows yet.")
        self.row_of_learner = {}
        for i, v in enumerate(self.learner.tolist()):
            if not math.isnan(v):
                self.row_of_learner.setdefault(int(v), i)

    def point_label(self, p, sep=", "):
        if p["coords"]:
            return sep.join(f"{k}={v}" for k, v in p["coords"].items())
        return "all learners" if p["point"] is None else f"point {p['point']}"

    def point_of_learner(self, i):
        row = self.row_of_learner.get(int(i))
        return None if row is None else int(self.point_of_row[row])

    def _check_manifest(self):
        m = self.manifest
        if not m:
            return
        rh = m.get("results_header")
        if isinstance(rh, str) and rh != ",".join(self.header):
            self.warnings.append("manifest.json's results_header differs from results.csv's header.")
        status = m.get("status")
        if status is not None and status != "complete":
            self.warnings.append(f"The sweep's status is '{status}': the rows below are the learners finished so far.")
        n = m.get("learners_in_shard", m.get("learners_total"))
        if isinstance(n, int) and n != len(self.df):
            self.warnings.append(f"results.csv has {len(self.df)} rows, the manifest expects {n} learners.")
        if os.path.isdir(os.path.join(self.dir, "snapshots")):
            k = len(os.listdir(os.path.join(self.dir, "snapshots")))
            if k:
                self.warnings.append(f"snapshots/ holds {k} in-flight snapshot files: `hybridlearn sweep --resume` "
                                     "finishes those batches.")

    # -- statistics -----------------------------------------------------------------------------
    def stats(self, p, col):
        """(mean, sd, n) of a column over the point's learners that did not fail."""
        rows = [i for i in p["rows"] if not self.failed[i]]
        v = self.values[col].iloc[rows].dropna() if rows else pd.Series([], dtype=float)
        n = len(v)
        mean = float(v.mean()) if n else math.nan
        sd = float(v.std(ddof=1)) if n > 1 else math.nan
        return mean, sd, n

    def point_param(self, n, key):
        pts = get(self.manifest, "config", "points")
        p = self.points[n]
        if isinstance(pts, list) and p["point"] is not None and 0 <= p["point"] < len(pts):
            v = get(pts[p["point"]], key)
            return v
        if isinstance(pts, list) and len(pts) == 1:
            return get(pts[0], key)
        return None


# ---------------------------------------------------------------------------------------------
# Formatting


def fmt(x):
    """4 significant digits; NaN (or None) as a dash."""
    if x is None:
        return DASH
    try:
        x = float(x)
    except (TypeError, ValueError):
        return html.escape(str(x))
    if math.isnan(x):
        return DASH
    if math.isinf(x):
        return "\u221e" if x > 0 else "-\u221e"
    if x == 0:
        return "0"
    a = abs(x)
    if 1e-3 <= a < 1e6:
        decimals = 3 - math.floor(math.log10(a))
        r = round(x, decimals)
        if r != 0 and abs(r) >= 10 ** (4 - decimals):  # rounding carried into the next digit
            decimals -= 1
        s = f"{round(x, decimals):.{max(decimals, 0)}f}"
        if "." in s:
            s = s.rstrip("0").rstrip(".")
        return s
    mant, exp = f"{x:.3e}".split("e")
    mant = mant.rstrip("0").rstrip(".")
    return f"{mant}e{int(exp)}"


def fmt_duration(seconds):
    if seconds is None or not math.isfinite(seconds):
        return DASH
    s = int(round(seconds))
    if s < 1:
        return "< 1 s"  # the manifest's times have whole seconds
    if s < 60:
        return f"{s} s"
    if s < 3600:
        return f"{s // 60} min {s % 60} s"
    return f"{s // 3600} h {s % 3600 // 60} min"


def parse_time(s):
    if not isinstance(s, str):
        return None
    try:
        return datetime.datetime.fromisoformat(s.replace("Z", "+00:00"))
    except ValueError:
        return None


def scalar(v):
    """A manifest value as text: dicts as k: v pairs, lists joined, None as a dash."""
    if v is None:
        return DASH
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, dict):
        return ", ".join(f"{k}: {scalar(x)}" for k, x in v.items()) or DASH
    if isinstance(v, list):
        return ", ".join(scalar(x) for x in v) or DASH
    return str(v)


def esc(s):
    return html.escape(str(s), quote=True)


def breakable(name):
    """A column name that may wrap after its underscores and dots."""
    return re.sub(r"([_.])", r"\1<wbr>", esc(name))


# ---------------------------------------------------------------------------------------------
# Figures


def png_data_uri(fig):
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100, bbox_inches="tight", metadata={"Software": None})
    plt.close(fig)
    return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode("ascii")


def main_rate_column(sweep):
    if MAIN_RATE in sweep.stat_cols:
        return MAIN_RATE
    rates = [c for c in sweep.stat_cols if "rate" in c]
    return rates[0] if rates else (sweep.stat_cols[0] if sweep.stat_cols else None)


def short_label(sweep, p):
    """A tick label: the coordinates without their section, one per line."""
    if not p["coords"]:
        return sweep.point_label(p)
    return "\n".join(f"{k.split('.', 1)[-1]}={v}" for k, v in p["coords"].items())


def figure_box(sweep):
    col = main_rate_column(sweep)
    n = len(sweep.points)
    fig, ax = plt.subplots(figsize=(min(3 + 1.1 * n, 12), 3.6))
    if col is None:
        ax.text(0.5, 0.5, "no values yet", ha="center", va="center", transform=ax.transAxes, color="#888")
        ax.set_axis_off()
        return png_data_uri(fig), "results.csv has no numeric values to plot."
    data = []
    for p in sweep.points:
        rows = [i for i in p["rows"] if not sweep.failed[i]]
        data.append(sweep.values[col].iloc[rows].dropna().to_numpy() if rows else np.array([]))
    pos = np.arange(1, n + 1)
    filled = [i for i, d in enumerate(data) if len(d)]
    if filled:
        ax.boxplot([data[i] for i in filled], positions=pos[filled], widths=0.5, showfliers=False,
                   medianprops={"color": "#c0392b"})
    rng = np.random.default_rng(0)
    for i, d in enumerate(data):
        if len(d):
            dots = d if len(d) <= 2000 else rng.choice(d, 2000, replace=False)  # the box has them all
            ax.plot(pos[i] + rng.uniform(-0.12, 0.12, len(dots)), dots, "o", ms=3.5, color="#2c6fbb", alpha=0.6)
            ax.plot(pos[i], d.mean(), "D", ms=6, color="#222", zorder=3)
        else:
            ax.text(pos[i], 0.5, "no values", ha="center", va="center", transform=ax.get_xaxis_transform(),
                    color="#888")
    ax.set_xticks(pos)
    ax.set_xticklabels([short_label(sweep, p) for p in sweep.points], fontsize=8.5,
                       rotation=30 if n > 8 else 0, ha="right" if n > 8 else "center")
    ax.set_xlim(0.4, n + 0.6)
    ax.set_ylabel(col)
    ax.grid(axis="y", alpha=0.3)
    ax.set_title(f"{col} per grid point", fontsize=10)
    caption = (f"{col} of each learner that did not fail (dots; at most 2000 drawn per point), its quartiles (box, median in red) and "
               "mean (black diamond), per grid point.")
    return png_data_uri(fig), caption


def read_evaluations(sweep):
    """A DataFrame (learner, hit, rate, final) of evaluation rates, or None when the sweep has none."""
    path = os.path.join(sweep.dir, "evaluations.csv")
    if os.path.isfile(path):
        header, rows = read_csv_strict(path)
        need = {"learner", "hit"}
        rate = "greedy_rate" if "greedy_rate" in header else ("rate" if "rate" in header else None)
        if not need <= set(header) or rate is None:
            raise ReportError(f"{path}: malformed: expected the columns learner, hit and greedy_rate")
        df = pd.DataFrame(rows, columns=header, dtype=object)
        out = pd.DataFrame({c: numeric(df[c]) for c in ("learner", "hit")})
        out["rate"] = numeric(df[rate])
        if out.isna().all().any() and len(df):
            raise ReportError(f"{path}: malformed: a column of learner, hit, {rate} is not numeric")
        out["final"] = numeric(df["final"]).fillna(0) if "final" in header else 0.0
        return out, "evaluations.csv"
    if "evaluation_rates" in sweep.header:
        rows = []
        for i in range(len(sweep.df)):
            every = sweep.point_param(sweep.point_of_learner(sweep.learner.iloc[i]) or 0, "learner.evaluate_every")
            try:
                every = float(every)
            except (TypeError, ValueError):
                every = 1.0
            vals = [v for v in re.split(r"[;\s]+", str(sweep.df["evaluation_rates"].iloc[i])) if v]
            for j, v in enumerate(vals):
                rows.append((sweep.learner.iloc[i], (j + 1) * every, float(v) if _is_number(v) else math.nan, 0.0))
        if rows:
            return pd.DataFrame(rows, columns=["learner", "hit", "rate", "final"]), "the evaluation_rates column"
    return None, None


def figure_evaluations(sweep):
    ev, source = read_evaluations(sweep)
    if ev is None or not len(ev):
        return None
    curves = []
    greedy = sweep.values.get(MAIN_RATE)
    for n, p in enumerate(sweep.points):
        ok = [i for i in p["rows"] if not sweep.failed[i]]
        e = ev[(ev["final"] == 0) & ev["learner"].isin(set(sweep.learner.iloc[ok].tolist()))]
        if not len(e):
            continue
        table = e.pivot_table(index="hit", columns="learner", values="rate", aggfunc="first").sort_index()
        for learner in table.columns:  # after its last evaluation a learner flies its final policy
            final = ev[(ev["final"] != 0) & (ev["learner"] == learner)]["rate"]
            if len(final):
                last = final.iloc[-1]
            else:
                row = sweep.row_of_learner.get(int(learner))
                last = greedy.iloc[row] if greedy is not None and row is not None else math.nan
            col = table[learner]
            after = col.index > col.last_valid_index()
            table.loc[after, learner] = last if not math.isnan(last) else col.loc[col.last_valid_index()]
        curves.append((n, table.mean(axis=1), table.std(axis=1, ddof=1), table.shape[1]))
    if not curves:
        return None
    fig, ax = plt.subplots(figsize=(8, 3.8))
    for n, mean, sd, _ in curves:
        line, = ax.plot(mean.index, mean.to_numpy(), lw=1.6, label=sweep.point_label(sweep.points[n]))
        ax.fill_between(mean.index, (mean - sd.fillna(0)).to_numpy(), (mean + sd.fillna(0)).to_numpy(),
                        color=line.get_color(), alpha=0.15, lw=0)
    target = sweep.point_param(curves[0][0], "learner.target_rate")
    try:
        if target is not None and float(target) != 0:
            ax.axhline(float(target), color="#555", ls=":", lw=1, label=f"target_rate {fmt(target)}")
    except ValueError:
        pass
    ax.set_xlabel("learning hits")
    ax.set_ylabel("greedy rate (evaluation)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="best")
    ax.set_title("Evaluation curves: mean \u00b1 sd over the learners of each grid point", fontsize=10)
    caption = (f"The frozen greedy policy's rate at each evaluation during learning ({source}), mean over the "
               "learners that did not fail (line) \u00b1 sd (band), per grid point; a learner that stopped "
               f"learning counts with its final greedy rate from then on.")
    return png_data_uri(fig), caption


def read_trace(path, warnings):
    """(hits, rate, window, what) of a learner trace's learning phase; None if unusable."""
    try:
        df = pd.read_csv(path, usecols=lambda c: c in ("hit", "t", "reward", "phase"), on_bad_lines="skip")
    except (OSError, ValueError, pd.errors.ParserError) as e:
        warnings.append(f"{path}: skipped, unreadable ({e}).")
        return None
    if not {"hit", "t", "reward"} <= set(df.columns):
        warnings.append(f"{path}: skipped, no hit, t and reward columns.")
        return None
    if "phase" in df.columns:
        df = df[df["phase"].astype(str) == "learn"]
    df = df.apply(pd.to_numeric, errors="coerce").dropna(subset=["hit", "t", "reward"])
    if len(df) < 4:
        return None
    return df


def trace_curve(df, reward_mode, rate_window):
    """The windowed reward rate of a trace's learning hits: sum of segment rewards / sum of their time."""
    w = int(max(10, min(rate_window or 2000, len(df) // 30)))
    hit = df["hit"].to_numpy()
    dt = np.diff(df["t"].to_numpy(), prepend=np.nan)  # hit k's reward is the segment ending at it
    reward = df["reward"].to_numpy()
    if reward_mode in ("mean", "integral"):
        integral = reward * dt if reward_mode == "mean" else reward
        num = pd.Series(integral[1:]).rolling(w, min_periods=w).sum().to_numpy()
        den = pd.Series(dt[1:]).rolling(w, min_periods=w).sum().to_numpy()
        with np.errstate(divide="ignore", invalid="ignore"):
            return hit[1:], num / den, w, "reward rate"
    return hit, pd.Series(reward).rolling(w, min_periods=w).mean().to_numpy(), w, "mean segment reward"


def figure_traces(sweep):
    tdir = os.path.join(sweep.dir, "traces")
    if not os.path.isdir(tdir):
        return None
    by_point = {}
    for name in sorted(os.listdir(tdir)):
        m = re.fullmatch(r"learner-(\d+)\.csv", name)
        if not m:
            continue
        n = sweep.point_of_learner(int(m.group(1)))
        if n is not None:
            by_point.setdefault(n, []).append((int(m.group(1)), os.path.join(tdir, name)))
    if not by_point:
        return None
    pts = sorted(by_point)
    ncol = min(len(pts), 3)
    nrow = math.ceil(len(pts) / ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(4.2 * ncol + 0.8, 3.2 * nrow), squeeze=False, sharey=True)
    windows, whats, drawn = set(), set(), 0
    greedy = sweep.values.get(MAIN_RATE)
    for k, n in enumerate(pts):
        ax = axes[k // ncol][k % ncol]
        mode = sweep.point_param(n, "learner.reward")
        try:
            rate_window = int(float(sweep.point_param(n, "learner.rate_window")))
        except (TypeError, ValueError):
            rate_window = None
        for learner, path in sorted(by_point[n])[:MAX_TRACES_PER_POINT]:
            df = read_trace(path, sweep.warnings)
            if df is None:
                continue
            hit, rate, w, what = trace_curve(df, mode, rate_window)
            line, = ax.plot(hit, rate, lw=1.2, label=f"learner {learner}")
            windows.add(w)
            whats.add(what)
            drawn += 1
            row = sweep.row_of_learner.get(learner)
            if greedy is not None and row is not None and not math.isnan(greedy.iloc[row]):
                ax.plot(hit[-1], greedy.iloc[row], "o", color=line.get_color(), ms=6, mec="#222")
        if len(by_point[n]) > MAX_TRACES_PER_POINT:
            sweep.warnings.append(f"{sweep.point_label(sweep.points[n])}: only the first {MAX_TRACES_PER_POINT} "
                                  f"of {len(by_point[n])} traces are drawn.")
        ax.set_title(sweep.point_label(sweep.points[n]), fontsize=9)
        ax.set_xlabel("learning hit")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7.5, loc="lower right")
    for k in range(len(pts), nrow * ncol):
        axes[k // ncol][k % ncol].set_axis_off()
    if not drawn:
        plt.close(fig)
        return None
    what = whats.pop() if len(whats) == 1 else "rate"
    for r in range(nrow):
        axes[r][0].set_ylabel(what)
    fig.suptitle("Learning curves of the traced learners", fontsize=10)
    wtxt = ", ".join(str(w) for w in sorted(windows))
    caption = (f"From traces/: the {what} over the last {wtxt} learning hits (segment rewards over their "
               f"time), per traced learner; the dot is its final {MAIN_RATE} (results.csv). "
               "Evaluation phases are left out.")
    return png_data_uri(fig), caption


# ---------------------------------------------------------------------------------------------
# The page

CSS = """
body{font:14px/1.45 system-ui,-apple-system,"Segoe UI",Roboto,"DejaVu Sans",sans-serif;color:#1d232a;
 margin:0;background:#f4f5f7}
main{max-width:1180px;margin:0 auto;padding:20px 24px 40px;background:#fff;min-height:100vh;box-sizing:border-box}
h1{font-size:22px;margin:0 0 2px} h2{font-size:17px;margin:28px 0 8px;border-bottom:1px solid #dde1e6;
 padding-bottom:4px}
.sub{color:#5b6570;margin:0 0 14px;font-size:12.5px}
dl.meta{display:grid;grid-template-columns:repeat(auto-fill,minmax(340px,1fr));gap:4px 22px;margin:0}
dl.meta div{display:flex;gap:8px;border-bottom:1px dotted #e3e6ea;padding:2px 0;min-width:0}
dl.meta dt{color:#5b6570;flex:0 0 132px} dl.meta dd{margin:0;overflow-wrap:anywhere;font-variant-numeric:tabular-nums}
.warn{background:#fff6e0;border:1px solid #f0d48a;border-radius:4px;padding:8px 12px;margin:14px 0}
.warn ul{margin:0;padding-left:18px}
.scroll{overflow-x:auto;border:1px solid #dde1e6;border-radius:4px}
table{border-collapse:collapse;font-variant-numeric:tabular-nums}
th,td{padding:4px 5px;border-bottom:1px solid #e8ebee;vertical-align:top}
th{background:#f0f2f5;font-weight:600;font-size:11.5px;text-align:right}
table.stats th.l,table.stats td.l,table.list th,table.list td{text-align:left}
table.stats td{text-align:right;white-space:nowrap;font-size:12.5px}
table.stats th:first-child,table.stats td:first-child{position:sticky;left:0;background:#f0f2f5;z-index:1}
table.stats td .sd{display:block;color:#6b7580;font-size:11.5px}
table.stats td:first-child{font-weight:600}
table.stats tr:nth-child(even) td,table.list tr:nth-child(even) td{background:#fafbfc}
td.bad{color:#b3261e;font-weight:600}
.n{color:#8a939c;font-size:11px}
table.list td.reason{font-family:ui-monospace,"DejaVu Sans Mono",monospace;font-size:12.5px}
.note{color:#5b6570;font-size:12.5px;margin:6px 0}
figure{margin:16px 0;text-align:center} figure img{max-width:100%;height:auto}
figcaption{color:#5b6570;font-size:12.5px;max-width:820px;margin:4px auto 0}
details{margin:8px 0} summary{cursor:pointer;color:#2c4f7c}
table.kv td{font-size:12.5px} table.kv td:first-child{color:#5b6570}
code{font-family:ui-monospace,"DejaVu Sans Mono",monospace;font-size:12.5px}
"""


def header_fields(sweep):
    m = sweep.manifest
    started, finished, updated = (parse_time(m.get(k)) for k in ("started", "finished", "updated"))
    wall = None
    if started and finished:
        wall = fmt_duration((finished - started).total_seconds())
    elif started and updated:
        wall = fmt_duration((updated - started).total_seconds()) + " so far"
    simd = m.get("simd_target")
    if m.get("simd"):  # its description, which names the target first
        simd = m["simd"] if simd is None or str(m["simd"]).startswith(str(simd)) else f"{simd} ({m['simd']})"
    shard = get(m, "shard")
    if isinstance(shard, dict) and "index" in shard and "count" in shard:
        shard = f"{shard['index']} of {shard['count']}"
    totals = m.get("totals") if isinstance(m.get("totals"), dict) else {}
    fields = [
        ("version", m.get("version")),
        ("git commit", m.get("git_commit")),
        ("SIMD target", simd),
        ("threads", m.get("threads")),
        ("batch", m.get("batch")),
        ("machine", m.get("machine")),
        ("wall time", wall),
        ("started", m.get("started")),
        ("finished", m.get("finished")),
        ("status", m.get("status")),
        ("config hash", m.get("config_hash")),
        ("config file", m.get("config_file")),
        ("shard", shard),
        ("base seed", get(m, "config", "seed")),
        ("trials", get(m, "config", "trials")),
        ("seeds", get(m, "config", "seeds")),
        ("learners", m.get("learners_total")),
        ("in this shard", m.get("learners_in_shard")),
    ]
    for k in ("done", "failed", "periodic", "resumed"):
        fields.append((f"learners {k}", totals.get(k)))
    for k, v in totals.items():  # any totals this code does not know
        if k not in ("done", "failed", "periodic", "resumed"):
            fields.append((k.replace("_", " "), v))
    fields.append(("rows in results.csv", len(sweep.df)))
    return fields


KNOWN_MANIFEST = {"version", "git_commit", "simd_target", "simd", "threads", "batch", "machine", "started",
                  "finished", "updated", "status", "config_hash", "config_file", "shard", "learners_total",
                  "learners_in_shard", "totals", "config", "results_header", "name"}


def section_points(sweep):
    out = ['<section id="points"><h2>Grid points</h2>']
    out.append('<p class="note">One row per grid point: mean over its learners that did not fail, '
               "\u00b1 the sample standard deviation below it; <span class=\"n\">n=k</span> where only k of "
               "them have a value.</p>")
    out.append('<div class="scroll"><table class="stats"><thead><tr>')
    out.append('<th class="l">point</th>')
    for c in sweep.coords:
        out.append(f'<th class="l">{breakable(c)}</th>')
    out.append("<th>learners</th><th>failed</th>")
    for c in sweep.stat_cols:
        out.append(f"<th>{breakable(c)}</th>")
    out.append("</tr></thead><tbody>")
    for p in sweep.points:
        rows = p["rows"]
        nfail = int(sweep.failed[rows].sum()) if len(rows) else 0
        nok = len(rows) - nfail
        out.append('<tr class="point">')
        out.append(f'<td class="l">{DASH if p["point"] is None else p["point"]}</td>')
        for c in sweep.coords:
            out.append(f'<td class="l">{esc(p["coords"][c])}</td>')
        out.append(f"<td>{len(rows)}</td>")
        bad = ' class="bad"' if nfail else ""
        out.append(f"<td{bad}>{nfail}</td>")
        for c in sweep.stat_cols:
            mean, sd, n = sweep.stats(p, c)
            note = f' <span class="n">n={n}</span>' if n and n < nok else ""
            out.append(f'<td title="{esc(c)}: {n} values">{fmt(mean)}{note}'
                       f'<span class="sd">\u00b1 {fmt(sd)}</span></td>')
        out.append("</tr>")
    out.append("</tbody></table></div>")
    if sweep.empty_cols:
        out.append(f'<p class="note">Columns with no value in any row: {esc(", ".join(sweep.empty_cols))}.</p>')
    if sweep.text_cols:
        out.append(f'<p class="note">Text columns not summarised: {esc(", ".join(sweep.text_cols))}.</p>')
    out.append("</section>")
    return "".join(out)


def section_failures(sweep):
    idx = np.nonzero(sweep.failed)[0]
    out = [f'<section id="failures"><h2>Failures ({len(idx)})</h2>']
    if not len(idx):
        out.append(f"<p>No learner failed ({len(sweep.df)} rows).</p></section>")
        return "".join(out)
    cols = [c for c in ("learner", "point", "trial", "seed") if c in sweep.header] + sweep.coords
    out.append('<div class="scroll"><table class="list"><thead><tr>')
    out.extend(f"<th>{breakable(c)}</th>" for c in cols)
    out.append(f"<th>{esc(sweep.failure_col or 'reason')}</th></tr></thead><tbody>")
    text = {c: sweep.df[c].tolist() for c in cols}
    reasons = sweep.df[sweep.failure_col].tolist() if sweep.failure_col else [""] * len(sweep.df)
    for i in idx:
        out.append("<tr>")
        out.extend(f"<td>{esc(text[c][i])}</td>" for c in cols)
        reason = reasons[i]
        out.append(f'<td class="reason">{esc(reason) if reason else DASH}</td></tr>')
    out.append("</tbody></table></div></section>")
    return "".join(out)


def section_figures(sweep):
    out = ['<section id="figures"><h2>Figures</h2>']
    for make in (figure_box, figure_evaluations, figure_traces):
        got = make(sweep)
        if got:
            uri, caption = got
            out.append(f'<figure><img src="{uri}" alt="{esc(caption)}"><figcaption>{esc(caption)}</figcaption>'
                       "</figure>")
    if not any(os.path.isdir(os.path.join(sweep.dir, d)) for d in ("traces",)) and \
            not os.path.isfile(os.path.join(sweep.dir, "evaluations.csv")) and "evaluation_rates" not in sweep.header:
        out.append('<p class="note">No learning curves: the sweep wrote no traces (<code>[output] traces</code>) '
                   "and no evaluation rates.</p>")
    out.append("</section>")
    return "".join(out)


def section_config(sweep):
    out = ['<section id="config"><h2>Configuration</h2>']
    pts = get(sweep.manifest, "config", "points")
    if isinstance(pts, list) and pts and all(isinstance(p, dict) for p in pts):
        keys = sorted(set().union(*pts))
        common = [k for k in keys if all(p.get(k) == pts[0].get(k) for p in pts)]
        varying = [k for k in keys if k not in common]
        out.append(f"<details><summary>{len(common)} keys common to all {len(pts)} grid points"
                   + (f"; varying: {esc(', '.join(varying))}" if varying else "") + "</summary>")
        out.append('<table class="kv">')
        out.extend(f"<tr><td>{esc(k)}</td><td>{esc(scalar(pts[0].get(k)))}</td></tr>" for k in common)
        out.append("</table></details>")
    else:
        out.append('<p class="note">The manifest lists no grid points.</p>')
    rest = {k: v for k, v in sweep.manifest.items() if k not in KNOWN_MANIFEST}
    cfg_rest = {f"config.{k}": v for k, v in (sweep.manifest.get("config") or {}).items()
                if k not in ("points", "coords", "seed", "trials", "seeds", "name")} \
        if isinstance(sweep.manifest.get("config"), dict) else {}
    rest.update(cfg_rest)
    if rest:
        out.append(f"<details><summary>Other manifest fields ({len(rest)})</summary><table class=\"kv\">")
        out.extend(f"<tr><td>{esc(k)}</td><td>{esc(scalar(v))}</td></tr>" for k, v in sorted(rest.items()))
        out.append("</table></details>")
    entries = []
    for name in sorted(os.listdir(sweep.dir)):
        path = os.path.join(sweep.dir, name)
        if os.path.isdir(path):
            entries.append(f"{name}/ ({len(os.listdir(path))} entries)")
        elif name != "report.html" and not name.endswith(".tmp"):
            entries.append(f"{name} ({os.path.getsize(path)} bytes)")
    out.append(f'<p class="note">In {esc(sweep.dir)}: {esc(", ".join(entries))}.</p>')
    out.append("</section>")
    return "".join(out)


def render(sweep):
    name = sweep.manifest.get("name") or get(sweep.manifest, "config", "name") or os.path.basename(
        os.path.abspath(sweep.dir))
    figures = section_figures(sweep)  # first: drawing may add warnings
    parts = ["<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
             '<meta name="viewport" content="width=device-width, initial-scale=1">',
             f"<title>Sweep report: {esc(name)}</title><style>{CSS}</style></head><body><main>",
             f"<header><h1>Sweep {esc(name)}</h1>",
             f'<p class="sub">{esc(os.path.abspath(sweep.dir))} \u00b7 report written '
             f'{datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")} by scripts/report</p>',
             '<dl class="meta">']
    for label, value in header_fields(sweep):
        parts.append(f"<div><dt>{esc(label)}</dt><dd>{esc(scalar(value))}</dd></div>")
    parts.append("</dl></header>")
    if sweep.warnings:
        parts.append('<div class="warn"><ul>' + "".join(f"<li>{esc(w)}</li>" for w in sweep.warnings)
                     + "</ul></div>")
    parts += [section_points(sweep), section_failures(sweep), figures, section_config(sweep),
              "</main></body></html>\n"]
    return "\n".join(parts)


def write_report(directory, out=None):
    """Write the report of a sweep directory; returns the path written. Raises ReportError on bad input."""
    sweep = Sweep(directory)
    page = render(sweep)
    out = out or os.path.join(directory, "report.html")
    tmp = out + ".tmp"
    try:
        with open(tmp, "w", encoding="utf-8") as f:
            f.write(page)
        os.replace(tmp, out)
    except OSError as e:
        raise ReportError(f"{out}: cannot write: {e.strerror}") from None
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(prog="report", description="Write a self-contained HTML report of a sweep "
                                 "output directory (docs/sweeps.md, \"Report page\").")
    ap.add_argument("dir", help="the sweep's output directory (results.csv, manifest.json, traces/)")
    ap.add_argument("--out", help="the page to write (default: DIR/report.html)")
    a = ap.parse_args(argv)
    try:
        path = write_report(a.dir, a.out)
    except ReportError as e:
        print(f"report: error: {e}", file=sys.stderr)
        return 2
    print(f"report: {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
