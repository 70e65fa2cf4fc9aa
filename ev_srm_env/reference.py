"""Driving scenarios: a speed reference and the disturbances along it, in SI units.

A :class:`Scenario` holds breakpoints. The speed is piecewise linear; a step is two breakpoints
at the same time, and from that time on the later value holds. The extra load force, the
converter's angle shift and the grade are piecewise constant. Scenarios so far:

* :func:`paper_cycle`: the paper's Table 1, 12 s;
* :func:`paper_braking`: the paper's Table 2, 15 s;
* :func:`ece15`, :func:`eudc`, :func:`nedc`: the regulation cycles, from their breakpoints,
  scaled to the vehicle;
* :func:`udds`, :func:`hwfet`, :func:`us06` (US EPA) and :func:`wltc3b` (UN GTR No. 15, class
  3b): the regulation cycles sampled each second, from the package data
  ``ev_srm_env/data/cycles/*.csv`` (checksummed, see :func:`read_cycle_csv`), scaled alike;
* :func:`from_arrays` and :func:`from_csv`: a user's own speed profile.

* :func:`random_scenario`: seeded random profiles within the vehicle's limits (steps, ramps,
  cruises, stops), optionally with random grade and extra-load events (the env's ``random``
  scenario, drawn from its ``np_random``).
"""

from __future__ import annotations

import functools
import hashlib
import importlib.resources
import math
import os
import re
from typing import NamedTuple

import numpy as np

from . import _validate as V
from ._validate import MAX_DURATION_S, MAX_SPEED, ArgumentTypeError
from .faults import MAX_PHASES, PHASE_FAULTS, fault_word

DEG = math.pi / 180


_NO_FAULTS = np.zeros(1)
_NO_FAULTS.setflags(write=False)  # the shared default of a Scenario built without fault events


class Scenario(NamedTuple):
    """Breakpoints of a driving scenario (SI). Build one with the functions of this module."""

    name: str
    duration: float
    """Episode length (s)."""
    speed_t: np.ndarray
    """Speed breakpoint times (s), non-decreasing from 0; a repeated time is a step."""
    speed_v: np.ndarray
    """Reference speed at the breakpoints (m/s), ≥ 0."""
    load_t: np.ndarray
    """Times (s) from which each extra load force holds, increasing from 0."""
    load_f: np.ndarray
    """Extra load force (N), ≥ 0, opposing motion like a brake."""
    offset_t: np.ndarray
    """Times (s) from which each angle shift holds, increasing from 0."""
    offset: np.ndarray
    """Angle shift delaying the excitation (rad), as a lagging position sensor."""
    grade_t: np.ndarray
    """Times (s) from which each grade holds, increasing from 0."""
    grade: np.ndarray
    """Road grade φ (rad), positive uphill."""
    fault_t: np.ndarray = _NO_FAULTS
    """Times (s) from which each phase-fault word holds, increasing from 0."""
    fault: np.ndarray = _NO_FAULTS
    """Phase-fault words (:func:`ev_srm_env.faults.fault_word`; 0 = every phase healthy)."""

    def speed(self, t):
        """Reference speed (m/s) at time(s) ``t`` (s), a float or an array; after the end, the
        last value."""
        tt = np.asarray(t, dtype=float)
        tb, vb = self.speed_t, self.speed_v
        # the last breakpoint at or before t (side="right": a step's later value holds from t on)
        k = np.clip(np.searchsorted(tb, tt, side="right") - 1, 0, tb.size - 1)
        k1 = np.minimum(k + 1, tb.size - 1)
        span = tb[k1] - tb[k]
        w = np.clip((tt - tb[k]) / np.where(span > 0, span, 1.0), 0.0, 1.0) * (span > 0)
        out = vb[k] + w * (vb[k1] - vb[k])
        return float(out) if out.ndim == 0 else out

    def disturbances(self, t):
        """Extra load (N), angle shift (rad) and grade (rad) holding at time(s) ``t`` (s):
        floats for a float, arrays for an array."""
        tt = np.asarray(t, dtype=float)

        def held(times, values):
            out = values[np.maximum(np.searchsorted(times, tt, side="right") - 1, 0)]
            return float(out) if out.ndim == 0 else out

        return (held(self.load_t, self.load_f), held(self.offset_t, self.offset),
                held(self.grade_t, self.grade))

    def faults_at(self, t):
        """The phase-fault word holding at time(s) ``t`` (s): a float for a float, an array for
        an array (words are integers held as floats, as the kernels take them)."""
        tt = np.asarray(t, dtype=float)
        out = self.fault[np.maximum(np.searchsorted(self.fault_t, tt, side="right") - 1, 0)]
        return float(out) if out.ndim == 0 else out

    @property
    def faulted(self) -> bool:
        """Whether any phase fault occurs."""
        return bool(np.any(self.fault != 0))

    @property
    def v_max(self) -> float:
        """Largest reference speed (m/s)."""
        return float(self.speed_v.max())


