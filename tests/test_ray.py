"""Scale-out on a local Ray bound to 127.0.0.1 (issue 14): a 2-trial Ray Tune run, a 2-design
sweep and a 2-cycle evaluation, each equal to the serial path's result. Needs the ``ray``
extra (``scripts/_setup.sh`` installs it, so CI runs these); skipped without it."""

import json

import numpy as np
import pytest

pytest.importorskip("ray", reason='the ray extra: pip install "ev-srm-env[ray]"')
pytest.importorskip("optuna", reason='the ray extra: pip install "ev-srm-env[ray]"')

from agents import distributed  # noqa: E402
from agents.evaluate import evaluate, evaluate_many  # noqa: E402
from ev_srm_env.params import paper_1hp_8_6  # noqa: E402
from ev_srm_env.steady_state import build_control_tables_many  # noqa: E402

pytestmark = pytest.mark.slow
COARSE = {"speed_rpm": (100.0, 400.0), "theta_on_deg": (-5.0, 0.0), "i_ref": (2.0, 6.0),
          "torque_cmd": (0.5, 1.0, 2.0)}
TRIAL = {"algo": "ppo", "n_envs": 2, "env_kwargs": {"episode_s": 2.0}, "timesteps": 1024,
         "eval_freq": 512, "hyperparams": {"n_steps": 256, "batch_size": 256, "n_epochs": 1}}


def test_a_two_trial_tune_run_reports_what_a_serial_training_gives(tmp_path):
    """ev-srm-tune with 2 trials on a local Ray (ASHA, Optuna): its table, its figure, each
    trial's run folder named by its trial id, and each trial's validation scores those of
    agents.train.train run serially with the trial's config."""
    from agents.commands import tune
    from agents.train import train

    out = tmp_path / "tune"
    argv = ["--samples", "2", "--cpus", "2", "--timesteps", str(TRIAL["timesteps"]),
            "--eval-freq", str(TRIAL["eval_freq"]), "--out", str(out), "--quiet",
            "--train", json.dumps({k: v for k, v in TRIAL.items()
                                   if k not in ("timesteps", "eval_freq")})]
    assert tune.main(argv) == 0
    assert (out / "tune.png").stat().st_size > 0 and "stopped early" in (
        out / "trials.md").read_text()
    with open(out / "trials.csv") as f:
        header, *rows = [line.rstrip("\n").split(",") for line in f]
    assert len(rows) == 2 and header[:3] == ["trial", "score", "timesteps"]
    trial = dict(zip(header, rows[0], strict=True))
    run = out / "runs" / trial["trial"]
    scores = [json.loads(line)["score"]
              for line in (run / "eval" / "validation.jsonl").read_text().splitlines()]
    assert float(trial["score"]) == min(scores)
    sampled = {k: float(trial[k]) for k in tune.SPACE}
    sampled["n_epochs"] = int(sampled["n_epochs"])
    reference = json.loads((run / "validation_reference.json").read_text())
    serial = train(tune.trial_config(TRIAL, sampled, "serial", tmp_path / "serial"),
                   reference=reference)
    assert [s for _, s in serial["validations"]][:len(scores)] == scores


@pytest.fixture(scope="module")
def local_ray():
    """A local Ray of 2 CPUs on 127.0.0.1, its nodes warmed, stopped after the module."""
    distributed.start(num_cpus=2)
    try:
        assert all(node["seconds"] >= 0 for node in distributed.warm_nodes())
        yield distributed.ray_map
    finally:
        distributed.stop()


def test_a_two_design_sweep_on_ray_gives_the_serial_tables(local_ray):
    base = paper_1hp_8_6()
    designs = [base, base._replace(motor=base.motor._replace(r_s=base.motor.r_s * 1.5))]
    serial = build_control_tables_many(designs, **COARSE)
    got = build_control_tables_many(designs, map=local_ray, **COARSE)
    for a, b in zip(got, serial, strict=True):
        assert np.array_equal(a.fingerprint, b.fingerprint)
        for part in ("fixed", "fixed_brake", "proposed", "proposed_brake", "lut"):
            for x, y in zip(getattr(a, part), getattr(b, part), strict=True):
                assert np.array_equal(np.asarray(x), np.asarray(y)), part
    assert not np.array_equal(got[0].proposed.torque, got[1].proposed.torque)


def test_a_two_cycle_evaluation_on_ray_gives_the_serial_records(local_ray):
    jobs = [("lut_ffp", "ece15", (0,)), ("lut", "eudc", (1,))]
    serial = [evaluate(p, s, seeds=seeds) for p, s, seeds in jobs]
    got = evaluate_many(jobs, map=local_ray)
    for (m, recs), (m0, recs0) in zip(got, serial, strict=True):
        assert m == m0
        for r, r0 in zip(recs, recs0, strict=True):
            assert r.keys() == r0.keys()
            assert all(np.array_equal(r[k], r0[k]) for k in r if isinstance(r[k], np.ndarray))


def test_executors_are_parsed_and_bad_ones_refused():
    assert distributed.parse_executor("local") == ("local", None)
    assert distributed.parse_executor("ray") == ("ray", None)
    assert distributed.parse_executor("Ray:auto") == ("ray", "auto")
    assert distributed.parse_executor("ray:ray://head:10001") == ("ray", "ray://head:10001")
    for bad in ("dask", "ray:", "local:x", ""):
        with pytest.raises(ValueError, match="executor"):
            distributed.parse_executor(bad)
    env = distributed.runtime_env(ship_code=True)
    assert env["env_vars"]["NUMBA_NUM_THREADS"] == "1"
    assert "__pycache__" in env["excludes"] and len(env["py_modules"]) == 2
