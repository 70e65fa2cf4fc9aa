"""The benchmark's splits: written once, disjoint, and the ones the issue names."""

import pytest

from ev_srm_env.reference import DISTURBANCES, RANDOMIZE, SCENARIOS
from ev_srm_env.splits import TEST, TRAIN, TRAIN_SEED_LIMIT, VALIDATION, get_split


def test_the_splits_are_the_documented_ones():
    assert VALIDATION.scenarios == ("paper_cycle", "ece15", "eudc")
    assert set(TEST.scenarios) == {"udds", "hwfet", "us06", "wltc3b", "nedc", "paper_braking"}
    assert TRAIN.scenarios == () and TRAIN.randomize == DISTURBANCES
    assert VALIDATION.randomize == TEST.randomize == DISTURBANCES  # all five randomisations
    assert DISTURBANCES == ("grade", "load", "wind", "mass", "shift")
    assert set(RANDOMIZE) - set(DISTURBANCES) == {"fault"}  # phase faults are opt-in
    for name in VALIDATION.scenarios + TEST.scenarios:
        assert name in SCENARIOS
    assert VALIDATION.random_seeds and TEST.random_seeds


def test_the_splits_are_disjoint():
    assert not set(VALIDATION.scenarios) & set(TEST.scenarios)
    blocks = [set(TRAIN.random_seeds), set(VALIDATION.random_seeds), set(TEST.random_seeds)]
    for n, a in enumerate(blocks):
        for b in blocks[n + 1:]:
            assert not a & b
    assert max(TRAIN.random_seeds) < TRAIN_SEED_LIMIT <= min(VALIDATION.random_seeds)
    # every episode of a split is its own
    episodes = [e[:2] for e in VALIDATION.episodes()] + [e[:2] for e in TEST.episodes()]
    assert len(episodes) == len(set(episodes))


def test_unknown_split_names_are_refused():
    assert get_split("test") is TEST
    with pytest.raises(ValueError, match="unknown split"):
        get_split("holdout")


def test_training_refuses_seeds_outside_the_training_split(capsys):
    from agents import train

    assert train.parse_args(["--seed", "3"]).seed == 3
    with pytest.raises(SystemExit):
        train.parse_args(["--seed", str(TRAIN_SEED_LIMIT)])
    assert "training split" in capsys.readouterr().err


def test_the_benchmark_reports_the_test_split_by_default():
    from agents.commands import compare

    parser = compare.build_parser()
    assert parser.parse_args([]).split == "test"
    with pytest.raises(SystemExit):  # training profiles are no benchmark
        parser.parse_args(["--split", "train"])