def make_scenario(name: str, duration: float, speed_t, speed_v, load=((0.0, 0.0),),
                  offset=((0.0, 0.0),), grade=((0.0, 0.0),), faults=((0.0, 0),)) -> Scenario:
    """A validated :class:`Scenario`. ``load``, ``offset`` and ``grade`` are sequences of
    (from time s, value) pairs in N, rad and rad; ``faults`` of (from time s, phase faults)
    pairs, the faults a mapping such as ``{1: "open"}`` or a word
    (:func:`ev_srm_env.faults.fault_word`; the env checks the phases against its motor's).
    The duration is at most
    :data:`~ev_srm_env._validate.MAX_DURATION_S` (3600 s), the speeds at most
    :data:`~ev_srm_env._validate.MAX_SPEED` (100 m/s). Raises ``ValueError`` (``TypeError`` for
    a wrong type) naming what is wrong."""
    duration = V.number("scenario duration", duration, lo=0.0, lo_open=True, hi=MAX_DURATION_S,
                        unit="s")
    st = V.numbers_array("speed time", speed_t, finite=False)
    sv = V.numbers_array("speed", speed_v, finite=False)
    if st.ndim != 1 or st.shape != sv.shape or st.size < 2:
        raise ValueError(f"speed time and speed must be 1-D of one length ≥ 2, got shapes "
                         f"{st.shape} and {sv.shape}")
    if not (np.all(np.isfinite(st)) and np.all(np.isfinite(sv))):
        raise ValueError("speed profile contains non-finite values")
    if st[0] != 0.0 or np.any(np.diff(st) < 0):
        raise ValueError("speed profile times must start at 0 s and never decrease")
    if np.any(sv < 0):
        raise ValueError(f"reference speed must be ≥ 0 m/s (forward driving), min {sv.min()}")
    if np.any(sv > MAX_SPEED):
        raise ValueError(f"reference speed must be ≤ {MAX_SPEED} m/s, max {sv.max()}")
    pieces = []
    for label, pairs, minimum in (("load", load, 0.0), ("offset", offset, None),
                                  ("grade", grade, None)):
        table = V.numbers_array(label, pairs, finite=False)
        if table.ndim != 2 or table.shape[1] != 2 or table.shape[0] < 1:
            raise ValueError(f"{label} must be a sequence of (time, value) pairs")
        times, values = table[:, 0], table[:, 1]
        if not np.all(np.isfinite(table)) or times[0] != 0.0 or np.any(np.diff(times) <= 0):
            raise ValueError(f"{label} times must be finite, start at 0 s and increase")
        if minimum is not None and np.any(values < minimum):
            raise ValueError(f"{label} values must be ≥ {minimum}, got {values.min()}")
        if label == "grade" and np.any(np.abs(values) >= 0.5 * math.pi):
            raise ValueError("grade values must be within (−π/2, π/2) rad")
        pieces += [times, values]
    pieces += _fault_events(faults)
    return Scenario(name, float(duration), st, sv, *pieces)


