"""Pictures of a world and a run, in the style of the paper's Fig. 8.

Obstacles are filled black, the outer boundary is a black frame, the track of the car
(its rear-axle midpoint) is drawn as small hollow squares, the start as a triangle
pointing along the start heading and the goal as a circle of its radius. Bumps are
crosses; steps of the backward model are grey squares.

:func:`plot_run` draws a matplotlib figure (Agg backend) and :func:`figure_bytes`
encodes it as PNG or SVG; :func:`animate_run` draws frames with pillow and encodes a
GIF; :class:`Renderer` makes RGB frames (the gym environment's ``render``). The world
writes no files: its callers (:mod:`sim.loop`, :mod:`sim.cli`) store the bytes
atomically.
"""

from __future__ import annotations

import io
import math

import numpy as np

from .errors import WorldError
from .robot import RobotParams, footprint_world
from .scenario import load_scenario

__all__ = ["plot_run", "figure_bytes", "animate_run", "Renderer", "FIGURE_FORMATS"]

#: Formats :func:`plot_run` writes, by file suffix.
FIGURE_FORMATS = {".png": "png", ".svg": "svg"}


def figure_bytes(fig, fmt="png", *, dpi=120):
    """A figure of :func:`plot_run` encoded as ``fmt``.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    fmt : str
        ``png`` or ``svg`` (the values of :data:`FIGURE_FORMATS`).
    dpi : int
        Resolution of a PNG.

    Returns
    -------
    bytes
    """
    if fmt not in FIGURE_FORMATS.values():
        raise WorldError(f"picture format {fmt!r} is not supported; allowed: "
                         f"{', '.join(FIGURE_FORMATS.values())}")
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig)
    buf = io.BytesIO()
    fig.savefig(buf, format=fmt, dpi=dpi)
    return buf.getvalue()


def _run_data(world, trajectory, kinds):
    if world is not None:
        return world.scenario, world.trajectory, world.trajectory_kinds, world.params
    return None, trajectory, kinds, RobotParams()


