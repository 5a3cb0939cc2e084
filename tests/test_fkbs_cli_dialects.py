"""`python -m fkbs` with other engines' files: dialects, blocks, discretisations, conversions."""

import io
import json
from pathlib import Path

import numpy as np
import pytest

import fkbs
from fkbs.cli import main

DATA = Path(__file__).resolve().parent / "data/fkbs/dialects"


def run(*argv):
    out = io.StringIO()
    code = main([str(a) for a in argv], out=out)
    return code, out.getvalue()


def test_evaluate_names_the_block_and_integrates_as_fuzzylite_when_asked():
    code, out = run(
        "evaluate", DATA / "tips_jfuzzylogic.fcl", "--block", "tip_singletons", "--set", "service=4"
    )
    assert code == 0
    assert json.loads(out)["outputs"]["tip"] == pytest.approx(23.36 / 1.44)
    args = ["evaluate", DATA / "dimmer.fll", "--set", "ambient=0.62", "--set", "motion=4"]
    exact = json.loads(run(*args)[1])["outputs"]["power"]
    coarse = json.loads(run(*args, "--discretisation", "fuzzylite")[1])["outputs"]["power"]
    # fuzzylite's Centroid 200 of the file: the midpoint rule over 200 intervals
    e = fkbs.load(DATA / "dimmer.fll")
    r = e.evaluate({"ambient": 0.62, "motion": 4}, trace=True)
    x = (np.arange(200) + 0.5) / 200
    xs, ys = r.aggregated["power"]
    y = np.interp(x, xs, ys)
    assert coarse == pytest.approx(float((x * y).sum() / y.sum()), abs=1e-12)
    assert exact == pytest.approx(r.outputs["power"])


def test_evaluate_refuses_to_guess_a_block(capsys):
    code, _ = run("evaluate", DATA / "tips_jfuzzylogic.fcl", "--set", "service=4")
    assert code == 2
    assert "--block" in capsys.readouterr().err


def test_check_lints_every_block_and_says_what_the_dialect_decided():
    code, out = run("check", DATA / "tips_jfuzzylogic.fcl")
    assert "[tip_mamdani]" in out and "[tip_singletons]" in out
    assert "info: dialect: read as jfuzzylogic" in out
    assert "no ACCU in its rule block; SUM, as jFuzzyLogic" in out
    code, out = run(
        "check", DATA / "tips_jfuzzylogic.fcl", "--dialect", "iec", "--block", "tip_mamdani"
    )
    assert "jFuzzyLogic" not in out


@pytest.mark.parametrize(
    ("source", "target", "to"),
    [
        ("dimmer_fuzzylite.fcl", "dimmer.fll", None),
        ("dimmer.fll", "dimmer.fcl", "fuzzylite"),
        ("tips_jfuzzylogic.fcl", "tips.fcl", "jfuzzylogic"),
        ("tips_jfuzzylogic.fcl", "tips_iec.fcl", "iec"),
        ("comfort_fuzzylite.fis", "comfort.fis", "fuzzylite"),
    ],
)
def test_convert_writes_the_dialect_asked_and_keeps_the_numbers(tmp_path, source, target, to):
    out = tmp_path / target
    argv = ["convert", DATA / source, out] + (["--to", to] if to else [])
    assert run(*argv)[0] == 0
    before, after = (
        fkbs.load_all(DATA / source),
        fkbs.load_all(out, dialect=to if to != "matlab" else None),
    )
    assert list(before) == list(after)
    for name, a in before.items():
        b = after[name]
        rows = {v.name: np.linspace(v.minimum, v.maximum, 37) for v in a.inputs}
        ra, rb = a.evaluate_batch(rows), b.evaluate_batch(rows)
        for k in ra:
            np.testing.assert_allclose(ra[k], rb[k], atol=1e-12)