def _fault_events(faults) -> list[np.ndarray]:
    """Times and words of ``faults``, (time, mapping or word) pairs, checked."""
    if isinstance(faults, (str, bytes)) or not hasattr(faults, "__len__") or len(faults) < 1:
        raise ValueError(f"faults must be a non-empty sequence of (time, faults) pairs, got "
                         f"{faults!r}")
    times, words = [], []
    for pair in faults:
        if isinstance(pair, (str, bytes)) or not hasattr(pair, "__len__") or len(pair) != 2:
            raise ValueError(f"faults must be (time, faults) pairs, got {pair!r}")
        t, f = pair
        times.append(V.number("fault time", t, lo=0.0, unit="s"))
        if isinstance(f, (float, np.floating, np.integer)) and not isinstance(f, bool):
            if not float(f).is_integer():
                raise ValueError(f"a fault word must be an integer, got {f!r}")
            f = int(f)  # a word, e.g. read back from a Scenario's array
        words.append(float(fault_word(f)))
    tt = np.array(times)
    if tt[0] != 0.0 or np.any(np.diff(tt) <= 0):
        raise ValueError("fault times must start at 0 s and increase")
    return [tt, np.array(words)]


def check_scenario(scenario: Scenario) -> Scenario:
    """``scenario`` checked as :func:`make_scenario` checks a new one (for a :class:`Scenario`
    built by hand); raises ``ValueError`` naming what is wrong."""
    if not isinstance(scenario, Scenario):
        raise ArgumentTypeError(f"scenario must be a Scenario, got {type(scenario).__name__}")
    s = scenario
    pairs = [V.numbers_array(f"scenario {name}", values, ndim=1, finite=False)
             for name, values in (("load_t", s.load_t), ("load_f", s.load_f),
                                  ("offset_t", s.offset_t), ("offset", s.offset),
                                  ("grade_t", s.grade_t), ("grade", s.grade),
                                  ("fault_t", s.fault_t), ("fault", s.fault))]
    for k in range(0, 8, 2):
        if pairs[k].shape != pairs[k + 1].shape:
            raise ValueError(f"scenario disturbance times and values differ in length: "
                             f"{pairs[k].shape} and {pairs[k + 1].shape}")
    checked = make_scenario(s.name, s.duration, s.speed_t, s.speed_v,
                            load=np.column_stack(pairs[0:2]), offset=np.column_stack(pairs[2:4]),
                            grade=np.column_stack(pairs[4:6]),
                            faults=list(zip(pairs[6].tolist(), pairs[7].tolist(), strict=True)))
    return checked if isinstance(s.name, str) else checked._replace(name=str(s.name))


def paper_cycle() -> Scenario:
    """The paper's Table 1, 12 s. Stopped to 1 s, a step to 0.3 m/s at 1 s and a cruise to 3.5 s,
    a step to 0.6 m/s (the maximum velocity of eq 8) at 3.5 s and a cruise to 7 s, then a linear
    deceleration to a stop at 11 s, held stopped to 12 s (the table says only "deceleration and
    stopping" for 7–12 s)."""
    return make_scenario("paper_cycle", 12.0, [0, 1, 1, 3.5, 3.5, 7, 11, 12],
                         [0, 0, 0.3, 0.3, 0.6, 0.6, 0, 0])


def paper_braking(cruise: float = 0.38) -> Scenario:
    """The paper's Table 2, 15 s: stopped to 1 s, then a cruise at ``cruise`` m/s. An extra load
    of 60 N acts over 4.5–14 s, and the angle shift delaying the excitation is 20° over 10–12 s
    and 30° over 12–14 s.

    The paper gives no cruise speed. 0.38 m/s is the project's choice: there the proposed
    controller holds the speed under the 60 N load (76 N with the road load, about 0.79 N·m at
    the motor with the drivetrain drag) while the fixed-angle one sags. The sensitivity study
    (``python scripts/sensitivity.py``) finds claim 6 holding at 0.38–0.50 m/s and failing at
    0.34 and below, where the fixed-angle controller sags by less than 0.03 m/s: 0.38 is at the
    window's lower edge.
    """
    return make_scenario("paper_braking", 15.0, [0, 1, 1, 15], [0, 0, cruise, cruise],
                         load=[(0, 0), (4.5, 60), (14, 0)],
                         offset=[(0, 0), (10, 20 * DEG), (12, 30 * DEG), (14, 0)])


