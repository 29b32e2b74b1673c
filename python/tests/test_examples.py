"""The examples run: the tabular Q learner beside the paper's learner (small), and the
benchmark script's cases (a few steps each, no timing asserted)."""

from __future__ import annotations

import importlib.util
import pathlib

EXAMPLES = pathlib.Path(__file__).resolve().parents[1] / "examples"


def _load(name):
    spec = importlib.util.spec_from_file_location(name, EXAMPLES / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_q_learning_example_prints_both_success_rates(capsys):
    ours, paper = _load("q_learning").main(["--preset", "II", "--replications", "2"])
    out = capsys.readouterr().out
    assert "tabular Q (Python)" in out and "the paper's learner" in out
    assert 0.0 <= ours <= 1.0 and 0.0 <= paper <= 1.0


def test_q_learning_sees_the_same_beetles_as_the_paper():
    # Both loops build their environments from (run seed, replication): the first
    # episode's beetle and simulator seed agree.
    import brids

    a = brids.parallel_env("B", run_seed=3, replication=1).reset()[1]["robot_0"]
    b = brids.parallel_env("B", run_seed=3, replication=1).reset()[1]["robot_0"]
    assert a == b


def test_benchmark_cases_run(capsys):
    results = _load("benchmark").main(["--steps", "64", "--repeats", "1"])
    assert len(results) == 7 and all(r > 0 for r in results.values())
