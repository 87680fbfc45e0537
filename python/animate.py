"""Animate a learned policy's flight: `hybridlearn train --policy P.json` + `hybridlearn simulate --policy P.json`.

Pure Python (numpy, pandas, matplotlib, Pillow; Debian's python3-* packages); it does not import
the compiled `hybridlearn` module, so it can be imported by path from a source tree:

    import importlib.util
    spec = importlib.util.spec_from_file_location("animate", "python/animate.py")
    animate = importlib.util.module_from_spec(spec); spec.loader.exec_module(animate)

    policy = animate.read_policy("p.json", learner=0)
    frames = animate.read_frames(subprocess.run([cli, "simulate", "--policy", "p.json"],
                                                capture_output=True, text=True, check=True).stdout)
    anim = animate.animate(policy, frames)      # in Jupyter the returned object displays itself
    animate.save(anim, "flight.gif")            # .gif (Pillow) or .mp4 (needs ffmpeg)

Inputs (issue 24):

* the policy file, {"format": "hybridlearn-policy", "version": 1, "learners": [...]}, each learner
  with "system", "settings" (every resolved key), "eta", "k", "n_internal", "n_input", "centre",
  "normals", "offsets", "controllers", "q", "greedy"; boundary i is the hyperplane
  normals[i] . (x_I - centre) = offsets[i], the state staying on the side <= offsets[i];
* the frames CSV, `frame,t,segment,boundary,controller,x_I1..x_In,x_E1..x_Em,r`, one row per frame
  at a fixed frame rate (t = frame / fps).

What is drawn, per system:

* serpent: the body as a polyline through the joints J_0..J_N (kernels/serpent.hpp: head at (x, y),
  link i along phi_i = pi + sum_{j<=i} theta_j, J_i = J_{i-1} + l e(phi_i), l = settings
  "system.length", default 1), the head marked, the head's path and the centre of mass's path
  (equal masses at the link centres) as trails; the camera follows the body (by default in pages:
  a still view that jumps ahead when the body would leave it; camera_centres), aspect equal;
* scooter: the box body with its two appendages, both tips on the ground, the body pitched by the
  exact pitch phi(theta_f, theta_b) of systems/src/scooter.cpp (solved here by the same Newton
  iteration), and the body position x_E over time in a second panel. The geometry comes from the
  settings keys `scooter.<field>` or `system.<field>` when present (front_mount, back_mount,
  mount_depth, front_length, back_length), else ScooterParams' defaults; the box's height is not
  part of the model (only its hinges are) and is drawn as 6 cm, cosmetic; the ground is hatched
  every 2 cm and the camera follows the body as the serpent's does;
* brockett: the phase portrait in the (x_I1, x_I2) plane, the box [-1, 1]^2, the boundaries as
  lines, the trajectory so far and the current point; x_E over time in a second panel;
* any other system (a custom one): x_I and x_E against time.

The title carries the time, the segment, the boundary it started from and the controller flown.
"""
from __future__ import annotations

import io
import json
import math
import os
import shutil

import numpy as np

# pandas and matplotlib are imported where they are first needed, so that reading a policy (and
# scripts/animate's refusal of bad input) does not pay for them.

FORMAT = "hybridlearn-policy"
VERSION = 1
LEADING_COLUMNS = ("frame", "t", "segment", "boundary", "controller")
POLICY_KEYS = ("system", "eta", "k", "n_internal", "n_input", "centre", "normals", "offsets", "controllers",
               "greedy")
EXTERNAL_DIMENSION = {"brockett": 1, "serpent": 4, "scooter": 1}

# ScooterParams' defaults (systems/include/hybridlearn/systems/scooter.hpp) [m].
SCOOTER_DEFAULTS = {"front_mount": 0.12, "back_mount": 0.10, "mount_depth": 0.02, "front_length": 0.04,
                    "back_length": 0.05}
SCOOTER_BOX_HEIGHT = 0.06  # cosmetic: the model has hinges, not a box [m]
BROCKETT_BOX = (-1.0, 1.0)
MAX_PLAYBACK_S = 20.0  # the default playback rate is real time, sped up if a loop would last longer


# --------------------------------------------------------------------------------------------
# Reading


