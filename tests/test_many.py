"""Sweeps and evaluations through any map (issue 14's first step): the builtin, a thread pool
and a process pool give what the serial path gives, to the bit."""

from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor

import numpy as np
import pytest

from agents.evaluate import evaluate, evaluate_many
from ev_srm_env.params import paper_1hp_8_6
from ev_srm_env.reference import from_arrays
from ev_srm_env.steady_state import build_control_tables, build_control_tables_many

pytestmark = pytest.mark.slow
SHORT = from_arrays([0.0, 0.1, 0.3], [0.0, 0.3, 0.3], name="short")
GRID = {"speed_rpm": (100.0, 400.0), "theta_on_deg": (-5.0, 0.0), "i_ref": (2.0, 6.0),
        "torque_cmd": (0.5, 1.0, 2.0)}


def _designs():
    base = paper_1hp_8_6()
    return [base, base._replace(motor=base.motor._replace(r_s=base.motor.r_s * 1.5))]


def _same_tables(a, b) -> bool:
    """Every array of two ControlTables equal (the sweeps', the selection's, the fingerprint)."""
    parts = [(x, y) for x, y in zip(a, b, strict=True)]
    arrays = [(u, v) for x, y in parts if not isinstance(x, np.ndarray)
              for u, v in zip(x, y, strict=True)]
    arrays += [(x, y) for x, y in parts if isinstance(x, np.ndarray)]
    return all(np.array_equal(np.asarray(u), np.asarray(v)) for u, v in arrays)


def test_a_design_sweep_gives_the_serial_tables_through_any_map():
    from ev_srm_env import Plant

    serial = [build_control_tables(Plant(p), **GRID) for p in _designs()]
    assert not np.array_equal(serial[0].proposed.torque, serial[1].proposed.torque)
    with ThreadPoolExecutor(2) as threads, ProcessPoolExecutor(2) as processes:
        for mapper in (map, threads.map, processes.map):
            got = build_control_tables_many(_designs(), map=mapper, **GRID)
            assert len(got) == 2 and all(_same_tables(g, s) for g, s in zip(got, serial,
                                                                              strict=True))
    with pytest.raises(TypeError, match="PlantParams"):
        build_control_tables_many([paper_1hp_8_6(), "8/6"], **GRID)
    with pytest.raises(ValueError, match="speeds"):
        build_control_tables_many(_designs(), speeds=(1.0,))


def test_evaluations_give_the_serial_results_through_any_map():
    jobs = [("lut", SHORT, (0, 1)), ("fixed", SHORT, (2,), {"episode_s": 5.0}), ("lut", SHORT)]
    serial = [evaluate(j[0], j[1], seeds=j[2] if len(j) > 2 else (0,),
                       env_kwargs=j[3] if len(j) > 3 else None) for j in jobs]
    with ThreadPoolExecutor(2) as threads, ProcessPoolExecutor(2) as processes:
        for mapper in (map, threads.map, processes.map):
            got = evaluate_many(jobs, map=mapper)
            for (m, recs), (m0, recs0) in zip(got, serial, strict=True):
                assert {k: v for k, v in m.items() if k != "t98"} == {
                    k: v for k, v in m0.items() if k != "t98"} and m["t98"] == m0["t98"]
                for r, r0 in zip(recs, recs0, strict=True):
                    assert all(np.array_equal(r[k], r0[k]) for k in r0 if k not in (
                        "fault", "scenario")) and r["fault"] == r0["fault"]
    with pytest.raises(ValueError, match="job 0"):
        evaluate_many([("lut",)])
    with pytest.raises(ValueError, match="job 0: seeds"):
        evaluate_many([("lut", SHORT, 3)])
