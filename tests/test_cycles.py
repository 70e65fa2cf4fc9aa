"""The regulation cycles shipped as package data (UDDS, HWFET, US06, WLTC class 3b)."""

import gymnasium as gym
import numpy as np
import pytest

import ev_srm_env  # noqa: F401  (registers EVSRM-v0)
from ev_srm_env import reference as R

MILE = 1.609344  # km per mile
MPH = 1.609344  # km/h per mph

# The regulation's figures: duration (s), distance (km), top speed (km/h), peak acceleration
# (m/s²). Each figure is checked to half a unit of its last published digit, i.e. to the rounding
# of the figure itself: the files hold the regulation's second-by-second speeds, so their
# trapezoidal distance and their largest speed should round to the published numbers. Where the
# brief's km figure disagrees with the file, the published figure it derives from is used and the
# discrepancy is stated:
# * HWFET: EPA gives 10.26 mi, often quoted as 16.45 km, but 10.26 mi = 16.51 km. The file gives
#   16.507 km = 10.257 mi: it agrees with the miles, and 16.45 km is 0.35 % short of both.
# * US06: EPA gives 8.01 mi = 12.89 km; "12.8 km" is that truncated. The file gives 12.888 km =
#   8.008 mi. EPA gives the duration as 596 s or 600 s: the file runs 0–600 s (tested as 600 s);
#   its last motion is at 593 s and it is at rest from 594 s on (checked below), so the file
#   matches 596 s only as "the drive ends before 596 s", not as the schedule's length.
# * WLTC class 3b: GTR No. 15 gives 23 266 m and 131.3 km/h; the file's speeds are the GTR's km/h
#   (one decimal) divided by 3.6 and rounded to 1e-9 m/s, so the top is 131.3 km/h to 1e-8.
# Peak accelerations are EPA's 3.3, 3.2 and 8.4 mph/s and the GTR's 6 km/h per second.
CYCLES = {
    # name: (function, duration s, (distance, unit km, ± km), (top speed km/h, ± km/h), a_max)
    "udds": (R.udds, 1369.0, (11.99, 1.0, 0.005), (91.25, 0.005), 3.3 * MPH / 3.6),
    "hwfet": (R.hwfet, 765.0, (10.26, MILE, 0.005 * MILE), (96.4, 0.05), 3.2 * MPH / 3.6),
    "us06": (R.us06, 600.0, (8.01, MILE, 0.005 * MILE), (129.2, 0.05), 8.4 * MPH / 3.6),
    "wltc3b": (R.wltc3b, 1800.0, (23.266, 1.0, 0.0005), (131.3, 1e-6), 6.0 / 3.6),
}
FILES = {"udds": "udds.csv", "hwfet": "hwfet.csv", "us06": "us06.csv", "wltc3b": "wltc3b.csv"}


def _distance(scenario):
    return float(np.trapezoid(scenario.speed_v, scenario.speed_t))


def _accels(scenario):
    dt = np.diff(scenario.speed_t)
    return np.diff(scenario.speed_v)[dt > 0] / dt[dt > 0]


@pytest.mark.parametrize("name", list(CYCLES))
def test_unscaled_cycles_match_the_regulation(name):
    make, seconds, (dist, unit, tol), (kmh, kmh_tol), a_max = CYCLES[name]
    unscaled = make(speed_scale=1.0, time_scale=1.0)  # the regulation's own speeds and times
    assert unscaled.name == name
    assert unscaled.duration == seconds
    assert np.array_equal(np.diff(unscaled.speed_t), np.ones(int(seconds)))  # 1 Hz, from 0 s
    assert unscaled.speed_v[0] == 0.0 and unscaled.speed_v[-1] == 0.0  # from rest to rest
    assert _distance(unscaled) / 1000 == pytest.approx(dist * unit, abs=tol)
    assert unscaled.v_max * 3.6 == pytest.approx(kmh, abs=kmh_tol)
    assert np.max(_accels(unscaled)) == pytest.approx(a_max, rel=1e-4)  # the files round mph → m/s


def test_us06_runs_600_s_and_is_at_rest_from_594_s():
    s = R.us06(speed_scale=1.0, time_scale=1.0)
    moving = s.speed_t[s.speed_v > 0]
    assert moving[-1] == 593.0 and np.all(s.speed_v[s.speed_t >= 594] == 0)


