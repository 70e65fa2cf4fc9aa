"""The command-line programs (agents.commands, agents.train): defaults in --help, one-line
argparse errors for bad arguments before any work, case-insensitive names, the console
commands, and the README's quick start (train 4096 steps, then evaluate the run folder)."""

import importlib.metadata
import importlib.resources
import json
import shutil

import pytest

import agents.train
import ev_srm_env.splits as splits
from agents.commands import (
    build_lut,
    common,
    compare,
    evaluate,
    reproduce,
    sweep,
    tune,
    tune_baselines,
)
from ev_srm_env.splits import Split

COMMANDS = {"ev-srm-train": agents.train, "ev-srm-evaluate": evaluate,
            "ev-srm-compare": compare, "ev-srm-reproduce": reproduce,
            "ev-srm-build-lut": build_lut, "ev-srm-tune-baselines": tune_baselines,
            "ev-srm-tune": tune, "ev-srm-sweep": sweep}


def _exit(module, argv, capsys) -> tuple[int, str, str]:
    """``module.main(argv)`` in this process: its exit status, stdout and stderr."""
    try:
        status = module.main(argv)
    except SystemExit as stop:
        status = stop.code
    out = capsys.readouterr()
    return status, out.out, out.err


@pytest.mark.parametrize("module, default", [
    (agents.train, "(default: sac)"), (evaluate, "(default: ['paper_cycle'])"),
    (compare, "(default: test)"), (reproduce, "(default: [0, 1, 2])"),
    (build_lut, "default: results/lut.png, results/lut_<preset>.png"),
    (tune_baselines, "(default: results)"),
    (tune, "(default: results/tune)"), (sweep, "(default: local)")])
def test_help_shows_the_defaults(module, default, capsys):
    status, out, _ = _exit(module, ["--help"], capsys)
    assert status == 0 and default in " ".join(out.split())
    assert "--quiet" in out


@pytest.mark.parametrize("module, argv, words", [
    (evaluate, ["--policy", "pid"], ["--policy", "'pid'", "lut_2dof"]),
    (evaluate, ["missing/model.zip"], ["--policy", "no model file or run folder"]),
    (evaluate, ["--scenario", "moon"], ["--scenario", "'moon'", "paper_cycle, udds"]),
    (evaluate, ["--env-kwargs", '{"episode_s": 2'], ["--env-kwargs", "not a JSON object"]),
    (evaluate, ["--env-kwargs", "episode_s"], ["--env-kwargs", "neither a JSON object"]),
    (evaluate, ["--env-kwargs", "wheels:3"], ["--env-kwargs", "'wheels'"]),
    (evaluate, ["--env-kwargs", '{"randomize": ["grade"]}'], ["--env-kwargs", "random"]),
    (compare, ["--agent", "missing.zip"], ["--agent", "no model file"]),
    (compare, ["--agent", "LUT"], ["--agent", "a baseline"]),
    (compare, ["--split", "train"], ["argument --split", "invalid choice"]),
    (reproduce, ["--seeds", "0", "0"], ["--seeds", "distinct"]),
    (build_lut, ["--out", "tables.txt"], ["--out", ".npz"]),
    (tune_baselines, ["--only", "pid"], ["argument --only", "invalid choice", "lut_2dof_rc"]),
    (agents.train, ["--algo", "dqn"], ["--algo", "ppo, sac, td3"]),
    (agents.train, ["--hyperparams", '{"n_step": 8}'], ["--hyperparams", "n_step"]),
    (agents.train, ["--hyperparams", "[1, 2]"], ["--hyperparams", "neither a JSON object"]),
    (agents.train, ["--conf-file", "missing.yml"], ["--conf-file", "missing.yml"]),
    (agents.train, ["--env-kwargs", "control_dt:-1"], ["--env-kwargs", "control_dt"]),
    (agents.train, ["--randomize", "grade,snow"], ["--randomize", "'snow'"]),
    (agents.train, ["--random-drive", "1.5"], ["--random-drive", "[0, 1]"]),
    (agents.train, ["--env-kwargs", '{"scenario": "udds"}'], ["--env-kwargs", "'scenario'",
                                                              "command itself"]),
    (evaluate, ["--env-kwargs", '{"scenario": "udds"}'], ["--env-kwargs", "--scenario"]),
    (agents.train, ["--timesteps", "-5"], ["--timesteps", "≥ 0"]),
    (agents.train, ["--budget-reference", "pid"], ["--budget-reference", "lut_2dof"]),
    (agents.train, ["--run-id", "a/b"], ["--run-id", "a folder name"]),
    (agents.train, ["--numba-threads", "-1"], ["--numba-threads"]),
    (compare, ["--executor", "dask"], ["--executor", "local, ray or ray:ADDRESS"]),
    (sweep, ["--vary", "motor.wheels=1,2"], ["--vary", "'wheels'", "r_s"]),
    (sweep, ["--vary", "motor.r_s=1,-2"], ["--vary", "> 0"]),
    (sweep, ["--vary", "rotor.r_s=1"], ["--vary", "'rotor'", "motor"]),
    (sweep, [], ["--vary", "at least one"]),
    (sweep, ["--vary", "motor.r_s=1", "--executor", "ray:"], ["--executor"]),
    (sweep, ["--vary", "motor.r_s=1", "--cpus", "2"], ["--cpus", "local Ray only"]),
    (tune, ["--samples", "0"], ["--samples", "≥ 1"]),
    (tune, ["--train", '{"run_id": "x"}'], ["--train", "'run_id'"]),
    (tune, ["--train", '{"timestep": 5}'], ["--train", "no fields"]),
    (tune, ["--cpus", "2", "--address", "auto"], ["--cpus", "local Ray only"]),
])
def test_a_bad_argument_is_one_error_line_naming_it(module, argv, words, capsys, tmp_path,
                                                      monkeypatch):
    monkeypatch.chdir(tmp_path)  # nothing may be written, and "missing" paths are missing
    status, out, err = _exit(module, argv, capsys)
    assert status == 2 and "Traceback" not in err
    line = err.strip().splitlines()[-1]
    assert line.split(": error: ", 1)[1].startswith(words[0])
    for word in words[1:]:
        assert word in line
    assert list(tmp_path.iterdir()) == []  # refused before any work