def read_policy(path, learner=0):
    """The learner whose "learner" field is `learner` (if no entry has that field: the learner-th
    entry) from a policy file, as a dict; the arrays as numpy arrays ("controllers" k x n_input,
    "normals" eta x n_I, "q" (eta+1) x k, "greedy" ints). Raises ValueError naming the file."""
    path = os.fspath(path)
    try:
        with open(path, encoding="utf-8") as f:
            doc = json.load(f)
    except OSError as e:
        raise ValueError(f"{path}: cannot read the policy file: {e.strerror or e}") from None
    except json.JSONDecodeError as e:
        raise ValueError(f"{path}: not JSON: {e}") from None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise ValueError(f'{path}: not a policy file (expected "format": "{FORMAT}")')
    if doc.get("version") != VERSION:
        raise ValueError(f"{path}: policy file version {doc.get('version')!r}, this reader knows {VERSION}")
    learners = doc.get("learners")
    if not isinstance(learners, list) or not learners:
        raise ValueError(f"{path}: the policy file has no learners")
    if not isinstance(learner, (int, np.integer)) or isinstance(learner, bool):
        raise ValueError(f"{path}: learner must be an integer, got {learner!r}")
    tagged = [entry for entry in learners if isinstance(entry, dict) and "learner" in entry]
    if tagged:
        found = [entry for entry in tagged if entry["learner"] == learner]
        if not found:
            have = ", ".join(str(entry["learner"]) for entry in tagged)
            raise ValueError(f"{path}: no learner {learner} (the file has learners {have})")
        entry = found[0]
    elif 0 <= learner < len(learners):
        entry = learners[learner]
    else:
        raise ValueError(f"{path}: no learner {learner} (the file has {len(learners)})")
    missing = [key for key in POLICY_KEYS if key not in entry]
    if missing:
        raise ValueError(f"{path}: learner {learner} lacks {', '.join(missing)}")
    policy = dict(entry)
    policy["settings"] = dict(entry.get("settings") or {})
    try:
        policy["centre"] = np.asarray(entry["centre"], dtype=float).reshape(-1)
        policy["normals"] = np.asarray(entry["normals"], dtype=float).reshape(int(entry["eta"]), -1)
        policy["offsets"] = np.asarray(entry["offsets"], dtype=float).reshape(-1)
        policy["controllers"] = np.asarray(entry["controllers"], dtype=float).reshape(int(entry["k"]), -1)
        policy["greedy"] = np.asarray(entry["greedy"], dtype=int).reshape(-1)
        if "q" in entry:
            policy["q"] = np.asarray(entry["q"], dtype=float)
    except (TypeError, ValueError) as e:
        raise ValueError(f"{path}: learner {learner}: malformed arrays: {e}") from None
    n_i = int(entry["n_internal"])
    if policy["centre"].size != n_i or policy["normals"].shape[1] != n_i:
        raise ValueError(f"{path}: learner {learner}: centre/normals do not have n_internal = {n_i} columns")
    if policy["offsets"].size != int(entry["eta"]):
        raise ValueError(f"{path}: learner {learner}: {policy['offsets'].size} offsets for eta = {entry['eta']}")
    policy["source"] = path
    return policy


def read_frames(csv_path_or_text, name=None):
    """The frames CSV (a path, or the text itself, as `hybridlearn simulate --policy` prints it) as
    a DataFrame; raises ValueError (naming the file, or `name`) when the header is not
    frame,t,segment,boundary,controller,x_I1..x_In,x_E1..x_Em,r, a value is not a finite number or
    there are no rows."""
    import pandas as pd

    src = csv_path_or_text
    if isinstance(src, bytes):
        src = src.decode()
    is_text = isinstance(src, str) and ("\n" in src or src.startswith("frame,"))
    if name is None:
        name = "frames" if is_text else os.fspath(src)
    try:
        df = pd.read_csv(io.StringIO(src) if is_text else os.fspath(src))
    except OSError as e:
        raise ValueError(f"{name}: cannot read the frames file: {e.strerror or e}") from None
    except (pd.errors.EmptyDataError, pd.errors.ParserError, UnicodeDecodeError) as e:
        raise ValueError(f"{name}: not a frames CSV: {e}") from None
    cols = list(df.columns)
    n_i, n_e = len(internal_columns(df)), len(external_columns(df))
    expected = list(LEADING_COLUMNS) + [f"x_I{i}" for i in range(1, n_i + 1)] + \
        [f"x_E{i}" for i in range(1, n_e + 1)] + ["r"]
    if cols != expected or n_i == 0:
        header = ",".join(map(str, cols))
        header = header if len(header) <= 100 else header[:100] + "..."
        raise ValueError(f"{name}: header {header!r} is not frame,t,segment,boundary,controller,"
                         "x_I1..x_In,x_E1..x_Em,r")
    if df.empty:
        raise ValueError(f"{name}: no frames")
    try:
        finite = np.isfinite(df.to_numpy(dtype=float)).all()
    except (TypeError, ValueError):
        finite = False
    if not finite:
        raise ValueError(f"{name}: a value is not a finite number")
    return df


def internal_columns(frames):
    return [c for c in frames.columns if c.startswith("x_I")]


def external_columns(frames):
    return [c for c in frames.columns if c.startswith("x_E")]


# --------------------------------------------------------------------------------------------
# Geometry