def from_arrays(time, speed, name: str = "custom") -> Scenario:
    """A user's speed profile: times (s) from 0, non-decreasing, and speeds (m/s) ≥ 0; piecewise
    linear, with no disturbances. The duration is the last time."""
    t = V.numbers_array("time", time, ndim=1)
    if t.size < 2:
        raise ValueError("time must be a 1-D array of at least 2 finite values")
    return make_scenario(name, float(t[-1]), t, speed)


def from_csv(path: str | os.PathLike) -> Scenario:
    """A user's speed profile from a CSV file (UTF-8, a byte-order mark allowed) with the header
    ``time_s,speed_mps``, then one ``time,speed`` row per breakpoint (blank lines skipped).
    Raises ``ValueError`` naming the file and the line of a bad row."""
    path = os.fspath(path)
    with open(path, encoding="utf-8-sig") as fh:  # -sig: a leading byte-order mark is dropped
        lines = fh.read().splitlines()
    header = [h.strip() for h in lines[0].split(",")] if lines else []
    if header != ["time_s", "speed_mps"]:
        raise ValueError(f"{path}: header must be 'time_s,speed_mps', got {','.join(header)!r}")
    rows: list[tuple[float, float]] = []
    for n, line in enumerate(lines[1:], start=2):
        if not line.strip():
            continue
        cells = line.split(",")
        try:
            if len(cells) != 2:
                raise ValueError
            t, v = float(cells[0]), float(cells[1])
        except ValueError:
            raise ValueError(f"{path}: line {n} must be two numbers 'time_s,speed_mps', got "
                             f"{line!r}") from None
        if not (math.isfinite(t) and math.isfinite(v) and 0.0 <= v <= MAX_SPEED
                and 0.0 <= t <= MAX_DURATION_S and (not rows or t >= rows[-1][0])):
            raise ValueError(f"{path}: line {n}: times must be finite, from 0 to "
                             f"{MAX_DURATION_S} s (the duration's bound) and never decrease, "
                             f"speeds in [0, {MAX_SPEED}] m/s; got {line!r}")
        rows.append((t, v))
    if len(rows) < 2:
        raise ValueError(f"{path}: needs at least 2 rows after the header, got {len(rows)}")
    data = np.array(rows)
    return from_arrays(data[:, 0], data[:, 1], name=os.path.splitext(os.path.basename(path))[0])


# --- regulation cycles (UN ECE R83 / Directive 70/220/EEC), (time s, speed km/h) ------------
# ECE-15 elementary urban cycle, 195 s. Gear changes hold the speed, except the one at 176–178 s,
# which already decelerates: the following −0.86 m/s² over 7 s ends at 10 km/h only from
# 10 + 0.86·7·3.6 = 31.67 km/h. The phases then add up to 1.014 km (the regulation: 1.013 km).
_ECE15 = ((0, 0), (11, 0), (15, 15), (23, 15), (25, 10), (28, 0), (49, 0), (54, 15), (56, 15),
          (61, 32), (85, 32), (93, 10), (96, 0), (117, 0), (122, 15), (124, 15), (133, 35),
          (135, 35), (143, 50), (155, 50), (163, 35), (176, 35), (178, 10 + 0.86 * 7 * 3.6),
          (185, 10), (188, 0), (195, 0))
# EUDC extra-urban cycle, 400 s, 6.955 km, 120 km/h
_EUDC = ((0, 0), (20, 0), (25, 15), (27, 15), (36, 35), (38, 35), (46, 50), (48, 50), (61, 70),
         (111, 70), (119, 50), (188, 50), (201, 70), (251, 70), (286, 100), (316, 100),
         (336, 120), (346, 120), (362, 80), (370, 50), (380, 0), (400, 0))