def plot_run(scenario=None, *, world=None, trajectory=None, kinds=None, title=None,
             square_every=None, show_car=True):
    """Draw a scenario, and a run's track if given, like the paper's Fig. 8.

    Parameters
    ----------
    scenario : Scenario, str or os.PathLike, optional
        What to draw; taken from ``world`` if omitted.
    world : World, optional
        Take the scenario, the trajectory and the kinds from this world's run.
    trajectory : numpy.ndarray, optional
        Shape (N, 3): x, y (cm), heading (radians).
    kinds : numpy.ndarray, optional
        ``KIND_*`` of each pose (see :mod:`sim.world.world`); bumps and reversing steps
        are then marked.
    title : str, optional
        Default: the scenario's description.
    square_every : int, optional
        Draw every n-th pose as a square; default: one square per ~20 cm of track.
    show_car : bool
        Draw the car's outline at the start (and at the end of a track).

    Returns
    -------
    matplotlib.figure.Figure
        The figure; :func:`figure_bytes` encodes it.
    """
    import matplotlib

    if matplotlib.get_backend().lower() != "agg":
        matplotlib.use("Agg", force=True)
    from matplotlib.figure import Figure
    from matplotlib.patches import Circle, Polygon, Rectangle

    sc_w, trajectory, kinds, params = _run_data(world, trajectory, kinds)
    sc = load_scenario(scenario) if scenario is not None else sc_w
    if sc is None:
        raise WorldError("plot_run needs a scenario or a world")
    w, h = sc.size
    inch = 7.0 / max(w, h)
    fig = Figure(figsize=(max(3.0, w * inch + 1.2), max(2.2, h * inch + 1.3)),
                 layout="constrained")
    ax = fig.add_subplot(1, 1, 1)
    ax.add_patch(Rectangle((0, 0), w, h, fill=False, edgecolor="black", linewidth=3))
    for _, poly in sc.obstacle_polygons():
        ax.add_patch(Polygon(poly, closed=True, facecolor="black", edgecolor="black",
                             linewidth=0.5))
    gx, gy = sc.goal
    ax.add_patch(Circle((gx, gy), sc.goal_radius, fill=False, edgecolor="black",
                        linestyle="--", linewidth=1))
    ax.plot([gx], [gy], marker="*", color="black", markersize=10, linestyle="none")
    ax.annotate("goal", (gx, gy), xytext=(6, 6), textcoords="offset points", fontsize=8)
    sx, sy = sc.start
    hx, hy = math.cos(math.radians(sc.heading)), math.sin(math.radians(sc.heading))
    arrow = 0.06 * max(w, h)
    ax.plot([sx], [sy], marker="o", color="black", markersize=5, linestyle="none")
    ax.annotate("", xy=(sx + arrow * hx, sy + arrow * hy), xytext=(sx, sy),
                arrowprops={"arrowstyle": "-|>", "color": "black", "linewidth": 1.2})
    ax.annotate("start", (sx, sy), xytext=(6, -12), textcoords="offset points", fontsize=8)
    if show_car:
        ax.add_patch(Polygon(footprint_world(sx, sy, math.radians(sc.heading), params),
                             closed=True, fill=False, edgecolor="black", linewidth=0.8))

    if trajectory is not None and len(trajectory) > 1:
        traj = np.asarray(trajectory, dtype=float)
        kinds = np.zeros(len(traj), dtype=int) if kinds is None else np.asarray(kinds)
        if square_every is None:
            square_every = max(1, int(round(20.0 / max(params.step_length, 1e-9))))
        idx = np.arange(0, len(traj), square_every)
        fwd = idx[kinds[idx] != 2]
        rev = np.nonzero(kinds == 2)[0]
        ax.plot(traj[fwd, 0], traj[fwd, 1], linestyle="none", marker="s", markersize=3.2,
                markerfacecolor="none", markeredgecolor="black", markeredgewidth=0.7,
                label="track")
        if len(rev):
            ax.plot(traj[rev, 0], traj[rev, 1], linestyle="none", marker="s", markersize=3.2,
                    markerfacecolor="none", markeredgecolor="0.6", markeredgewidth=0.7,
                    label="backward model")
        bumps = np.nonzero(kinds == 3)[0]
        if len(bumps):
            ax.plot(traj[bumps, 0], traj[bumps, 1], linestyle="none", marker="x",
                    color="black", markersize=7, markeredgewidth=1.5, label="bump")
        if show_car:
            ex, ey, epsi = traj[-1]
            ax.add_patch(Polygon(footprint_world(ex, ey, epsi, params), closed=True,
                                 fill=False, edgecolor="black", linewidth=0.8))
        fig.legend(loc="outside lower center", ncol=3, fontsize=7, frameon=False)

    pad = 0.03 * max(w, h)
    ax.set_xlim(-pad, w + pad)
    ax.set_ylim(-pad, h + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("x (cm)")
    ax.set_ylabel("y (cm)")
    ax.tick_params(labelsize=7)
    ax.set_title(sc.description if title is None else title, fontsize=8, wrap=True)
    return fig


class Renderer:
    """Fast RGB frames of a world with pillow (no matplotlib).

    Parameters
    ----------
    scenario : Scenario
    params : RobotParams
    width : int
        Image width in pixels; the height follows the world's aspect ratio.
    """

    def __init__(self, scenario, params=None, width=480):
        from PIL import Image, ImageDraw

        self.scenario = scenario
        self.params = params if params is not None else RobotParams()
        w, h = scenario.size
        self.margin = 6
        self.scale = (width - 2 * self.margin) / w
        self.size = (int(width), int(round(h * self.scale)) + 2 * self.margin)
        base = Image.new("RGB", self.size, "white")
        draw = ImageDraw.Draw(base)
        draw.rectangle([self._px((0, h)), self._px((w, 0))], outline="black", width=3)
        for _, poly in scenario.obstacle_polygons():
            draw.polygon([self._px(p) for p in poly], fill="black")
        gx, gy = scenario.goal
        r = scenario.goal_radius * self.scale
        cx, cy = self._px((gx, gy))
        draw.ellipse([cx - r, cy - r, cx + r, cy + r], outline=(200, 0, 0), width=2)
        self.base = base

    def _px(self, p):
        return (self.margin + p[0] * self.scale,
                self.size[1] - self.margin - p[1] * self.scale)

    def frame(self, pose, track=None, rays=None):
        """One frame.

        Parameters
        ----------
        pose : (float, float, float)
            x, y (cm), heading (radians).
        track : numpy.ndarray, optional
            (N, 2 or 3) poses drawn as small hollow squares.
        rays : numpy.ndarray, optional
            (R, 2, 2) ray segments drawn as thin lines.

        Returns
        -------
        PIL.Image.Image
        """
        from PIL import ImageDraw

        img = self.base.copy()
        draw = ImageDraw.Draw(img)
        if rays is not None:
            for a, b in rays:
                draw.line([self._px(a), self._px(b)], fill=(120, 170, 255), width=1)
        if track is not None:
            for p in track:
                x, y = self._px(p)
                draw.rectangle([x - 2, y - 2, x + 2, y + 2], outline="black")
        body = footprint_world(pose[0], pose[1], pose[2], self.params)
        draw.polygon([self._px(p) for p in body], outline=(0, 90, 200), fill=(170, 200, 240))
        return img


def animate_run(world=None, *, scenario=None, trajectory=None, fps=10, every=None,
                width=480, max_frames=300):
    """A GIF of a run.

    Parameters
    ----------
    world : World, optional
        Animate this world's recorded run.
    scenario : Scenario, optional
        With ``trajectory``, instead of ``world``.
    trajectory : numpy.ndarray, optional
        (N, 3) poses.
    fps : float
        Frames per second of the GIF.
    every : int, optional
        Poses per frame; default: enough to stay within ``max_frames``.
    width : int
        Pixels.
    max_frames : int
        Upper bound on the number of frames.

    Returns
    -------
    bytes, int
        The GIF, and its number of frames.
    """
    params = RobotParams()
    if world is not None:
        scenario, trajectory, params = world.scenario, world.trajectory, world.params
    if scenario is None or trajectory is None:
        raise WorldError("animate_run needs a world or a scenario and a trajectory")
    traj = np.asarray(trajectory, dtype=float)
    renderer = Renderer(load_scenario(scenario), params, width=width)
    if every is None:
        every = max(1, math.ceil(len(traj) / max_frames))
    square = max(1, int(round(20.0 / max(params.step_length, 1e-9))))
    frames = []
    last = [len(traj) - 1] if (len(traj) - 1) % every else []
    for k in list(range(0, len(traj), every)) + last:
        frames.append(renderer.frame(traj[k], track=traj[:k + 1:square]).convert(
            "P", palette=0, colors=32))
    duration = int(round(1000.0 / fps))

    buf = io.BytesIO()
    frames[0].save(buf, format="GIF", save_all=True, append_images=frames[1:],
                   duration=duration, loop=0, optimize=False)
    return buf.getvalue(), len(frames)
