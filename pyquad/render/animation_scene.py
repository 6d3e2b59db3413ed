"""The matplotlib scene behind ``FlightAnimation``: one 3-D view (overlay) or one per run
(grid), its artists made once and moved every frame (Agg canvas, no screen, no pyplot);
the vehicle's body in world coordinates. matplotlib is imported when a scene is made."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..engine import PARAMS, SimResult

_TRAIL_POINTS = 1500
#: Half the edge of the cube the "follow" camera shows around the vehicle (m).
FOLLOW_HALF_SPAN = 1.0
_HOVER_THRUST = PARAMS["m"] * PARAMS["g"]
_ARM = PARAMS["l"]


def _rotation(phi: float, theta: float, psi: float) -> np.ndarray:
    """Body to world, ZYX Euler angles (docs/model.md)."""
    cf, sf, ct, st, cp, sp = (
        math.cos(phi),
        math.sin(phi),
        math.cos(theta),
        math.sin(theta),
        math.cos(psi),
        math.sin(psi),
    )
    return np.array(
        [
            [cp * ct, cp * st * sf - sp * cf, cp * st * cf + sp * sf],
            [sp * ct, sp * st * sf + cp * cf, sp * st * cf - cp * sf],
            [-st, ct * sf, ct * cf],
        ]
    )


_ARM_TIPS = np.array([[1.0, 0, 0], [-1.0, 0, 0], [0, 1.0, 0], [0, -1.0, 0]])
_CIRCLE = np.stack(
    [np.cos(np.linspace(0, 2 * np.pi, 13)), np.sin(np.linspace(0, 2 * np.pi, 13)), np.zeros(13)],
    axis=1,
)


def body_lines(
    position: np.ndarray, angles: np.ndarray, arm: float, thrust_ratio: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """World coordinates (k x 3, NaN rows between pieces) of the arms, the rotor discs and
    the thrust arrow of a vehicle at ``position`` with ZYX ``angles``, arms ``arm`` long."""
    R = _rotation(*angles)
    tips = position + (_ARM_TIPS * arm) @ R.T
    gap = np.full((1, 3), np.nan)
    arms = np.vstack([tips[0], tips[1], gap[0], tips[2], tips[3]])
    disc = (_CIRCLE * 0.4 * arm) @ R.T
    rotors = np.vstack([np.vstack([tip + disc, gap]) for tip in tips])
    length = arm * min(max(thrust_ratio, 0.0), 4.0)
    thrust = np.vstack([position, position + R[:, 2] * length])
    return arms, rotors, thrust


def thrust_ratio(res: SimResult, row: int) -> float:
    """U1 over the nominal hover thrust m g at a recorded row."""
    return float(res.U[row, 0]) / _HOVER_THRUST


def arm_length(view_half_span: float) -> float:
    """The drawn arm: true size, or 3 % of the view's edge if that is larger (path view)."""
    return max(_ARM, 0.06 * view_half_span)


def _path_box(runs: Any) -> tuple[np.ndarray, float]:
    """Centre and half edge of a cube holding the reference paths and every run that
    ended well (a diverged run may fly far off: it leaves the view, clipped)."""
    pts = [r.reference[:, :3] for r in runs] + [r.state[:, :3] for r in runs if r.status == "ok"]
    allp = np.vstack(
        [p[np.all(np.isfinite(p), axis=1)] for p in pts] + [r.state[:1, :3] for r in runs]
    )
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    return (lo + hi) / 2, max(float(np.max(hi - lo)) / 2 * 1.08, 1.0)


