"""One run as an interactive web page (``quadbench simulate --plot run.html``): the 3-D
path against the reference (rotate, zoom), x, y, z, the six tracking errors and U1..U4
against time, drawn by plotly into one self-contained HTML file (plotly.js inline, no
network). plotly is imported only when a page is drawn."""

from __future__ import annotations

from pathlib import Path
from typing import Union

import numpy as np

from ..engine import AXES, SimResult
from ..fileio import atomic_write_bytes

PathLike = Union[str, Path]
#: At most this many points a trace (a 20 s run has 20,000 rows: every 10th is kept).
MAX_POINTS = 2000


def _title(res: SimResult) -> str:
    status = res.status if res.status == "ok" else f"{res.status} at {res.t_end:g} s ({res.reason})"
    return f"{res.controller.upper()} - {res.scenario}: ITSE {res.itse:.4g} ({status})"


def run_figure(res: SimResult):  # -> plotly.graph_objects.Figure
    """The plotly figure of one run: 3-D path, positions, errors, U1..U4."""
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    rows = np.arange(0, len(res.t), max(1, len(res.t) // MAX_POINTS))
    t = res.t[rows]
    fig = make_subplots(
        rows=3,
        cols=2,
        specs=[[{"type": "scene", "rowspan": 3}, {}], [None, {}], [None, {}]],
        column_widths=[0.5, 0.5],
        subplot_titles=("3-D path", "x, y, z (m)", "tracking errors", "U1 (N), U2..U4 (N m)"),
        horizontal_spacing=0.06,
        vertical_spacing=0.08,
    )
    ref, pos = res.reference[rows, :3], res.state[rows, :3]
    fig.add_trace(go.Scatter3d(x=ref[:, 0], y=ref[:, 1], z=ref[:, 2], mode="lines",
                               name="reference", line={"color": "black", "dash": "dash"}),
                  row=1, col=1)  # fmt: skip
    fig.add_trace(go.Scatter3d(x=pos[:, 0], y=pos[:, 1], z=pos[:, 2], mode="lines",
                               name=f"{res.controller} path", line={"width": 4}),
                  row=1, col=1)  # fmt: skip
    for i, (name, colour) in enumerate(zip("xyz", ("#1f77b4", "#ff7f0e", "#2ca02c"))):
        fig.add_trace(go.Scatter(x=t, y=res.state[rows, i], name=name, mode="lines",
                                 line={"color": colour}), 1, 2)  # fmt: skip
        fig.add_trace(go.Scatter(x=t, y=res.reference[rows, i], name=f"{name} ref", mode="lines",
                                 line={"dash": "dot", "color": colour}), 1, 2)  # fmt: skip
    for i, name in enumerate(AXES):
        fig.add_trace(go.Scatter(x=t, y=res.errors[rows, i], name=f"e_{name}", mode="lines"), 2, 2)
    for i in range(4):
        fig.add_trace(go.Scatter(x=t, y=res.U[rows, i], name=f"U{i + 1}", mode="lines"), 3, 2)
    fig.update_xaxes(title_text="t (s)", row=3, col=2)
    fig.update_scenes(aspectmode="data", xaxis_title="x (m)", yaxis_title="y (m)",
                      zaxis_title="z (m)")  # fmt: skip
    fig.update_layout(title=_title(res), height=820, legend={"font": {"size": 10}})
    return fig


def plot_run_html(res: SimResult, path: PathLike) -> Path:
    """Write the interactive page of one run to ``path`` (whole or not at all)."""
    text = run_figure(res).to_html(include_plotlyjs=True, full_html=True)
    return atomic_write_bytes(Path(path), text.encode("utf-8"))
