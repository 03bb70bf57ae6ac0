"""``fiberdem draw``: snapshots (PNG) and an animation (GIF) of a trajectory ``fiberdem simulate`` wrote.

Spheres are circles of their true radius, coloured by fiber (:func:`fiberdem.trajectory.fiber_ids`;
grey: a sphere of no fiber, dark grey: a fixed one), each fiber's bonds drawn as the chain's axis; the
walls as lines, the drum as its circle (or polygon) with a tick on its rim turning with it (the angle
integrated from the ramp: omega t^2 / (2 T) during the ramp T, omega (t - T / 2) after it).

The positions come from the trajectory (``.csv``, ``.npz``, ``.parquet`` or ``.dump``); the scene
(radii, fibers, walls, drum) from the scene file written beside it (``NAME.scene.json``), or ``--scene``.
The animation is a GIF through matplotlib's ``PillowWriter`` (Pillow is a matplotlib dependency); an
MP4 through ``FFMpegWriter`` when the output name ends in ``.mp4`` and ``ffmpeg`` is on the PATH.
"""

from __future__ import annotations

import math
import shutil
import sys
import time
from pathlib import Path

import numpy as np

from .errors import ParameterError, shown
from .paths import check_output
from .scene import Scene
from .scenefile import load
from .trajectory import beside, bounds, chain_bonds, fiber_ids, read_dump

#: Trajectory suffixes ``fiberdem draw`` reads.
READS = (".csv", ".npz", ".parquet", ".dump")

#: Seconds between two progress lines while drawing.
PROGRESS_EVERY_S = 2.0