class Scene:
    """Figure, axes and artists for ``anim`` (a FlightAnimation)."""

    def __init__(self, anim: Any) -> None:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        self.anim = anim
        w, h = anim.size
        dpi = 100
        self.fig = Figure(figsize=(w / dpi, h / dpi), dpi=dpi)
        self.canvas = FigureCanvasAgg(self.fig)
        runs = anim.runs
        grid = anim.settings.layout == "grid" and len(runs) > 1
        groups = [[i] for i in range(len(runs))] if grid else [list(range(len(runs)))]
        cols = math.ceil(math.sqrt(len(groups))) if len(groups) > 2 else len(groups)
        nrows = math.ceil(len(groups) / cols)
        self.follow = anim.settings.view == "follow"
        centre, half = _path_box(runs)
        self.half = FOLLOW_HALF_SPAN if self.follow else half
        self.centre = centre
        self.arm = arm_length(self.half)
        self.k = 0  # the frame being drawn
        self.axes: list[tuple[Any, list[int]]] = []
        self.parts: list[dict[str, Any]] = [{} for _ in runs]
        top = 0.86 if grid else 0.9
        self.fig.subplots_adjust(left=0.0, right=1.0, bottom=0.1 if not grid else 0.02, top=top)
        for gi, group in enumerate(groups):
            ax = self.fig.add_subplot(nrows, cols, gi + 1, projection="3d")
            self._setup_axes(ax, group, grid)
            self.axes.append((ax, group))
        scale = "to scale" if self.arm <= 0.33 else f"drawn {self.arm / 0.32:.0f}x size"
        self.clock = self.fig.text(0.01, 0.97, "", fontsize=9, va="top", family="monospace")
        self.fig.text(0.99, 0.97, f"{anim.title}\nvehicle {scale}", fontsize=8, va="top",
                      ha="right")  # fmt: skip
        self.drawn = np.zeros((len(runs), 3))
        # What moves is drawn on a saved background of what does not (blitting); the
        # background is drawn again only when a view's limits change.
        keys = ("ref", "trail", "rotors", "arms", "thrust", "text")
        self.moving = [p[key] for p in self.parts for key in keys] + [self.clock]
        for artist in self.moving:
            artist.set_animated(True)
        self.background: Any = None

    def _setup_axes(self, ax: Any, group: list[int], grid: bool) -> None:
        from matplotlib.ticker import MaxNLocator, NullFormatter

        anim = self.anim
        ax.set_box_aspect((1, 1, 1))
        ax.tick_params(labelsize=6, pad=0)
        for axis in (ax.xaxis, ax.yaxis, ax.zaxis):  # tick labels cost most: grid lines only
            axis.set_major_locator(MaxNLocator(4))
            axis.set_major_formatter(NullFormatter())
        for i in group:
            r, colour = anim.runs[i], anim.colors[i]
            p = self.parts[i]
            # the long lines are cut to the view here (NaN outside it): matplotlib's own
            # clipping goes through masked arrays, point by point
            (p["path"],) = ax.plot([], [], [], "k--", lw=0.7, alpha=0.6)
            (p["trail"],) = ax.plot([], [], [], color=colour, lw=1.2)
            (p["arms"],) = ax.plot([], [], [], color=colour, lw=2.2, axlim_clip=True)
            (p["rotors"],) = ax.plot([], [], [], color="0.2", lw=0.8, axlim_clip=True)
            (p["thrust"],) = ax.plot([], [], [], color="crimson", lw=1.4, axlim_clip=True)
            (p["ref"],) = ax.plot([], [], [], "kx", ms=4, axlim_clip=True)
            stride = max(1, len(r.t) // _TRAIL_POINTS)
            p["trail_rows"] = np.arange(0, len(r.t), stride)
            if grid:
                p["text"] = ax.set_title("", fontsize=8, color=colour)
        if not grid:
            for j, i in enumerate(group):
                y = 0.01 + 0.035 * (len(group) - 1 - j)
                self.parts[i]["text"] = self.fig.text(
                    0.01, y, "", fontsize=8, color=anim.colors[i], family="monospace"
                )
        if not self.follow:
            self._limits(ax, group, self.centre)

    def _inside(self, pts: np.ndarray, c: np.ndarray, row: int) -> np.ndarray:
        """The piece of the line ``pts`` inside the view's cube around ``c``: the unbroken
        run of inside points through point ``row``, or ending at the last inside point
        before it (matplotlib's own clipping, or NaN gaps, go through masked arrays point
        by point: many times slower)."""
        inside = np.all(np.abs(pts - c) <= self.half, axis=1)
        before = np.flatnonzero(inside[: row + 1])
        if not len(before):
            return pts[:0]
        last = int(before[-1])
        outside = np.flatnonzero(~inside)
        start = int(outside[outside < last].max()) + 1 if np.any(outside < last) else 0
        after = outside[outside > last]
        end = int(after[0]) if len(after) else len(pts)
        return pts[start:end]

    def _limits(self, ax: Any, group: list[int], c: np.ndarray) -> None:
        h = self.half
        self.background = None
        ax.set_xlim(c[0] - h, c[0] + h)
        ax.set_ylim(c[1] - h, c[1] + h)
        ax.set_zlim(c[2] - h, c[2] + h)
        ax._quadbench_centre = c
        for i in group:
            row = int(self.anim.rows[self.k, i])
            path = self._inside(self.anim.runs[i].reference[:, :3], c, row)
            self.parts[i]["path"].set_data_3d(path[:, 0], path[:, 1], path[:, 2])

    def _follow(self, ax: Any, group: list[int], c: np.ndarray) -> None:
        """Centre the view on ``c``, unless it moved less than 0.5 % of the view's edge
        since the last time (new limits cost the axes' ticks; a vehicle flipping in place
        keeps them)."""
        last = ax._quadbench_centre if hasattr(ax, "_quadbench_centre") else None
        if last is None or float(np.max(np.abs(c - last))) > 0.01 * self.half:
            self._limits(ax, group, c)

    def _move(self, i: int, k: int, centre: np.ndarray) -> None:
        anim = self.anim
        r, row, p = anim.runs[i], int(anim.rows[k, i]), self.parts[i]
        pos, angles = r.state[row, :3], r.state[row, 3:6]
        arms, rotors, thrust = body_lines(pos, angles, self.arm, thrust_ratio(r, row))
        for name, pts in (("arms", arms), ("rotors", rotors), ("thrust", thrust)):
            p[name].set_data_3d(pts[:, 0], pts[:, 1], pts[:, 2])
        rows = p["trail_rows"]
        trail = np.vstack([r.state[rows[rows <= row], :3], pos[None, :]])
        trail = self._inside(trail, centre, len(trail) - 1)
        p["trail"].set_data_3d(trail[:, 0], trail[:, 1], trail[:, 2])
        ref = r.reference[row, :3]
        p["ref"].set_data_3d(ref[0:1], ref[1:2], ref[2:3])
        label = anim.labels[i].upper() if anim.labels[i] == r.controller else anim.labels[i]
        if row == len(r.t) - 1 and r.status != "ok":  # its last recorded row: it ended
            text = f"{label} {r.status} at {r.t_end:.3f} s: {r.reason}"
        else:
            err = float(np.linalg.norm(pos - ref))
            text = f"{label:<6}|e| {err:7.3f} m  T/W {thrust_ratio(r, row):5.2f}"
        p["text"].set_text(text)
        self.drawn[i] = np.nanmean(arms, axis=0)

    def draw(self, k: int) -> np.ndarray:
        anim = self.anim
        tk = anim.times[k]
        self.k = k
        for ax, group in self.axes:
            if self.follow:
                pos = [anim.runs[i].state[anim.rows[k, i], :3] for i in group]
                flying = [p for i, p in zip(group, pos) if tk < anim.runs[i].t_end]
                self._follow(ax, group, np.mean(flying or pos, axis=0))
            for i in group:
                self._move(i, k, ax._quadbench_centre)
        speed = f"  (x{anim.speed:g})" if anim.speed != 1 else ""
        self.clock.set_text(f"t = {tk:6.3f} s{speed}")
        if self.background is None:
            self.canvas.draw()  # everything but the moving artists
            self.background = self.canvas.copy_from_bbox(self.fig.bbox)
        else:
            self.canvas.restore_region(self.background)
        for artist in self.moving:
            (artist.axes or self.fig).draw_artist(artist)
        return np.asarray(self.canvas.buffer_rgba())[..., :3].copy()

    def centres(self) -> np.ndarray:
        return self.drawn.copy()

    def captions(self) -> list[str]:
        return [p["text"].get_text() for p in self.parts]