def serpent_joints(theta, x, y, length=1.0):
    """Joints J_0..J_N of the serpent, an (N+1) x 2 array: J_0 = (x, y) the head, link i along
    phi_i = pi + sum_{j<=i} theta_j, J_i = J_{i-1} + l_i e(phi_i) (kernels/serpent.hpp). `length`
    is one link length or N of them. theta = 0 gives a straight body along -x."""
    theta = np.asarray(theta, dtype=float).reshape(-1)
    lengths = np.broadcast_to(np.asarray(length, dtype=float), theta.shape)
    phi = math.pi + np.cumsum(theta)
    steps = lengths[:, None] * np.stack([np.cos(phi), np.sin(phi)], axis=1)
    return np.vstack([[x, y], np.array([x, y]) + np.cumsum(steps, axis=0)])


def scooter_geometry(settings=None):
    """The scooter's geometry [m]: settings keys scooter.<field> or system.<field> where present,
    else ScooterParams' defaults."""
    settings = settings or {}
    geometry = {}
    for field, default in SCOOTER_DEFAULTS.items():
        value = settings.get(f"scooter.{field}", settings.get(f"system.{field}", default))
        geometry[field] = float(value)
    return geometry


def scooter_pitch(theta_f, theta_b, geometry=None):
    """Body pitch phi (nose up > 0) with both tips on the ground: the root of
    E(phi) = L sin phi - l_f sin(theta_f - phi) + l_b sin(theta_b + phi), L = front_mount + back_mount,
    by Newton from the linearised root (systems/src/scooter.cpp, solve_pitch)."""
    g = geometry or SCOOTER_DEFAULTS
    span, lf, lb = g["front_mount"] + g["back_mount"], g["front_length"], g["back_length"]
    phi = (lf * math.sin(theta_f) - lb * math.sin(theta_b)) / (span + lf * math.cos(theta_f) + lb * math.cos(theta_b))
    for _ in range(30):
        e = span * math.sin(phi) - lf * math.sin(theta_f - phi) + lb * math.sin(theta_b + phi)
        de = span * math.cos(phi) + lf * math.cos(theta_f - phi) + lb * math.cos(theta_b + phi)
        step = e / de
        phi -= step
        if abs(step) <= 1e-15:
            break
    return phi


def scooter_pose(theta_f, theta_b, x, geometry=None):
    """The scooter drawn in the ground frame (ground at height 0, x the centre of mass): a dict with
    "phi", "com", "body" (the box's 4 corners, 4 x 2), "hinges" and "tips" (2 x 2, front then back).
    The body frame has its origin at the centre of mass; hinges at (front_mount, -mount_depth) and
    (-back_mount, -mount_depth); front tip at hinge_f + l_f (cos theta_f, -sin theta_f), back tip at
    hinge_b + l_b (-cos theta_b, -sin theta_b); the body turned by phi and lifted so the tips touch."""
    g = geometry or SCOOTER_DEFAULTS
    phi = scooter_pitch(theta_f, theta_b, g)
    af, ab, h = g["front_mount"], g["back_mount"], g["mount_depth"]
    body = np.array([[af, -h], [af, -h + SCOOTER_BOX_HEIGHT], [-ab, -h + SCOOTER_BOX_HEIGHT], [-ab, -h]])
    hinges = np.array([[af, -h], [-ab, -h]])
    tips = hinges + np.array([[g["front_length"] * math.cos(theta_f), -g["front_length"] * math.sin(theta_f)],
                              [-g["back_length"] * math.cos(theta_b), -g["back_length"] * math.sin(theta_b)]])
    rot = np.array([[math.cos(phi), -math.sin(phi)], [math.sin(phi), math.cos(phi)]])

    def place(p):
        return p @ rot.T

    lift = -place(tips)[0, 1]  # the front tip's depth below the centre of mass (the back's is equal)
    shift = np.array([x, lift])
    return {"phi": phi, "com": shift, "body": place(body) + shift, "hinges": place(hinges) + shift,
            "tips": place(tips) + shift}


def boundary_segment(normal, offset, centre, reach=10.0):
    """Two points on the line normal . (p - centre) = offset (2-D), `reach` either side of its
    point nearest the centre."""
    n = np.asarray(normal, dtype=float)
    c = np.asarray(centre, dtype=float)
    nn = float(n @ n)
    p0 = c + offset * n / nn
    d = np.array([-n[1], n[0]]) / math.sqrt(nn)
    return np.array([p0 - reach * d, p0 + reach * d])


# --------------------------------------------------------------------------------------------
# Animation


_ANIMATION = None