def _kmh_points(points) -> tuple[np.ndarray, np.ndarray]:
    """(time s, speed km/h) breakpoints as arrays of time (s) and speed (m/s)."""
    t, v_kmh = np.array(points, dtype=float).T
    return t, v_kmh / 3.6


def _regulation(name: str, t: np.ndarray, v: np.ndarray, v_top: float,
                speed_scale: float | None, time_scale: float | None) -> Scenario:
    """The cycle of times ``t`` (s) and speeds ``v`` (m/s) scaled: v(t) = k_v·v_reg(t/k_t), with
    k_v = ``speed_scale`` (default: the cycle's top speed maps to ``v_top`` m/s) and
    k_t = ``time_scale`` (default k_v, kinematic scaling, which keeps the regulation's
    accelerations). The duration is the cycle's last time, scaled."""
    k_v = v_top / v.max() if speed_scale is None else float(speed_scale)
    k_t = k_v if time_scale is None else float(time_scale)
    if not (math.isfinite(k_v) and k_v > 0 and math.isfinite(k_t) and k_t > 0):
        raise ValueError(f"speed_scale and time_scale must be > 0, got {speed_scale!r}, "
                         f"{time_scale!r}")
    return make_scenario(name, float(t[-1] * k_t), t * k_t, v * k_v)


def ece15(v_top: float = 0.6, speed_scale: float | None = None,
          time_scale: float | None = None) -> Scenario:
    """ECE-15 urban cycle (195 s, 1.013 km, 50 km/h in the regulation), scaled to the vehicle:
    by default 50 km/h becomes ``v_top`` (eq 8's 0.6 m/s) and time scales alike (kinematic)."""
    return _regulation("ece15", *_kmh_points(_ECE15), v_top, speed_scale, time_scale)


def eudc(v_top: float = 0.6, speed_scale: float | None = None,
         time_scale: float | None = None) -> Scenario:
    """EUDC extra-urban cycle (400 s, 6.955 km, 120 km/h), scaled as :func:`ece15`."""
    return _regulation("eudc", *_kmh_points(_EUDC), v_top, speed_scale, time_scale)


def nedc(v_top: float = 0.6, speed_scale: float | None = None,
         time_scale: float | None = None) -> Scenario:
    """NEDC = 4 × ECE-15 + EUDC (1180 s, 11.007 km, 120 km/h), scaled as :func:`ece15`."""
    points = []
    for n in range(4):
        points += [(t + 195 * n, v) for t, v in _ECE15[(1 if n else 0):]]
    points += [(t + 780, v) for t, v in _EUDC[1:]]
    return _regulation("nedc", *_kmh_points(points), v_top, speed_scale, time_scale)


# --- regulation cycles sampled each second: package data ev_srm_env/data/cycles/*.csv ----------
# Each file has '#' comment lines naming its source, licence and checksums ('# key: value'), then
# the header 'time_s,speed_mps' and one row per second, the source's numbers verbatim.
_KEY = re.compile(r"#\s?(\w+):\s*(.*)")


