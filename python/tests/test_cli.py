"""The same answers as the command line on the same files (skipped without the binary)."""

import csv
import json
import subprocess

import numpy as np
import pytest
from conftest import random_model

import downlink


def write_traverse(path, header, rows):
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        w.writerows(rows)


def run(cli, *args):
    out = subprocess.run([cli, *map(str, args)], check=True, capture_output=True, text=True)
    return json.loads(out.stdout)


def cli_error(cli, *args):
    out = subprocess.run([cli, *map(str, args)], capture_output=True, text=True)
    assert out.returncode == 2
    return out.stderr.strip().removeprefix("downlink: error: ")


@pytest.mark.parametrize("d", [2, 3, 4])
def test_select_matches_cli(cli, tmp_path, rng, d):
    pi, a, b = random_model(rng, d, d + 1)
    states = [f"s{i}" for i in range(d)]
    symbols = [f"y{i}" for i in range(d + 1)]
    hmm = downlink.Hmm(pi, a, b, state_names=states, symbol_names=symbols)
    model = tmp_path / "MODEL.toml"
    hmm.save(model)
    t_len = 60
    obs = rng.integers(0, d + 1, size=t_len)
    costs = rng.integers(1, 6, size=t_len)
    known = np.full(t_len, -1)
    known[[5, 17]] = [0, d - 1]
    trav = tmp_path / "traverse.csv"
    write_traverse(trav, ["id", "obs", "cost", "known"],
                   [[f"img{t}", symbols[obs[t]], costs[t], states[known[t]] if known[t] >= 0 else ""]
                    for t in range(t_len)])
    for method in ["optimal", "periodic", "random", "uncertainty", "greedy"]:
        ours = downlink.select(hmm, obs=[symbols[y] for y in obs], budget=7, method=method,
                               seed=3, must=[2], must_not=[40, 41], known=known)
        theirs = run(cli, "select", "--model", model, "--budget", 7, "--method", method,
                     "--seed", 3, "--must", "2", "--must-not", "40,41", "--json", trav)
        assert ours.selected.tolist() == theirs["selected"]
        assert ours.expected_residual_entropy_bits == theirs["expected_residual_entropy_bits"]
        assert ours.prior_residual_entropy_bits == theirs["prior_residual_entropy_bits"]
    ours = downlink.select(hmm, obs=obs, cost_budget=20, costs=costs, known=known)
    theirs = run(cli, "select", "--model", model, "--cost-budget", 20, "--json", trav)
    assert ours.selected.tolist() == theirs["selected"]
    assert ours.expected_residual_entropy_bits == theirs["expected_residual_entropy_bits"]
    value = downlink.evaluate(hmm, ours.selected, obs=obs, known=known)
    assert abs(value - theirs["expected_residual_entropy_bits"]) < 1e-9


def test_soft_evidence_and_posterior_match_cli(cli, tmp_path, rng):
    d = 3
    pi, a, _ = random_model(rng, d)
    states = ["bedrock", "sand", "soil"]
    hmm = downlink.Hmm(pi, a, None, state_names=states)
    model = tmp_path / "MODEL.toml"
    hmm.save(model)
    lik = rng.random((50, d)) + 0.01
    trav = tmp_path / "traverse.csv"
    write_traverse(trav, [f"lik_{s}" for s in states], [[repr(float(v)) for v in row] for row in lik])
    ours = downlink.select(hmm, lik=lik, budget=6)
    theirs = run(cli, "select", "--model", model, "--budget", 6, "--json", trav)
    assert ours.selected.tolist() == theirs["selected"]
    assert ours.expected_residual_entropy_bits == theirs["expected_residual_entropy_bits"]
    post = hmm.posterior(lik=lik)
    theirs = run(cli, "posterior", "--model", model, "--json", trav)
    np.testing.assert_array_equal(post.marginals, np.array(theirs["marginals"]))
    assert post.log_likelihood == theirs["log_likelihood"]
    assert [states[s] for s in post.viterbi] == theirs["viterbi"]
    np.testing.assert_array_equal(post.entropy_bits, np.array(theirs["entropy_bits"]))


def test_errors_carry_the_cli_message(cli, tmp_path):
    hmm = downlink.Hmm.symmetric(2, 0.9, 0.9)
    model = tmp_path / "MODEL.toml"
    hmm.save(model)
    trav = tmp_path / "traverse.csv"
    write_traverse(trav, ["obs"], [["0"], ["1"], ["1"]])
    cases = [
        ({"budget": 5}, ["--budget", 5]),
        ({"budget": 1, "must": [0, 1]}, ["--budget", 1, "--must", "0,1"]),
        ({"budget": 2, "must": [1], "must_not": [1]}, ["--budget", 2, "--must", "1",
                                                        "--must-not", "1"]),
        ({"budget": 2, "must": [7]}, ["--budget", 2, "--must", "7"]),
    ]
    for kwargs, args in cases:
        with pytest.raises(downlink.DownlinkError) as info:
            downlink.select(hmm, obs=[0, 1, 1], **kwargs)
        assert str(info.value) == cli_error(cli, "select", "--model", model, *args, trav)
    with pytest.raises(downlink.DownlinkError) as info:
        downlink.Hmm.load(tmp_path / "absent.toml")
    theirs = cli_error(cli, "select", "--model", tmp_path / "absent.toml", "--budget", 1, trav)
    assert str(info.value) == theirs


def test_sweep_matches_cli(cli, tmp_path):
    cols = downlink.sweep(length=20, budget=4, switch=[0.1, 0.3], error=[0.05, 0.2], trials=5,
                          seed=4, methods=("optimal", "periodic", "greedy"))
    out = tmp_path / "sweep"
    subprocess.run([cli, "sweep", "--length", "20", "--budget", "4", "--switch", "0.1,0.3",
                    "--error", "0.05,0.2", "--trials", "5", "--seed", "4", "--methods",
                    "optimal,periodic,greedy", "--no-figures", "--out", str(out)],
                   check=True, capture_output=True)
    with open(out / "sweep.csv") as f:
        rows = list(csv.DictReader(f))
    assert list(cols) == list(rows[0].keys())
    for name, values in cols.items():
        theirs = [r[name] for r in rows]
        if name == "method":
            assert values.tolist() == theirs
        else:
            np.testing.assert_array_equal(values, np.array(theirs, dtype=values.dtype))
