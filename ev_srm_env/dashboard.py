"""The render dashboard of :class:`~ev_srm_env.env.EVSRMEnv`: a 2×2 matplotlib figure.

Speed against reference, the phase currents of the last control period, the turn-on angle and
current reference, the mean torque. The figure, axes, lines, legends and layout are built once;
a frame appends the new history rows to preallocated columns and hands them to the lines
(``set_data``).

Most of a full matplotlib draw is text (tick labels, titles, legends), so an ``rgb_array`` frame
blits: the lines are *animated* (left out of a full draw), the rest is drawn once into a cached
background, and a frame restores that background, draws the lines on it and restores the cached
legend boxes on top. So the background stays valid, the y-limits of the time plots only widen
(by a quarter of the data span at a time) and those of the phase currents snap to 1-2-5 steps:
the background is redrawn a few dozen times an episode (and on ``restart``), not every frame.
``scripts/render_frame.py --fps-frames N`` prints the frame rate; the rebuild-every-frame
dashboard this replaces took 0.2–3 s a frame.

Imported by ``EVSRMEnv.render()`` only, so that the physics never needs matplotlib.
``rgb_array`` draws on a bare Agg :class:`~matplotlib.figure.Figure` (no pyplot, no backend
switch, nothing left in pyplot's figure list); ``human`` draws a pyplot window in full each
frame, since an interactive backend may redraw the window itself and drop animated artists.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from .kernels.layout import TR_PHASE, TR_TIME

PLOTTED = ("time", "v", "v_ref", "theta_on_deg", "i_ref", "t_e_mean")
"""History columns the dashboard plots (a subset of ``ev_srm_env.env.HISTORY_FIELDS``)."""
FIGSIZE_IN, DPI = (8.0, 5.0), 80  # a 640 × 400 frame
HEADROOM = 0.25
"""Fraction of the data span added beyond the data when a y-axis has to widen."""


def widen(limits: tuple[float, float] | None, lo: float, hi: float) -> tuple[float, float]:
    """Y-limits that hold the data range [lo, hi] (data units), given the present ``limits``
    (``None``: none yet): unchanged while they hold it; else each side that the data cross moves
    to :data:`HEADROOM` of the new span (at least 0.05) beyond the data."""
    if limits is None:
        margin = max(HEADROOM * (hi - lo), 0.05)
        return lo - margin, hi + margin
    if limits[0] <= lo and hi <= limits[1]:
        return limits
    margin = max(HEADROOM * (max(hi, limits[1]) - min(lo, limits[0])), 0.05)
    return (lo - margin if lo < limits[0] else limits[0],
            hi + margin if hi > limits[1] else limits[1])


def nice_range(lo: float, hi: float) -> tuple[float, float]:
    """Y-limits that hold [lo, hi] (data units), each side rounded out to ±1, 2 or 5 × 10^k
    (0 stays 0) and padded by 3 % of the span: steady for a steady signal, so that a
    frame-by-frame panel keeps its background."""
    def up(x: float) -> float:
        if x <= 0.0:
            return 0.0
        decade = 10.0 ** np.floor(np.log10(x))
        return float(next(m * decade for m in (1.0, 2.0, 5.0, 10.0) if m * decade >= x))

    top, bottom = up(hi), -up(-lo)
    if top == bottom:
        top = 1.0
    pad = 0.03 * (top - bottom)
    return bottom - pad, top + pad


class Dashboard:
    """A persistent dashboard figure of one env.

    ``fields`` names the columns of the env's history rows, ``phases`` the motor's phase count,
    ``control_dt`` the control period (s; the phase-current window), ``duration`` the episode's
    length (s; the time axes), ``mode`` ``"rgb_array"`` or ``"human"``.
    """

    def __init__(self, fields: Sequence[str], phases: int, control_dt: float, duration: float,
                 mode: str):
        if mode not in ("rgb_array", "human"):
            raise ValueError(f"mode must be 'rgb_array' or 'human', got {mode!r}")
        missing = [name for name in PLOTTED if name not in fields]
        if missing:
            raise ValueError(f"fields lack the plotted columns {missing}")
        if not (isinstance(phases, int) and phases > 0):
            raise ValueError(f"phases must be a positive int, got {phases!r}")
        if not (np.isfinite(control_dt) and control_dt > 0):
            raise ValueError(f"control_dt must be finite and > 0 (s), got {control_dt}")
        self.mode = mode
        self._blit = mode == "rgb_array"
        self._index = [list(fields).index(name) for name in PLOTTED]
        self._cols = np.zeros((len(PLOTTED), 1024))  # grows by doubling
        self._n = 0
        if mode == "human":
            import matplotlib.pyplot as plt

            self.figure = plt.figure(figsize=FIGSIZE_IN, dpi=DPI)
        else:
            self.figure = Figure(figsize=FIGSIZE_IN, dpi=DPI)
            self._canvas = FigureCanvasAgg(self.figure)  # the blitting path's canvas
        ax = self.figure.subplots(2, 2)
        speed, currents, actions, torque = ax[0, 0], ax[0, 1], ax[1, 0], ax[1, 1]
        kw = dict(animated=self._blit)
        self.v_ref_line, = speed.plot([], [], "k--", lw=1, label="reference", **kw)
        self.v_line, = speed.plot([], [], label="vehicle", **kw)
        speed.set(title="speed (m/s)")
        self.phase_lines = [currents.plot([], [], lw=1, label=f"phase {k + 1}", **kw)[0]
                            for k in range(phases)]
        currents.set(title="phase currents, last period (A)", xlabel="ms",
                     xlim=(0.0, control_dt * 1e3))
        self.theta_on_line, = actions.plot([], [], label="θ_on (deg)", **kw)
        self.i_ref_line, = actions.plot([], [], label="i_ref (A)", **kw)
        actions.set(title="actions", xlabel="time (s)")
        self.torque_line, = torque.plot([], [], **kw)
        torque.set(title="mean torque (N·m)", xlabel="time (s)")
        self._legends = [speed.legend(fontsize=7, loc="upper right"),
                         currents.legend(fontsize=6, loc="upper right"),
                         actions.legend(fontsize=7, loc="upper right")]
        # (axes, its lines, the rows of its y data in self._cols; None: the phase currents)
        self._panels = ((speed, (self.v_ref_line, self.v_line), slice(1, 3)),
                        (currents, tuple(self.phase_lines), None),
                        (actions, (self.theta_on_line, self.i_ref_line), slice(3, 5)),
                        (torque, (self.torque_line,), slice(5, 6)))
        self.restart(duration)
        self.figure.tight_layout()  # once: every frame keeps this layout

    def restart(self, duration: float) -> None:
        """Start a fresh episode of ``duration`` (s): empty traces, time axes on [0, duration]."""
        if not (np.isfinite(duration) and duration > 0):
            raise ValueError(f"duration must be finite and > 0 (s), got {duration}")
        self._n = 0
        self._trace = np.zeros((0, TR_PHASE + len(self.phase_lines)))
        self._ylims: list[tuple[float, float] | None] = [None] * len(self._panels)
        self._background = None  # the cached figure without its lines; None: draw it anew
        for axes, _, rows in self._panels:
            axes.set_ylim(0.0, 1.0)
            if rows is not None:
                axes.set_xlim(0.0, duration)

    def update(self, history: Sequence[Sequence[float]], trace: np.ndarray | None) -> None:
        """Take the episode's ``history`` rows (only those new since the last call are read)
        and the sub-step ``trace`` of the last control period (rows laid out as in
        ``kernels.layout``: time in s, phase currents in A; ``None`` before the first step)."""
        rows = history[self._n:]
        if rows:
            n = self._n + len(rows)
            if n > self._cols.shape[1]:
                grown = np.zeros((len(PLOTTED), max(n, 2 * self._cols.shape[1])))
                grown[:, :self._n] = self._cols[:, :self._n]
                self._cols = grown
            self._cols[:, self._n:n] = np.asarray(rows)[:, self._index].T
            self._n = n
        if trace is not None:
            self._trace = trace

    def draw(self) -> np.ndarray | None:
        """Draw the figure; ``rgb_array``: the frame, (H, W, 3) uint8; ``human``: None."""
        t, v, v_ref, theta_on, i_ref, t_e = self._cols[:, :self._n]
        for line, y in ((self.v_ref_line, v_ref), (self.v_line, v),
                        (self.theta_on_line, theta_on), (self.i_ref_line, i_ref),
                        (self.torque_line, t_e)):
            line.set_data(t, y)
        tr = self._trace
        tr_ms = (tr[:, TR_TIME] - tr[0, TR_TIME]) * 1e3 if len(tr) else tr[:, TR_TIME]
        currents = tr[:, TR_PHASE:TR_PHASE + len(self.phase_lines)]
        for k, line in enumerate(self.phase_lines):
            line.set_data(tr_ms, currents[:, k])
        for k, (axes, _, rows) in enumerate(self._panels):
            data = currents if rows is None else self._cols[rows, :self._n]
            if data.size:
                lo, hi = float(data.min()), float(data.max())
                limits = nice_range(lo, hi) if rows is None else widen(self._ylims[k], lo, hi)
                if limits != self._ylims[k]:
                    self._ylims[k] = limits
                    axes.set_ylim(*limits)
                    self._background = None
        if not self._blit:
            import matplotlib.pyplot as plt

            self.figure.canvas.draw()
            plt.pause(0.001)
            return None
        canvas = self._canvas
        if self._background is None:
            canvas.draw()  # everything but the (animated) lines
            self._background = canvas.copy_from_bbox(self.figure.bbox)
            self._legend_boxes = [canvas.copy_from_bbox(legend.get_window_extent())
                                  for legend in self._legends]
        else:
            canvas.restore_region(self._background)
        for axes, lines, _ in self._panels:
            for line in lines:
                axes.draw_artist(line)
        for box in self._legend_boxes:  # the legends stay in front of the lines
            canvas.restore_region(box)
        return np.asarray(canvas.buffer_rgba())[:, :, :3].copy()

    def close(self) -> None:
        """Close the window (``human``; an ``rgb_array`` figure goes with this object)."""
        if self.mode == "human":
            import matplotlib.pyplot as plt

            plt.close(self.figure)