def _parse_cycle(text: str, origin: str) -> tuple[np.ndarray, np.ndarray]:
    """Times (s) and speeds (m/s) of a cycle file's text; ``origin`` names the file in errors.
    The rows must hash to the comment header's ``data_sha256``: SHA-256 of the rows after the
    header line, UTF-8, each ending in a line feed (a CRLF checkout hashes the same)."""
    lines = [line.rstrip("\r") for line in text.split("\n")]
    meta: dict[str, str] = {}
    k = 0
    while k < len(lines) and lines[k].startswith("#"):
        match = _KEY.fullmatch(lines[k])
        if match:
            meta[match[1]] = match[2].strip()
        k += 1
    if k == len(lines) or lines[k].replace(" ", "") != "time_s,speed_mps":
        got = lines[k] if k < len(lines) else "end of file"
        raise ValueError(f"{origin}: after the comments the header must be 'time_s,speed_mps', "
                         f"got {got!r}")
    rows = [line for line in lines[k + 1:] if line.strip()]
    expected = meta.get("data_sha256")
    if expected is None:
        raise ValueError(f"{origin}: no '# data_sha256: <hex>' line in the comment header")
    digest = hashlib.sha256("".join(row + "\n" for row in rows).encode("utf-8")).hexdigest()
    if digest != expected.lower():
        raise ValueError(f"{origin}: data rows fail their checksum (data_sha256 {expected}, the "
                         f"rows hash to {digest}); the file is corrupted or was edited")
    try:
        data = np.array([[float(x) for x in row.split(",")] for row in rows], dtype=float)
    except ValueError as exc:
        raise ValueError(f"{origin}: unreadable numbers: {exc}") from None
    if data.ndim != 2 or data.shape[0] < 2 or data.shape[1] != 2:
        raise ValueError(f"{origin}: needs at least 2 rows of 2 columns (time_s, speed_mps)")
    t, v = data[:, 0].copy(), data[:, 1].copy()
    if not (np.all(np.isfinite(data)) and t[0] == 0.0 and np.all(np.diff(t) > 0)
            and np.all(v >= 0)):
        raise ValueError(f"{origin}: times must start at 0 s and increase, speeds be finite and "
                         f"≥ 0 m/s")
    t.flags.writeable = v.flags.writeable = False  # cached arrays: shared by every caller
    return t, v


def read_cycle_csv(path: str | os.PathLike) -> tuple[np.ndarray, np.ndarray]:
    """Times (s) and speeds (m/s) of a checksummed cycle file like the package's
    ``data/cycles/*.csv``. Raises ``ValueError`` naming the file if its header is malformed or
    its data rows do not match the ``data_sha256`` of its comment header."""
    path = os.fspath(path)
    with open(path, encoding="utf-8") as fh:
        return _parse_cycle(fh.read(), path)


@functools.lru_cache(maxsize=8)  # the four files, with room for more
def _packaged_cycle(filename: str) -> tuple[np.ndarray, np.ndarray]:
    """A package data cycle, read and verified once per process (env resets reuse it)."""
    resource = importlib.resources.files("ev_srm_env") / "data" / "cycles" / filename
    return _parse_cycle(resource.read_text(encoding="utf-8"), f"ev_srm_env/data/cycles/{filename}")


def udds(v_top: float = 0.6, speed_scale: float | None = None,
         time_scale: float | None = None) -> Scenario:
    """US EPA UDDS urban cycle (FTP-72: 1369 s, 11.99 km, 91.25 km/h in the regulation), scaled
    as :func:`ece15`: by default 91.25 km/h becomes ``v_top`` m/s, 1369 s become 32.4 s."""
    return _regulation("udds", *_packaged_cycle("udds.csv"), v_top, speed_scale, time_scale)


def hwfet(v_top: float = 0.6, speed_scale: float | None = None,
          time_scale: float | None = None) -> Scenario:
    """US EPA HWFET highway cycle (765 s, 16.45 km as EPA states it, 10.26 mi = 16.51 km, which
    the data give; 96.4 km/h), scaled as :func:`ece15`: by default 765 s become 17.1 s."""
    return _regulation("hwfet", *_packaged_cycle("hwfet.csv"), v_top, speed_scale, time_scale)


def us06(v_top: float = 0.6, speed_scale: float | None = None,
         time_scale: float | None = None) -> Scenario:
    """US EPA US06 aggressive cycle (600 s with the final stop, 596 s of driving; 8.01 mi =
    12.89 km, often quoted as 12.8 km; 129.2 km/h; peak acceleration 3.76 m/s²), scaled as
    :func:`ece15`: by default 600 s become 10.0 s, still at 3.76 m/s²."""
    return _regulation("us06", *_packaged_cycle("us06.csv"), v_top, speed_scale, time_scale)


def wltc3b(v_top: float = 0.6, speed_scale: float | None = None,
           time_scale: float | None = None) -> Scenario:
    """WLTC class 3b of UN GTR No. 15, low + medium + high + extra-high phases (1800 s,
    23.27 km, 131.3 km/h), scaled as :func:`ece15`: by default 1800 s become 29.6 s."""
    return _regulation("wltc3b", *_packaged_cycle("wltc3b.csv"), v_top, speed_scale, time_scale)