def _animation_class():
    """The Animation class, made on first use (it subclasses matplotlib's FuncAnimation)."""
    global _ANIMATION
    if _ANIMATION is not None:
        return _ANIMATION
    from matplotlib.animation import FuncAnimation

    class Animation(FuncAnimation):
        """A FuncAnimation that displays itself in Jupyter (`_repr_html_` is `to_jshtml()`), with
        `fps` (the default playback rate: real time, sped up so that a loop lasts at most 20 s; in
        [1, 30]), `rows` (the frame table's row of each animation frame), `frames_table` (the
        DataFrame), `policy` and `artists` (the drawn artists by name, for inspection and tests).
        `draw_frame(i)` draws animation frame i and returns the figure."""

        def __init__(self, fig, update, rows, frames_table, fps, policy, artists):
            self.rows = np.asarray(rows)
            self.frames_table = frames_table
            self.fps = fps
            self.policy = policy
            self.artists = artists
            self._update = update
            super().__init__(fig, update, frames=len(self.rows), interval=1000.0 / fps, repeat=True,
                             cache_frame_data=False)
            # The caller holds this object (it is returned, not shown by pyplot): no "deleted without
            # rendering" warning when only a frame was saved.
            self._draw_was_started = True

        def draw_frame(self, i):
            """Draw animation frame i (0-based) into the figure and return the figure."""
            self._update(i)
            return self._fig

        def _repr_html_(self):
            return self.to_jshtml()

    _ANIMATION = Animation
    return Animation


def __getattr__(name):
    """animate.Animation and animate.FuncAnimation, without importing matplotlib up front."""
    if name == "Animation":
        return _animation_class()
    if name == "FuncAnimation":
        from matplotlib.animation import FuncAnimation

        return FuncAnimation
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def _frame_rate(frames):
    t = frames["t"].to_numpy(dtype=float)
    if len(t) > 1 and t[-1] > t[0]:
        return (len(t) - 1) / (t[-1] - t[0])
    return 10.0


def _status(row):
    return (f"t = {row.t:.2f}, segment {int(row.segment)} from boundary {int(row.boundary)}, "
            f"controller {int(row.controller)}")


def _rate(policy, scale=1.0, unit=""):
    rate = policy.get("greedy_rate")
    if isinstance(rate, (int, float)) and not isinstance(rate, bool) and math.isfinite(rate):
        return f", greedy rate {scale * rate:.3g}{unit}"
    return ""


