"""The engine agrees with scikit-fuzzy's ControlSystem on the baseline and MATLAB's tipper.

scikit-fuzzy adds the clip points to its output universe before integrating, so with universes that
contain every breakpoint its centroid is exact too: agreement is required within 1e-6 of the output
range.
"""

import itertools
from pathlib import Path

import numpy as np
import pytest

import fkbs
from fkbs.bench import skfuzzy_evaluate, to_skfuzzy

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def baseline():
    return fkbs.load(str(ROOT / "rules/rna_baseline.fcl"))


def test_the_baseline_agrees_with_scikit_fuzzy_on_a_grid_of_inputs(baseline):
    sim = to_skfuzzy(baseline, input_points=6001, output_points=1001)
    grid = itertools.product(
        [-1, -0.75, -0.3, 0, 0.55, 0.9], [30, 42.5, 60, 70, 85], [0, 15, 25, 35, 50]
    )
    points = [dict(zip(("emotion", "sound", "head"), p, strict=True)) for p in grid]
    batch = baseline.evaluate_batch({k: [p[k] for p in points] for k in points[0]})
    for i, p in enumerate(points):
        want = skfuzzy_evaluate(sim, baseline, p)
        got = baseline.evaluate(p).outputs
        for name, value in want.items():
            span = baseline.output(name).maximum - baseline.output(name).minimum
            assert got[name] == pytest.approx(value, abs=1e-6 * span), (p, name)
            assert batch[name][i] == pytest.approx(value, abs=1e-6 * span)


def test_the_tipper_agrees_with_scikit_fuzzy_on_a_grid_of_inputs():
    tipper = fkbs.load(str(ROOT / "rules/tipper.fis"))
    sim = to_skfuzzy(tipper, input_points=10001, output_points=3001)
    for service, food in itertools.product(np.linspace(0, 10, 9), np.linspace(0, 10, 9)):
        p = {"service": float(service), "food": float(food)}
        want = skfuzzy_evaluate(sim, tipper, p)["tip"]
        assert tipper.evaluate(p).outputs["tip"] == pytest.approx(want, abs=1e-6 * 30), p


def test_pyfuzzylite_agrees_at_its_own_resolution_within_its_discretisation_error():
    pytest.importorskip("fuzzylite")
    from fkbs.bench import pyfuzzylite_evaluate, to_pyfuzzylite

    tipper = fkbs.load(str(ROOT / "rules/tipper.fis"))
    fe = to_pyfuzzylite(tipper, resolution=2000)
    for p in ({"service": 3.0, "food": 8.0}, {"service": 7.5, "food": 1.0}):
        assert tipper.evaluate(p).outputs["tip"] == pytest.approx(
            pyfuzzylite_evaluate(fe, tipper, p)["tip"], abs=1e-3
        )