def test_kwargs_are_json_or_rl_zoo_key_value_pairs():
    want = {"episode_s": 2.0, "braking": True, "action_mode": "torque",
            "reward_weights": {"i_rms": 0.05}, "randomize": ["grade"]}
    assert common.parse_kwargs(json.dumps(want)) == want
    assert common.parse_kwargs("episode_s:2.0 braking:True action_mode:'torque' "
                               "reward_weights:{'i_rms': 0.05} randomize:['grade']") == want
    assert common.parse_kwargs("braking:true action_mode:torque") == {"braking": True,
                                                                      "action_mode": "torque"}
    assert common.parse_kwargs("") == common.parse_kwargs("{}") == {}


def test_policy_and_algorithm_names_are_case_insensitive(tmp_path, monkeypatch, capsys):
    from agents.baselines import FixedAnglePolicy, LookupTablePolicy
    from agents.evaluate import make_env, make_policy

    assert agents.train.parse_args(["--algo", "PPO"]).algo == "ppo"
    assert LookupTablePolicy.env_kwargs  # the env arguments the LUT needs, by any spelling
    assert LookupTablePolicy.env_kwargs.items() <= make_env("LUT").spec.kwargs.items()
    assert isinstance(make_policy("Fixed", make_env("fixed")), FixedAnglePolicy)
    monkeypatch.chdir(tmp_path)
    status, out, _ = _exit(evaluate, ["LUT", "--scenario", "Random", "--env-kwargs",
                                      "episode_s:1.0", "--quiet"], capsys)
    assert status == 0 and "| lut | random |" in out
    assert (tmp_path / "results" / "evaluate" / "metrics.md").is_file()  # under the cwd


def test_the_console_commands_resolve_to_the_mains():
    found = {ep.name: ep for ep in importlib.metadata.entry_points(group="console_scripts")
             if ep.name.startswith("ev-srm-")}
    assert set(COMMANDS) <= set(found), "pip install -e . --no-deps registers them"
    for name, module in COMMANDS.items():
        assert found[name].load() is module.main
    # the hyperparameter files are package data, found without the repository
    files = importlib.resources.files("agents") / "hyperparams"
    assert sorted(f.name for f in files.iterdir() if f.name.endswith(".yml")) == [
        "ppo.yml", "sac.yml", "td3.yml"]
    assert agents.train.HYPERPARAMS.parent.name == "agents"


QUICK_VALIDATION = Split("validation", ("paper_cycle",), (0,), (20_000,))
"""A validation split small enough for the quick start's test."""
QUICK_ARGS = ["--algo", "ppo", "--timesteps", "4096", "--n-envs", "2", "--hyperparams",
              "n_steps:512 batch_size:256 n_epochs:1", "--env-kwargs", '{"episode_s": 2.0}',
              "--quiet"]


@pytest.mark.slow
def test_the_quick_start_trains_4096_steps_and_evaluates_the_run_folder(tmp_path, monkeypatch,
                                                                       capsys):
    monkeypatch.setattr(splits, "VALIDATION", QUICK_VALIDATION)
    monkeypatch.chdir(tmp_path)
    assert _exit(agents.train, QUICK_ARGS, capsys)[0] == 0
    run = tmp_path / "runs" / "EVSRM-v1__ppo__0"  # below --eval-freq: validated once, at the end
    assert (run / "final" / "model.zip").is_file() and (run / "best" / "best_model.zip").is_file()
    argv = [str(run), "--scenario", "random", "--env-kwargs", "episode_s:1.0", "--quiet"]
    status, out, _ = _exit(evaluate, argv, capsys)
    assert status == 0 and "best/best_model.zip (the best on the validation split)" in out
    assert "| EVSRM-v1__ppo__0 | random |" in out
    shutil.rmtree(run / "best")
    status, out, _ = _exit(evaluate, argv, capsys)
    assert status == 0 and "final/model.zip (the final model: no best/best_model.zip)" in out
    shutil.rmtree(run / "final")
    status, _, err = _exit(evaluate, argv, capsys)
    assert status == 2 and "no model in the folder" in err.splitlines()[-1]