def _figure(width, height, dpi, policy, heading, **subplots):
    """A figure with room at the top for a two-line title: the static heading, then the frame's
    status (set by `status(row, extra)`)."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), dpi=dpi)
    fig.subplots_adjust(top=0.84, bottom=0.13, left=0.08, right=0.98, **subplots)
    learner = policy.get("learner")
    heading = heading + ("" if learner is None else f", learner {learner}")
    title = fig.suptitle(heading, fontsize="medium", y=0.99, va="top")

    def status(row, extra=""):
        title.set_text(f"{heading}\n{_status(row)}{extra}")

    return fig, status


def animate(policy, frames, trail=True, max_frames=300, dpi=72, camera="page"):
    """The animation of `frames` (read_frames, or the CSV text/path) flown by `policy`
    (read_policy), at most `max_frames` frames (subsampled evenly, first and last kept), drawn at
    `dpi` (the figures are about 6 x 5 and 9 x 4 inches). Returns an Animation (a matplotlib
    FuncAnimation that displays itself in Jupyter). Raises ValueError when the frames do not fit
    the policy.

    trail: True draws the path so far (the serpent's head and centre of mass, Brockett's x_I, x_E
    over time), False none; for the serpent a number draws the head's path over that many
    simulated seconds only (the centre of mass's path stays whole).
    camera (serpent and scooter): "page" (default) keeps the view still and jumps it ahead when
    the body would leave it, "follow" recentres it on the body every frame (smooth, but a GIF
    several times larger: every pixel changes), "fixed" shows the whole flight (camera_centres)."""
    import pandas as pd
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    if not isinstance(frames, pd.DataFrame):
        frames = read_frames(frames)
    system = policy["system"]
    n_i = len(internal_columns(frames))
    if n_i != int(policy["n_internal"]):
        raise ValueError(f"frames have {n_i} internal columns, the policy's {system} has n_internal = "
                         f"{policy['n_internal']}")
    n_e = len(external_columns(frames))
    if system in EXTERNAL_DIMENSION and n_e != EXTERNAL_DIMENSION[system]:
        raise ValueError(f"frames have {n_e} external columns, {system} has {EXTERNAL_DIMENSION[system]}")
    if int(max_frames) < 1:
        raise ValueError(f"max_frames must be >= 1, got {max_frames}")
    n = len(frames)
    rows = np.unique(np.linspace(0, n - 1, min(n, int(max_frames))).round().astype(int))
    step = (n - 1) / max(len(rows) - 1, 1)
    # Real time, unless that would play longer than MAX_PLAYBACK_S: then sped up to last that long.
    fps = _frame_rate(frames) / max(step, 1.0)
    fps = float(min(30.0, max(1.0, fps, len(rows) / MAX_PLAYBACK_S)))
    drawer = {"serpent": _serpent, "scooter": _scooter, "brockett": _brockett}.get(system, _generic)
    if camera not in ("follow", "page", "fixed"):
        raise ValueError(f"camera must be follow, page or fixed, got {camera!r}")
    fig, update, artists = drawer(policy, frames, rows, trail, dpi, camera)
    FigureCanvasAgg(fig)
    anim = _animation_class()(fig, update, rows, frames, fps, policy, artists)
    update(0)
    return anim


def _xi(frames):
    return frames[internal_columns(frames)].to_numpy(dtype=float)


def _xe(frames):
    return frames[external_columns(frames)].to_numpy(dtype=float)


def serpent_body(theta, xe, length=1.0):
    """Every frame's joints (frames x (N+1) x 2, serpent_joints vectorised) and centre of mass
    (frames x 2; equal masses at the link centres) from the frames' theta (frames x N) and x_E."""
    theta = np.asarray(theta, dtype=float)
    lengths = np.broadcast_to(np.asarray(length, dtype=float), theta.shape[1:])
    phi = math.pi + np.cumsum(theta, axis=1)
    steps = lengths[None, :, None] * np.stack([np.cos(phi), np.sin(phi)], axis=2)
    head = np.asarray(xe, dtype=float)[:, None, :2]
    joints = np.concatenate([head, head + np.cumsum(steps, axis=1)], axis=1)
    com = 0.5 * (joints[:, :-1] + joints[:, 1:]).mean(axis=1)
    return joints, com


def camera_centres(com, reach, camera="page"):
    """Each frame's view centre (frames x 2) and the view's half-widths (2) for a body whose points
    lie within `reach` (x, y) of a point `com` (frames x 2) that moves with it.
    "follow": on the centre of mass, at a zoom that fits every frame's body.
    "page": along each axis, one view over the whole flight if that is at most 1.6 times the
    follow view, else a view 1.6 times as wide that stays put while the body is inside it and jumps
    ahead, putting the body on its trailing side, when the body would leave it: between jumps only
    the body moves, so a GIF is several times smaller than with "follow".
    "fixed": one view over the whole flight."""
    com = np.asarray(com, dtype=float)
    reach = np.asarray(reach, dtype=float)
    if camera == "follow":
        return com.copy(), reach.copy()
    lo, hi = (com - reach).min(axis=0), (com + reach).max(axis=0)
    whole = np.broadcast_to((lo + hi) / 2, com.shape).copy()
    if camera == "fixed":
        return whole, (hi - lo) / 2
    if camera != "page":
        raise ValueError(f"camera must be follow, page or fixed, got {camera!r}")
    half = np.minimum(1.6 * reach, (hi - lo) / 2)
    paged = (hi - lo) / 2 > half
    room = half - reach  # how far the centre of mass may stray from the view's centre
    centres = whole
    # The first view, like every jump, puts the body on the trailing side of the overall motion.
    c = com[0] + 0.8 * room * np.sign(com[-1] - com[0])
    for i, p in enumerate(com):
        out = paged & (np.abs(p - c) > room)
        c = np.where(out, p + 0.8 * room * np.sign(p - c), c)
        centres[i] = np.where(paged, c, whole[i])
    return centres, half


def _serpent(policy, frames, rows, trail, dpi, camera="page"):
    settings = policy.get("settings", {})
    length = float(settings.get("system.length", 1.0))
    theta, xe = _xi(frames), _xe(frames)
    n_links = theta.shape[1]
    joints, com = serpent_body(theta, xe, length)
    # The camera tracks the point `shift` from the centre of mass about which every frame's body
    # spans at most `reach`: the middle of the range of the joints' offsets from it.
    offsets = joints - com[:, None, :]
    lo, hi = offsets.min(axis=(0, 1)), offsets.max(axis=(0, 1))
    shift, reach = (lo + hi) / 2, (hi - lo) / 2 + 0.6 * length
    centres, (hx, hy) = camera_centres(com + shift, reach, camera)
    hx, hy = float(hx), max(float(hy), 0.45 * float(hx))  # a view no flatter than 1 : 0.45
    axes_w = 5.4
    axes_h = axes_w * hy / hx
    margins = {"left": 0.8, "right": 0.15, "bottom": 0.5, "top": 0.6}
    width, height = axes_w + margins["left"] + margins["right"], axes_h + margins["bottom"] + margins["top"]
    fig, status = _figure(width, height, dpi, policy, f"{n_links}-link serpent{_rate(policy)}")
    fig.subplots_adjust(left=margins["left"] / width, right=1 - margins["right"] / width,
                        bottom=margins["bottom"] / height, top=1 - margins["top"] / height)
    ax = fig.add_subplot()
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.grid(True, color="0.85")
    (com_line,) = ax.plot([], [], color="0.55", lw=1.0, ls="--", label="centre of mass")
    (path_line,) = ax.plot([], [], color="tab:orange", lw=1.0, alpha=0.8, label="head's path")
    (body_line,) = ax.plot([], [], "-o", color="tab:blue", lw=2.5, ms=3.5, label="body (joints)")
    (head_dot,) = ax.plot([], [], "o", color="tab:red", ms=7, label="head")
    ax.legend(loc="upper right", fontsize="x-small", ncol=2)
    t = frames["t"].to_numpy(dtype=float)
    span = None if trail is True else float(trail) if trail else 0.0

    def update(i):
        r = int(rows[i])
        body_line.set_data(joints[r, :, 0], joints[r, :, 1])
        head_dot.set_data([joints[r, 0, 0]], [joints[r, 0, 1]])
        if span != 0.0:
            start = 0 if span is None else int(np.searchsorted(t, t[r] - span))
            path_line.set_data(xe[start: r + 1, 0], xe[start: r + 1, 1])
            com_line.set_data(com[: r + 1, 0], com[: r + 1, 1])
        cx, cy = centres[r]
        ax.set_xlim(cx - hx, cx + hx)
        ax.set_ylim(cy - hy, cy + hy)
        status(frames.iloc[r], f", head at x = {xe[r, 0]:.2f}")
        return [body_line, head_dot, path_line, com_line]

    return fig, update, {"body": body_line, "head": head_dot, "path": path_line, "com": com_line}


def _time_panel(ax, frames, values, label, trail=True):
    t = frames["t"].to_numpy(dtype=float)
    ax.set_xlabel("t")
    ax.set_ylabel(label)
    ax.grid(True, color="0.85")
    ax.set_xlim(t[0], t[-1] if t[-1] > t[0] else t[0] + 1.0)
    lo, hi = float(values.min()), float(values.max())
    pad = 0.05 * (hi - lo) if hi > lo else 1.0
    ax.set_ylim(lo - pad, hi + pad)
    (line,) = ax.plot([], [], color="tab:blue", lw=1.5)
    (dot,) = ax.plot([], [], "o", color="tab:red", ms=5)

    def update(r):
        start = 0 if trail else r
        line.set_data(t[start: r + 1], values[start: r + 1])
        dot.set_data([t[r]], [values[r]])

    return update, line


def _scooter(policy, frames, rows, trail, dpi, camera="page"):
    from matplotlib.collections import LineCollection

    geometry = scooter_geometry(policy.get("settings"))
    theta, xe = _xi(frames), _xe(frames)
    reach = max(geometry["front_mount"] + geometry["front_length"], geometry["back_mount"] + geometry["back_length"])
    centres, (half, _) = camera_centres(np.column_stack([xe[:, 0], np.zeros(len(xe))]), [1.3 * reach, 1.0], camera)
    centres = centres[:, 0]
    direction = policy.get("settings", {}).get("system.direction", "")
    fig, status = _figure(9.0, 3.8, dpi, policy, f"scooter {direction}{_rate(policy, 100, ' cm/s')}".replace("  ", " "),
                          wspace=0.25)
    grid = fig.add_gridspec(1, 2, width_ratios=[3, 2])
    ax = fig.add_subplot(grid[0])
    ax2 = fig.add_subplot(grid[1])
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("x [cm]")
    ax.set_ylabel("height [cm]")
    ax.set_ylim(-2.0, 100 * (SCOOTER_BOX_HEIGHT + 0.08))
    # The ground, hatched every 2 cm fixed in the world so that the camera's motion shows, and the start.
    x_lo, x_hi = float(xe[:, 0].min()) - 2 * half, float(xe[:, 0].max()) + 2 * half
    ax.axhline(0.0, color="0.3", lw=2)
    hatch = [[(100 * tx, 0.0), (100 * tx - 0.8, -0.8)] for tx in np.arange(math.floor(x_lo / 0.02) * 0.02, x_hi, 0.02)]
    ax.add_collection(LineCollection(hatch, colors="0.5", linewidths=0.8))
    ax.axvline(100 * xe[0, 0], color="0.6", lw=0.8, ls="--", label="start")
    (body,) = ax.fill(np.zeros(4), np.zeros(4), facecolor="burlywood", edgecolor="saddlebrown", lw=1.5)
    (front,) = ax.plot([], [], color="tab:red", lw=3, solid_capstyle="round", label="front appendage")
    (back,) = ax.plot([], [], color="tab:blue", lw=3, solid_capstyle="round", label="back appendage")
    (com,) = ax.plot([], [], "k+", ms=8)
    ax.legend(loc="upper right", fontsize="x-small", ncol=3)
    time_update, x_line = _time_panel(ax2, frames, 100.0 * xe[:, 0], "x_E [cm]", trail)

    def update(i):
        r = int(rows[i])
        pose = scooter_pose(theta[r, 0], theta[r, 1], xe[r, 0], geometry)
        body.set_xy(100 * pose["body"])
        for line, j in ((front, 0), (back, 1)):
            line.set_data(100 * np.array([pose["hinges"][j, 0], pose["tips"][j, 0]]),
                          100 * np.array([pose["hinges"][j, 1], pose["tips"][j, 1]]))
        com.set_data([100 * pose["com"][0]], [100 * pose["com"][1]])
        ax.set_xlim(100 * (centres[r] - half), 100 * (centres[r] + half))
        time_update(r)
        status(frames.iloc[r], f", x = {100 * xe[r, 0]:.2f} cm\ntheta = ({theta[r, 0]:.2f}, {theta[r, 1]:.2f}) rad, "
               f"pitch {math.degrees(pose['phi']):.1f} deg")
        return [body, front, back, com]

    fig.subplots_adjust(top=0.80)
    return fig, update, {"body": body, "front": front, "back": back, "x_E": x_line}


def _brockett(policy, frames, rows, trail, dpi, camera="page"):
    xi, xe = _xi(frames), _xe(frames)
    fig, status = _figure(9.0, 4.2, dpi, policy,
                          f"Brockett's integrator, eta = {policy['eta']}, k = {policy['k']}{_rate(policy)}",
                          wspace=0.3)
    ax = fig.add_subplot(1, 2, 1)
    ax2 = fig.add_subplot(1, 2, 2)
    lo, hi = BROCKETT_BOX
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlim(lo - 0.1, hi + 0.1)
    ax.set_ylim(lo - 0.1, hi + 0.1)
    ax.set_xlabel("x_I1")
    ax.set_ylabel("x_I2")
    ax.plot([lo, hi, hi, lo, lo], [lo, lo, hi, hi, lo], color="0.4", lw=1)
    centre = policy["centre"]
    for i, (normal, offset) in enumerate(zip(policy["normals"], policy["offsets"]), start=1):
        seg = boundary_segment(normal, offset, centre)
        ax.plot(seg[:, 0], seg[:, 1], color="tab:green", lw=1, alpha=0.8, label="boundaries" if i == 1 else None)
        foot = centre + offset * np.asarray(normal) / float(np.dot(normal, normal))
        ax.annotate(str(i), foot, xytext=(3, 3), textcoords="offset points", fontsize="x-small", color="tab:green")
    (path,) = ax.plot([], [], color="tab:blue", lw=1.2, label="trajectory")
    (dot,) = ax.plot([], [], "o", color="tab:red", ms=6)
    ax.legend(loc="lower right", fontsize="x-small")
    time_update, x_line = _time_panel(ax2, frames, xe[:, 0], "x_E (swept area)", trail)

    def update(i):
        r = int(rows[i])
        start = 0 if trail else r
        path.set_data(xi[start: r + 1, 0], xi[start: r + 1, 1])
        dot.set_data([xi[r, 0]], [xi[r, 1]])
        time_update(r)
        status(frames.iloc[r], f", x_I = ({xi[r, 0]:.2f}, {xi[r, 1]:.2f})")
        return [path, dot]

    return fig, update, {"path": path, "point": dot, "x_E": x_line}


def _generic(policy, frames, rows, trail, dpi, camera="page"):
    xi, xe = _xi(frames), _xe(frames)
    fig, status = _figure(9.0, 4.0, dpi, policy, f"{policy['system']}{_rate(policy)}", wspace=0.3)
    t = frames["t"].to_numpy(dtype=float)
    panels = []
    for k, (values, name) in enumerate(((xi, "x_I"), (xe, "x_E"))):
        a = fig.add_subplot(1, 2, k + 1)
        a.set_xlabel("t")
        a.set_ylabel(name)
        a.grid(True, color="0.85")
        a.set_xlim(t[0], t[-1] if t[-1] > t[0] else t[0] + 1)
        if values.size:
            lo, hi = float(values.min()), float(values.max())
            pad = 0.05 * (hi - lo) if hi > lo else 1.0
            a.set_ylim(lo - pad, hi + pad)
        panels.append(([a.plot([], [], lw=1.2)[0] for _ in range(values.shape[1])], values))

    def update(i):
        r = int(rows[i])
        start = 0 if trail else r
        for lines, values in panels:
            for j, line in enumerate(lines):
                line.set_data(t[start: r + 1], values[start: r + 1, j])
        status(frames.iloc[r])
        return [line for lines, _ in panels for line in lines]

    return fig, update, {"x_I": panels[0][0], "x_E": panels[1][0]}


# --------------------------------------------------------------------------------------------
# Output


def _render(fig, dpi=None):
    """The figure as a Pillow RGB image."""
    from PIL import Image

    buf = io.BytesIO()
    fig.savefig(buf, format="rgba", dpi=dpi or fig.dpi)
    w, h = fig.canvas.get_width_height()
    scale = (dpi or fig.dpi) / fig.dpi
    size = (int(round(w * scale)), int(round(h * scale)))
    return Image.frombuffer("RGBA", size, buf.getbuffer(), "raw", "RGBA", 0, 1).convert("RGB")


GIF_TRANSPARENT = 255  # the palette index of "unchanged since the last frame" (the palette has <= 254 colours)


def _gif_writer(fps, palette):
    """matplotlib's PillowWriter, but (1) every frame is mapped without dithering onto one shared
    palette taken from a few frames drawn up front, so the GIF does not flicker, and (2) each frame
    after the first stores only the pixels that changed, the rest as a transparent index over the
    frame before (disposal 1): a changing title and a moving body make the changed region nearly
    the whole frame, but its unchanged pixels then cost almost nothing. A 300-frame animation stays
    within about 2 MB."""
    from matplotlib.animation import PillowWriter
    from PIL import Image

    class PaletteGifWriter(PillowWriter):
        def grab_frame(self, **savefig_kwargs):
            buf = io.BytesIO()
            self.fig.savefig(buf, **{**savefig_kwargs, "format": "rgba", "dpi": self.dpi})
            frame = Image.frombuffer("RGBA", self.frame_size, buf.getbuffer(), "raw", "RGBA", 0, 1).convert("RGB")
            self._frames.append(np.asarray(frame.quantize(palette=palette, dither=Image.Dither.NONE)))

        def finish(self):
            colours = palette.getpalette()[: 3 * 256]
            colours += [0] * (3 * 256 - len(colours))
            images, previous = [], None
            for index in self._frames:
                delta = index if previous is None else np.where(index == previous, GIF_TRANSPARENT, index)
                previous = index
                image = Image.fromarray(delta.astype(np.uint8), "P")
                image.putpalette(colours)
                images.append(image)
            images[0].save(self.outfile, save_all=True, append_images=images[1:], duration=int(1000 / self.fps),
                           loop=0, transparency=GIF_TRANSPARENT, disposal=1, optimize=False)

    return PaletteGifWriter(fps=fps)


def _palette(anim, colors=64, samples=8, dpi=None):
    from PIL import Image

    n = len(anim.rows)
    picks = sorted(set(np.linspace(0, n - 1, min(n, samples)).round().astype(int)))
    images = [_render(anim.draw_frame(i), dpi) for i in picks]
    w, h = images[0].size
    mosaic = Image.new("RGB", (w, h * len(images)))
    for j, im in enumerate(images):
        mosaic.paste(im, (0, h * j))
    return mosaic.quantize(colors=colors, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE)


def save(anim, path, fps=None, dpi=None, colors=64):
    """Write `anim` to `path`: .gif through (matplotlib's PillowWriter with) one shared palette of
    `colors` colours, .mp4 through matplotlib's FFMpegWriter when ffmpeg is installed (else
    RuntimeError naming it). fps defaults to the animation's own (real time, or faster so that the
    loop lasts at most 20 s; in [1, 30])."""
    path = os.fspath(path)
    fps = float(fps if fps is not None else getattr(anim, "fps", 10.0))
    if not (math.isfinite(fps) and fps > 0):
        raise ValueError(f"fps must be > 0, got {fps}")
    suffix = os.path.splitext(path)[1].lower()
    from matplotlib.animation import FFMpegWriter, PillowWriter

    if suffix == ".gif":
        writer = _gif_writer(fps, _palette(anim, colors, dpi=dpi)) if hasattr(anim, "draw_frame") \
            else PillowWriter(fps=fps)
    elif suffix == ".mp4":
        if shutil.which("ffmpeg") is None:
            raise RuntimeError(f"{path}: writing .mp4 needs ffmpeg (Debian package ffmpeg: apt-get install ffmpeg), "
                               "which is not on PATH; write a .gif instead")
        # yuv420p for players that know no other; the pad keeps both sides even, as libx264 needs.
        writer = FFMpegWriter(fps=fps, extra_args=["-pix_fmt", "yuv420p", "-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2"])
    else:
        raise ValueError(f"{path}: unknown animation format {suffix or '(none)'!r}; use .gif or .mp4")
    anim.save(path, writer=writer, **({} if dpi is None else {"dpi": dpi}))
    return path


def save_frame(anim, path, index=-1, dpi=None):
    """Draw animation frame `index` (default the last) and save it as an image (format by suffix)."""
    n = len(anim.rows)
    if not -n <= index < n:
        raise IndexError(f"frame {index} out of range (the animation has {n})")
    anim.draw_frame(index % n).savefig(os.fspath(path), **({} if dpi is None else {"dpi": dpi}))
    return os.fspath(path)
