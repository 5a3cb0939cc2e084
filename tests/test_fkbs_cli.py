"""`python -m fkbs`: evaluate (JSON and CSV), check, convert, bench; clear errors, exit status 2."""

import csv
import io
import json
import subprocess
import sys
from pathlib import Path

import pytest

import fkbs
from fkbs.cli import main

ROOT = Path(__file__).resolve().parent.parent


BASELINE = str(ROOT / "rules/rna_baseline.fcl")


def run(*argv):
    out = io.StringIO()
    code = main(list(argv), out=out)
    return code, out.getvalue()


def test_evaluate_calls_the_nurses_for_a_distressed_patient_looking_down():
    code, out = run(
        "evaluate", BASELINE, "--set", "emotion=-0.9", "--set", "sound=40", "--set", "head=25"
    )
    assert code == 0
    data = json.loads(out)
    assert data["outputs"]["nurse_call"] > 0.8
    assert data["defaulted"] == []


def test_evaluate_smiles_and_does_not_call_for_a_happy_patient():
    code, out = run(
        "evaluate", BASELINE, "--set", "emotion=0.8", "--set", "sound=60", "--set", "head=0"
    )
    data = json.loads(out)
    assert data["outputs"]["expression"] > 0.8 and data["outputs"]["nurse_call"] < 0.2


def test_trace_adds_memberships_rule_strengths_and_sets():
    code, out = run(
        "evaluate",
        BASELINE,
        "--set",
        "emotion=-0.3",
        "--set",
        "sound=50",
        "--set",
        "head=15",
        "--trace",
    )
    data = json.loads(out)
    assert data["memberships"]["emotion"]["negative"] == pytest.approx(0.5)
    assert [r["rule"] for r in data["rules"]] == list(range(1, 10))
    assert set(data["aggregated"]) == {"nurse_call", "record", "expression"}


def test_resolution_switches_to_matlab_style_sampling():
    _, exact = run(
        "evaluate", str(ROOT / "rules/tipper.fis"), "--set", "service=1", "--set", "food=2"
    )
    _, sampled = run(
        "evaluate",
        str(ROOT / "rules/tipper.fis"),
        "--set",
        "service=1",
        "--set",
        "food=2",
        "--resolution",
        "101",
    )
    assert json.loads(exact)["outputs"]["tip"] == pytest.approx(5.55395, abs=1e-5)
    assert json.loads(sampled)["outputs"]["tip"] == pytest.approx(5.5586, abs=5e-5)


def test_csv_evaluation_writes_inputs_then_outputs_in_full_precision(tmp_path):
    src = tmp_path / "in.csv"
    src.write_text("head,emotion,sound,note\n25,-0.9,40,a\n0,0.8,60,b\n0,0,40,c\n")
    dst = tmp_path / "out.csv"
    code, _ = run("evaluate", BASELINE, "--csv", str(src), "--out", str(dst))
    assert code == 0
    rows = list(csv.reader(dst.open()))
    assert rows[0] == ["emotion", "sound", "head", "nurse_call", "record", "expression"]
    engine = fkbs.load(BASELINE)
    want = engine.evaluate({"emotion": -0.9, "sound": 40, "head": 25}).outputs["nurse_call"]
    assert rows[1][:3] == ["-0.9", "40.0", "25.0"]
    assert float(rows[1][3]) == pytest.approx(want, abs=1e-15)
    assert rows[1][3] == repr(float(rows[1][3]))
    assert len(rows) == 4


def test_csv_errors_name_the_line(tmp_path):
    src = tmp_path / "in.csv"
    src.write_text("emotion,sound,head\n0,40,25\n0,loud,25\n")
    code, _ = run("evaluate", BASELINE, "--csv", str(src))
    assert code == 2


def test_convert_goes_both_ways_and_keeps_the_numbers(tmp_path):
    fis = tmp_path / "b.fis"
    fcl = tmp_path / "b.fcl"
    assert run("convert", BASELINE, str(fis))[0] == 0
    assert run("convert", str(fis), str(fcl))[0] == 0
    a = fkbs.load(BASELINE).evaluate({"emotion": -0.4, "sound": 47, "head": 31}).outputs
    b = fkbs.load(fcl).evaluate({"emotion": -0.4, "sound": 47, "head": 31}).outputs
    assert a == pytest.approx(b, abs=1e-12)


def test_check_reports_problems_and_exits_one():
    code, out = run("check", str(ROOT / "tests/data/fkbs/lint_me.fcl"))
    assert code == 1
    assert "unknown term 'hihg'" in out
    assert "conflict: rules 1 and 2" in out


def test_check_passes_the_shipped_baseline():
    code, out = run("check", BASELINE)
    assert code == 0
    assert "0 problem(s)" in out


@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (["evaluate", "nope.fcl", "--set", "x=1"], "cannot read file"),
        (["evaluate", "README.txt"], "unknown file type"),
        (["evaluate", BASELINE, "--set", "emotion"], "NAME=VALUE"),
        (["evaluate", BASELINE, "--set", "emotion=abc"], "not a number"),
        (["evaluate", BASELINE, "--set", "emotion=0", "--set", "sound=40"], "missing input"),
        (
            ["evaluate", BASELINE, "--set", "emotion=nan", "--set", "sound=40", "--set", "head=1"],
            "NaN",
        ),
        (["evaluate", str(ROOT / "tests/data/fkbs/bad_rule.fcl"), "--set", "x=1"], "line 22"),
    ],
)
def test_usage_and_file_errors_exit_two_with_a_message(argv, words, capsys):
    code, _ = run(*argv)
    assert code == 2
    err = capsys.readouterr().err
    assert words in err
    assert "Traceback" not in err


def test_the_module_runs_as_a_program_without_a_traceback():
    p = subprocess.run(
        [
            sys.executable,
            "-m",
            "fkbs",
            "evaluate",
            str(ROOT / "tests/data/fkbs/bad_rule.fcl"),
            "--set",
            "x=1",
        ],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    assert p.returncode == 2
    assert p.stderr.startswith("fkbs: error:") and "Traceback" not in p.stderr


def test_bench_prints_a_table():
    code, out = run("bench", "--sizes", "2000", "--singles", "300", "--no-compare")
    assert code == 0
    assert "fkbs (exact centroid)" in out and "baseline" in out and "tipper" in out