RANDOMIZE = ("grade", "load", "wind", "mass", "shift", "fault")
"""Every randomisation the ``random`` scenario knows."""
DISTURBANCES = ("grade", "load", "wind", "mass", "shift")
"""The five randomisations of the benchmark's splits (:mod:`ev_srm_env.splits`): all but the
phase faults, which are for fault-tolerant control and opt-in."""
FAULT_PROBABILITY = 0.5
"""Share of the ``fault``-randomised profiles that have a phase fault."""


DRIVE_A_MAX = 1.5
"""m/s²: the largest acceleration of :func:`random_scenario`'s drive segments. Assumed: above
the validation cycles' peaks (ECE-15 1.04 m/s², EUDC 0.83 m/s²), so that training covers
brisker drives than it is selected on."""


def _drive_segment(rng: np.random.Generator, t: float, length: float, v: float, v_top: float,
                   times: list[float], speeds: list[float]) -> float:
    """Append the breakpoints (s, m/s) of one drive segment of ``length`` s starting at time
    ``t`` and speed ``v`` to ``times`` and ``speeds``; returns the speed at its end."""
    end = t + length
    a = 0.0
    while t < end - 1e-9:
        dt = min(float(rng.uniform(0.02, 0.1)), end - t)
        a = min(max(a + float(rng.normal(0.0, 0.3)), -DRIVE_A_MAX), DRIVE_A_MAX)
        v_new = min(max(v + a * dt, 0.0), v_top)
        if v_new in (0.0, v_top):
            a = 0.0
        t, v = t + dt, v_new
        times.append(t)
        speeds.append(v)
    return v