@pytest.mark.slow
def test_a_training_stopped_by_ctrl_c_saves_its_final_model(tmp_path, monkeypatch, capsys):
    import stable_baselines3 as sb3
    from stable_baselines3.common.callbacks import BaseCallback

    class CtrlC(BaseCallback):
        def _on_step(self) -> bool:
            if self.n_calls == 100:
                raise KeyboardInterrupt
            return True

    learn = sb3.PPO.learn

    def learn_until_ctrl_c(self, total_timesteps, callback=None, **kwargs):
        return learn(self, total_timesteps, callback=[*callback, CtrlC()], **kwargs)

    monkeypatch.setattr(splits, "VALIDATION", QUICK_VALIDATION)
    monkeypatch.setattr(sb3.PPO, "learn", learn_until_ctrl_c)
    monkeypatch.chdir(tmp_path)
    status, out, _ = _exit(agents.train, QUICK_ARGS, capsys)
    run = tmp_path / "runs" / "EVSRM-v1__ppo__0"
    assert status == 0 and "interrupted at 200 steps" in out  # 100 calls of 2 envs
    assert json.loads((run / "final" / "timing.json").read_text())["timesteps"] == 200
    assert (run / "final" / "model.zip").is_file() and (run / "best" / "best_model.zip").is_file()


def test_the_pareto_table_compares_the_agent_with_the_best_classical_setting_at_equal_copper():
    """pareto.md's rows: per scenario, the classical point of least RMSE among those spending no
    more copper and faulting no more often than the agent; none when every one spends more;
    the agent's own and another agent's points never count as classical."""
    from agents.commands.compare import pareto_rows

    points = [("lut_2dof_sa", "zeta=6", "udds", 0.0010, 175.0, 0),
              ("lut_2dof_sa", "zeta=1", "udds", 0.0020, 170.0, 0),
              ("lut_ffp", "omega_n=100", "udds", 0.0001, 180.0, 0),  # more copper
              ("lut", "", "udds", 0.0005, 160.0, 1),                   # more faults
              ("agent 2 (x)", "", "udds", 0.00001, 1.0, 0),
              ("agent", "", "udds", 0.0004, 176.0, 0),
              ("lut", "", "hwfet", 0.001, 90.0, 0),
              ("agent", "", "hwfet", 0.0002, 80.0, 0)]
    rows = pareto_rows(points)
    assert rows[0]["classical"] == "lut_2dof_sa zeta=6"
    assert rows[0]["ratio"] == pytest.approx(0.4)
    assert rows[1]["scenario"] == "hwfet" and rows[1]["classical"] is None
    with pytest.raises(ValueError, match="no point of 'agent'"):
        pareto_rows([p for p in points if p[0] != "agent"])


def test_the_pareto_table_lists_the_agents_front_beside_the_shipped_agent(tmp_path):
    """The agent's front (its correction range scaled) gets its own rows, each compared with
    the classical setting at no more copper than that point's; a front point never counts as
    classical, nor as the shipped agent."""
    from agents.commands.compare import FRONT, pareto_rows, write_pareto_table

    points = [("lut_2dof_sa", "zeta=6", "udds", 0.0010, 175.0, 0),
              ("lut_2dof_sa", "zeta=1", "udds", 0.0020, 170.0, 0),
              ("agent", "", "udds", 0.0004, 176.0, 0),
              (FRONT, "torque_correction=0.1", "udds", 0.0009, 171.0, 0),
              (FRONT, "torque_correction=0.3", "udds", 0.00001, 1.0, 0)]
    assert pareto_rows(points)[0]["agent_rmse"] == 0.0004
    low = pareto_rows(points, FRONT, "torque_correction=0.1")[0]
    assert low["classical"] == "lut_2dof_sa zeta=1" and low["ratio"] == pytest.approx(0.45)
    write_pareto_table(points, tmp_path / "pareto.md", "test")
    rows = [line for line in (tmp_path / "pareto.md").read_text().splitlines()
            if line.startswith("| udds")]
    assert [r.split(" | ")[1] for r in rows] == ["shipped", "torque_correction=0.1",
                                                  "torque_correction=0.3"]
    assert rows[0].endswith("| 0.40 |") and rows[2].endswith("none spends as little | – | – | – |")


def test_the_agents_front_scales_its_correction_range_and_needs_one():
    """compare.py's front: the agent at each share of :data:`AGENT_SHARES` of its own
    ``torque_correction``, labelled by the range; none for an agent without a range."""
    from types import SimpleNamespace

    from agents.commands.compare import AGENT_SHARES, _front_settings

    front = _front_settings(SimpleNamespace(env_kwargs={"torque_correction": 0.5}))
    assert [v["torque_correction"] for v in front.values()] == [s * 0.5 for s in AGENT_SHARES]
    assert list(front)[0] == f"torque_correction={AGENT_SHARES[0] * 0.5:g}"
    assert _front_settings(SimpleNamespace(env_kwargs={"action_mode": "torque"})) == {}