def read_positions(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """``(t (n_rec,) s, x (n_rec, n, 2) m)`` of a trajectory file, or :class:`ParameterError` naming it."""
    suffix = path.suffix.lower()
    try:
        if suffix == ".dump":
            d = read_dump(path)
            order = np.argsort(d["id"][0], kind="stable")
            return d["t"], np.stack([d["x"][:, order], d["y"][:, order]], -1)
        import pandas as pd

        if suffix == ".csv":
            table = pd.read_csv(path)
        elif suffix == ".npz":
            with np.load(path) as z:
                table = pd.DataFrame({k: z[k] for k in z.files})
        else:
            table = pd.read_parquet(path)
        n = int(table["sphere"].max()) + 1
        t = table["t"].to_numpy()[::n]
        x = np.stack([table["x"].to_numpy(), table["y"].to_numpy()], -1).reshape(len(t), n, 2)
        return t, x
    except (OSError, ValueError, KeyError, StopIteration, IndexError) as exc:
        why = " ".join(str(exc).split())[:200]
        raise ParameterError("TRAJECTORY", str(path), f"a trajectory fiberdem simulate wrote (columns t, sphere, x, y; "
                             f"or its .dump); unreadable: {why}") from None


def scene_of(trajectory: Path, scene_file=None):
    """The scene file of a trajectory (a :class:`~fiberdem.scenefile.SceneFile`): ``scene_file``, else
    the ``NAME.scene.json`` beside it."""
    path = Path(scene_file) if scene_file else beside(trajectory)[".scene.json"]
    if not path.exists():
        if scene_file:
            raise ParameterError("--scene", str(path), "an existing scene file (.toml or .json)")
        raise ParameterError("--scene", "missing", f"the scene of the trajectory: {str(path)!r} (written beside it by "
                             "fiberdem simulate) is not there", "give the scene file with --scene")
    return load(path)


def drum_angle(drum, t: float) -> float:
    """rad: the angle the drum has turned by at ``t`` (s) from rest through its ramp."""
    w, ramp = drum.angular_velocity, drum.ramp_time
    if ramp > 0 and t < ramp:
        return w * t * t / (2 * ramp)
    return w * (t - ramp / 2) if ramp > 0 else w * t


class Drawing:
    """One figure of a scene whose spheres move: :meth:`show` puts the spheres at ``x`` (n, 2) m."""

    def __init__(self, scene: Scene, x_all: np.ndarray, title: str = "", width_in: float = 6.0):
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        from matplotlib.collections import EllipseCollection, LineCollection
        from matplotlib.patches import Circle, Polygon

        self.scene, self.title = scene, title
        box = bounds(scene, x_all)[:2]
        span = box[:, 1] - box[:, 0]
        pad = 0.04 * float(span.max())
        lo, hi = box[:, 0] - pad, box[:, 1] + pad
        aspect = (hi[1] - lo[1]) / (hi[0] - lo[0])
        self.fig, self.ax = plt.subplots(figsize=(width_in, max(2.0, min(12.0, width_in * aspect)) + 0.4))
        ax = self.ax
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.set_aspect("equal")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        mol = fiber_ids(scene)
        cmap = plt.get_cmap("tab20")
        colors = np.array([cmap((m - 1) % 20) if m > 0 else (0.6, 0.6, 0.6, 1.0) for m in mol.tolist()])
        colors[scene.spheres.fixed] = (0.25, 0.25, 0.25, 1.0)
        d = 2 * scene.spheres.radius
        x0 = x_all[0]
        self.spheres = EllipseCollection(d, d, np.zeros(len(d)), units="xy", offsets=x0,
                                         offset_transform=ax.transData, facecolors=colors, edgecolors="k",
                                         linewidths=0.3, zorder=2)
        ax.add_collection(self.spheres)
        self.bonds = chain_bonds(scene)[:, 1:]
        self.lines = LineCollection(x0[self.bonds], colors="k", linewidths=0.5, alpha=0.6, zorder=3)
        ax.add_collection(self.lines)
        far = 10 * float(np.hypot(*(hi - lo)))
        for w in scene.walls:
            tang = np.array([-w.normal[1], w.normal[0]])
            a, b = w.point - far * tang, w.point + far * tang
            ax.plot([a[0], b[0]], [a[1], b[1]], color="k", lw=2, zorder=1)
        self.tick = None
        if scene.drum is not None:
            dr = scene.drum
            if dr.facets:
                ax.add_patch(Polygon(dr.vertices(), closed=True, fill=False, lw=2, ec="k", zorder=1))
            else:
                ax.add_patch(Circle(dr.center, dr.radius, fill=False, lw=2, ec="k", zorder=1))
            if dr.angular_velocity:
                (self.tick,) = ax.plot([], [], color="tab:red", lw=3, zorder=4)
        self.text = ax.set_title("")
        self.fig.tight_layout()

    def show(self, x: np.ndarray, t: float):
        self.spheres.set_offsets(x)
        self.lines.set_segments(x[self.bonds])
        if self.tick is not None:
            dr = self.scene.drum
            a = -math.pi / 2 + drum_angle(dr, t)
            u = np.array([math.cos(a), math.sin(a)])
            p, q = dr.center + 0.9 * dr.radius * u, dr.center + 1.05 * dr.radius * u
            self.tick.set_data([p[0], q[0]], [p[1], q[1]])
        self.text.set_text(f"{self.title}   t = {t:.4g} s" if self.title else f"t = {t:.4g} s")
        return [self.spheres, self.lines, self.text] + ([self.tick] if self.tick is not None else [])


def animation_writer(name: str):
    """(writer class, what) for an animation file name: ``.gif`` PillowWriter, ``.mp4`` FFMpegWriter
    (ffmpeg on the PATH), or :class:`ParameterError` saying what is missing."""
    from matplotlib import animation

    if name.endswith(".mp4"):
        if shutil.which("ffmpeg") is None:
            raise ParameterError("--animation", name, "a .gif (ffmpeg, which MP4 needs, is not on the PATH)")
        return animation.FFMpegWriter, "MP4 (ffmpeg)"
    import importlib.util

    if importlib.util.find_spec("PIL") is None:
        raise ParameterError("--animation", name, "'none' (a GIF needs Pillow: pip install pillow)")
    return animation.PillowWriter, "GIF (Pillow)"


def draw(trajectory, out, scene: Scene | None = None, snapshots: int = 3, frames: int = 60, fps: float = 12.0,
         animation: str = "gif", scene_file=None, stream=None, dpi: int = 120) -> dict:
    """Draw ``trajectory`` into the folder ``out``: ``snapshots`` PNGs evenly spaced over the records
    (first and last included) and an animation of at most ``frames`` frames (``animation``: 'gif',
    'mp4' or 'none'). Returns ``{"snapshots": [paths], "animation": path or None, "writer": str}``."""
    import matplotlib.pyplot as plt

    stream = stream or sys.stderr
    trajectory = Path(trajectory)
    if not trajectory.exists():
        raise ParameterError("TRAJECTORY", str(trajectory), "an existing trajectory file (" + ", ".join(READS) + ")")
    if trajectory.is_dir() or trajectory.suffix.lower() not in READS:
        raise ParameterError("TRAJECTORY", str(trajectory), "a trajectory file ending in " + ", ".join(READS))
    for name, v, low in (("--snapshots", snapshots, 0), ("--frames", frames, 2)):
        if isinstance(v, bool) or not isinstance(v, int) or v < low or v > 10000:
            raise ParameterError(name, v, f"an integer {low} .. 10000")
    if not (isinstance(fps, (int, float)) and math.isfinite(fps) and 0 < fps <= 100):
        raise ParameterError("--fps", fps, "0 < fps <= 100")
    if isinstance(dpi, bool) or not isinstance(dpi, int) or not 20 <= dpi <= 600:
        raise ParameterError("--dpi", dpi, "an integer 20 .. 600")
    if animation not in ("gif", "mp4", "none"):
        raise ParameterError("--animation", animation, "'gif', 'mp4' or 'none'")
    inputs = [trajectory] + ([Path(scene_file)] if scene_file else [])
    out = check_output(out, "--out", inputs=inputs, folder=True)
    writer = None
    if animation != "none":
        writer, what = animation_writer(f"x.{animation}")
    t, x = read_positions(trajectory)
    title = trajectory.stem
    if scene is None:
        sf = scene_of(trajectory, scene_file)
        scene, title = sf.scene, str(sf.data.get("title") or title)
    if x.shape[1] != scene.n_spheres:
        raise ParameterError("--scene", str(scene_file or "the scene beside the trajectory"),
                             f"the scene of the trajectory's {x.shape[1]} spheres (it has {scene.n_spheres})")
    out.mkdir(parents=True, exist_ok=True)
    fig = Drawing(scene, x, title)
    stem = trajectory.stem
    result = {"snapshots": [], "animation": None, "writer": "none"}
    picks = sorted(set(np.linspace(0, len(t) - 1, snapshots).round().astype(int).tolist())) if snapshots else []
    for k in picks:
        fig.show(x[k], float(t[k]))
        path = out / f"{stem}-t{t[k]:.4f}s.png"
        fig.fig.savefig(path, dpi=dpi)
        result["snapshots"].append(path)
        print(f"fiberdem: draw: snapshot {shown(path)}", file=stream, flush=True)
    if writer is not None:
        from matplotlib.animation import FuncAnimation

        idx = np.unique(np.linspace(0, len(t) - 1, min(frames, len(t))).round().astype(int))
        anim = FuncAnimation(fig.fig, lambda k: fig.show(x[idx[k]], float(t[idx[k]])), frames=len(idx), blit=False)
        path = out / f"{stem}.{animation}"
        last = [0.0]

        def progress(i, n):
            now = time.perf_counter()
            if i == 0 or i == n - 1 or now - last[0] >= PROGRESS_EVERY_S:
                print(f"fiberdem: draw: animation frame {i + 1}/{n}", file=stream, flush=True)
                last[0] = now

        anim.save(path, writer=writer(fps=fps), dpi=dpi, progress_callback=progress)
        result["animation"], result["writer"] = path, what
    plt.close(fig.fig)
    return result


def cmd_draw(args) -> int:
    trajectory = Path(args.trajectory)
    out = args.out if args.out is not None else str(trajectory.with_name(trajectory.stem + "-draw"))
    res = draw(trajectory, out, snapshots=args.snapshots, frames=args.frames, fps=args.fps,
               animation=args.animation, scene_file=args.scene, dpi=args.dpi)
    print(f"{len(res['snapshots'])} snapshots in {shown(out)}" + (
        f", animation {shown(res['animation'])} ({res['writer']})" if res["animation"] else ""))
    return 0


def add_cli(sub) -> None:
    p = sub.add_parser("draw", help="snapshots (PNG) and an animation (GIF) of a trajectory of `fiberdem simulate`")
    p.add_argument("trajectory", help="the trajectory: .csv, .npz, .parquet or .dump (its NAME.scene.json beside it)")
    p.add_argument("--out", default=None, help="folder for the pictures (default: NAME-draw beside the trajectory)")
    p.add_argument("--scene", default=None, help="the scene file (default: NAME.scene.json beside the trajectory)")
    p.add_argument("--snapshots", type=int, default=3, help="PNGs evenly spaced over the records, first and last "
                   "included (default 3; 0: none)")
    p.add_argument("--frames", type=int, default=60, help="frames of the animation at most (default 60)")
    p.add_argument("--fps", type=float, default=12.0, help="frames per second of the animation (default 12)")
    p.add_argument("--animation", default="gif", help="'gif' (Pillow), 'mp4' (ffmpeg) or 'none' (default gif)")
    p.add_argument("--dpi", type=int, default=120, help="dots per inch of the pictures (default 120; the figure "
                   "is 6 inches wide)")
    p.set_defaults(func=cmd_draw)


__all__ = ["READS", "Drawing", "add_cli", "animation_writer", "cmd_draw", "draw", "drum_angle", "read_positions",
           "scene_of"]