@pytest.mark.parametrize("name", list(CYCLES))
def test_default_scaling_tops_out_at_0_6_m_s_with_the_regulation_accelerations(name):
    make, seconds, *_ = CYCLES[name]
    reg = make(speed_scale=1.0, time_scale=1.0)
    scaled = make()  # top speed to v_top = 0.6 m/s, time alike (kinematic)
    k = 0.6 / reg.v_max
    assert scaled.v_max == pytest.approx(0.6, rel=1e-12)
    assert scaled.duration == pytest.approx(seconds * k, rel=1e-12)
    assert np.allclose(_accels(scaled), _accels(reg), rtol=1e-9, atol=1e-12)
    assert np.max(_accels(scaled)) == pytest.approx(np.max(_accels(reg)), rel=1e-9)
    half = make(v_top=0.3)
    assert half.v_max == pytest.approx(0.3) and half.duration == pytest.approx(seconds * k / 2)
    with pytest.raises(ValueError, match="speed_scale"):
        make(time_scale=0.0)


@pytest.mark.parametrize("name", list(CYCLES))
def test_gym_make_runs_each_cycle(name):
    env = gym.make("EVSRM-v0", scenario=name)
    try:
        assert env.unwrapped.scenario.name == name
        obs, _ = env.reset(seed=0)
        assert np.all(np.isfinite(obs))
        for _ in range(3):
            obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
            assert np.all(np.isfinite(obs)) and np.isfinite(reward)
            assert not truncated
    finally:
        env.close()


def test_the_packaged_data_is_read_once_and_read_only():
    first = R._packaged_cycle("udds.csv")
    assert R._packaged_cycle("udds.csv") is first  # lru_cache: resets do not re-read
    with pytest.raises(ValueError):
        first[1][0] = 1.0  # the cached arrays cannot be changed under later callers
    assert R.udds().speed_v.flags.writeable  # a scenario's own arrays are copies


def _packaged_path(filename):
    from importlib.resources import files

    return files("ev_srm_env") / "data" / "cycles" / filename


@pytest.mark.parametrize("name", list(CYCLES))
def test_a_copy_reads_alike_and_a_changed_row_fails_the_checksum(name, tmp_path):
    filename = FILES[name]
    text = _packaged_path(filename).read_text(encoding="utf-8")
    intact = tmp_path / filename
    intact.write_text(text, encoding="utf-8")
    t, v = R.read_cycle_csv(intact)
    t0, v0 = R._packaged_cycle(filename)
    assert np.array_equal(t, t0) and np.array_equal(v, v0)
    crlf = tmp_path / f"crlf_{filename}"  # a Windows checkout hashes the same
    crlf.write_bytes(text.replace("\n", "\r\n").encode("utf-8"))
    assert np.array_equal(R.read_cycle_csv(crlf)[1], v0)

    lines = text.split("\n")
    k = lines.index("time_s,speed_mps") + 101  # the row of t = 100 s
    secs, mps = lines[k].split(",")
    assert secs == "100"
    lines[k] = f"{secs},{float(mps) + 0.001!r}"
    corrupted = tmp_path / f"corrupted_{filename}"
    corrupted.write_text("\n".join(lines), encoding="utf-8")
    with pytest.raises(ValueError, match=rf"corrupted_{filename}.*checksum"):
        R.read_cycle_csv(corrupted)


def test_a_file_without_its_checksum_line_is_refused(tmp_path):
    text = _packaged_path("hwfet.csv").read_text(encoding="utf-8")
    stripped = tmp_path / "hwfet.csv"
    stripped.write_text("".join(line for line in text.splitlines(keepends=True)
                                if not line.startswith("# data_sha256")), encoding="utf-8")
    with pytest.raises(ValueError, match="hwfet.csv.*data_sha256"):
        R.read_cycle_csv(stripped)
    headerless = tmp_path / "headerless.csv"
    headerless.write_text("# data_sha256: 00\n0,0\n1,0\n", encoding="utf-8")
    with pytest.raises(ValueError, match="headerless.csv.*time_s,speed_mps"):
        R.read_cycle_csv(headerless)


@pytest.mark.parametrize("name", list(CYCLES))
def test_the_files_name_their_source_and_licence(name):
    text = _packaged_path(FILES[name]).read_text(encoding="utf-8")
    comments = "\n".join(line for line in text.splitlines() if line.startswith("#"))
    for needed in ("fastsim 2.1.5", "PyPI", "fastsim/resources/cycles/", "Apache-2.0",
                   "Alliance for Sustainable Energy", "source_sha256:", "data_sha256:"):
        assert needed in comments
    assert ("UN GTR No. 15" if name == "wltc3b" else "US EPA") in comments