def random_scenario(rng: np.random.Generator, duration: float = 20.0, v_top: float = 0.6,
                    a_max: float = 1.0, randomize: tuple[str, ...] = (),
                    drive: float = 0.0, phases: int = 4) -> Scenario:
    """A random driving profile of ``duration`` s drawn from ``rng`` (the env's ``np_random``).

    Stopped for 0.2–1 s, then segments of 0.5–3 s, each one of the following:
    - a step to a new speed;
    - a ramp to a new speed at 0.1–``a_max`` m/s²;
    - a cruise at the current speed;
    - a stop (20 % of segments).
    New speeds are uniform in [0.05, ``v_top``] m/s.

    With ``drive`` > 0 that share of the segments is instead a regulation-like drive, as the
    regulation cycles are once scaled (kinematically, which keeps their accelerations): a
    piecewise-linear speed with breakpoints every 20–100 ms whose acceleration walks randomly
    (steps of σ = 0.3 m/s² per breakpoint, held within ±:data:`DRIVE_A_MAX` m/s² and the speed
    within [0, ``v_top``]). ``drive`` = 0 (the default) draws exactly the profiles it always
    has: the segment kinds are drawn as before, and the drives' draws come only when asked.

    ``randomize`` may name ``grade`` (piecewise constant, |φ| ≤ 0.03 rad, changing every 2–6 s),
    ``load`` (extra-load events of 10–60 N lasting 0.5–3 s) and ``shift`` (angle-shift events
    of 5–35° lasting 0.5–3 s, like ``paper_braking``'s: a position-sensor offset) and ``fault``
    (in :data:`FAULT_PROBABILITY` of the profiles one of the ``phases`` phases fails, open,
    stuck off or stuck on alike, at a time uniform in the middle 80 % of the profile, for good:
    :mod:`ev_srm_env.faults`; it draws after the others, so the profile stays the same, but
    the env's later draws of mass and wind move on). ``wind`` and
    ``mass`` are vehicle parameters, which the env draws. Each switch draws after the ones
    before it in this list, so enabling ``shift`` leaves the rest of a seed's profile as it was.
    """
    unknown = set(randomize) - set(RANDOMIZE)
    if unknown:
        raise ValueError(f"unknown randomize switches {sorted(unknown)}; use {RANDOMIZE}")
    drive = V.number("random_scenario: drive", drive, lo=0.0, hi=1.0)
    duration = V.number("random_scenario: duration", duration, lo=1.0, hi=MAX_DURATION_S,
                        unit="s")
    v_top = V.number("random_scenario: v_top", v_top, lo=0.0, lo_open=True, hi=MAX_SPEED)
    a_max = V.number("random_scenario: a_max", a_max, lo=0.0, lo_open=True)
    top = MAX_PHASES if "fault" in randomize else 10_000  # a fault word holds 16 phases
    if isinstance(phases, bool) or not isinstance(phases, (int, np.integer)) or not (
            2 <= phases <= top):
        raise ValueError(f"random_scenario: phases must be an integer in [2, {top}], got "
                         f"{phases!r}")
    t = float(rng.uniform(0.2, 1.0))
    times, speeds = [0.0, t], [0.0, 0.0]
    v = 0.0
    while t < duration:
        seg = min(float(rng.uniform(0.5, 3.0)), duration - t)
        kind = int(rng.choice(4, p=[0.3, 0.3, 0.2, 0.2]))  # step, ramp, cruise, stop
        if drive > 0.0 and float(rng.uniform()) < drive:  # a regulation-like drive instead
            v = _drive_segment(rng, t, seg, v, v_top, times, speeds)
            t += seg
            continue
        if kind in (0, 3):  # a step (to zero for a stop): two breakpoints at one time
            v = 0.0 if kind == 3 else float(rng.uniform(0.05, v_top))
            times.append(t)
            speeds.append(v)
        elif kind == 1:  # a ramp; if the segment is too short it ends part-way
            target = float(rng.uniform(0.05, v_top))
            accel = float(rng.uniform(0.1, a_max))
            ramp = min(abs(target - v) / accel, seg)
            v += math.copysign(accel * ramp, target - v)
            times.append(t + ramp)
            speeds.append(v)
        t += seg
        times.append(t)
        speeds.append(v)
    load, grade = [(0.0, 0.0)], [(0.0, 0.0)]
    if "load" in randomize:
        t = float(rng.uniform(1.0, 4.0))
        while t < duration:
            length = float(rng.uniform(0.5, 3.0))
            load += [(t, float(rng.uniform(10.0, 60.0))), (t + length, 0.0)]
            t += length + float(rng.uniform(1.0, 5.0))
    if "grade" in randomize:
        t = float(rng.uniform(2.0, 6.0))
        while t < duration:
            grade.append((t, float(rng.uniform(-0.03, 0.03))))
            t += float(rng.uniform(2.0, 6.0))
    offset = [(0.0, 0.0)]
    if "shift" in randomize:
        t = float(rng.uniform(1.0, 5.0))
        while t < duration:
            length = float(rng.uniform(0.5, 3.0))
            offset += [(t, float(rng.uniform(5.0, 35.0)) * DEG), (t + length, 0.0)]
            t += length + float(rng.uniform(2.0, 6.0))
    faults: list[tuple[float, dict[int, str] | int]] = [(0.0, 0)]
    if "fault" in randomize and float(rng.uniform()) < FAULT_PROBABILITY:
        kinds = [k for k in PHASE_FAULTS if k != "healthy"]
        at = float(rng.uniform(0.1, 0.9)) * duration
        faults.append((at, {int(rng.integers(phases)): kinds[int(rng.integers(len(kinds)))]}))
    return make_scenario("random", float(duration), times, speeds, load=load, grade=grade,
                         offset=offset, faults=faults)


SCENARIOS = {"paper_cycle": paper_cycle, "paper_braking": paper_braking, "ece15": ece15,
             "eudc": eudc, "nedc": nedc, "udds": udds, "hwfet": hwfet, "us06": us06,
             "wltc3b": wltc3b}


def get_scenario(name: str) -> Scenario:
    """The scenario called ``name`` (one of :data:`SCENARIOS`)."""
    try:
        return SCENARIOS[name]()
    except KeyError:
        raise ValueError(f"unknown scenario {name!r}; choose one of {sorted(SCENARIOS)} or pass "
                         f"a Scenario") from None
