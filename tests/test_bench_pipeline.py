"""The end-to-end benchmark runs and reports every figure it promises (never judged on speed)."""

import json
import os
import subprocess
import sys

import pytest
from django.conf import settings

from robot.tooling import bench_pipeline


def test_percentiles_take_the_nearest_rank_and_say_how_many():
    figures = bench_pipeline.percentiles([float(ms) for ms in range(1, 101)])
    assert figures == {"n": 100, "p50": 50.0, "p95": 95.0, "p99": 99.0, "max": 100.0}
    assert bench_pipeline.percentiles([]) == {
        "n": 0,
        "p50": None,
        "p95": None,
        "p99": None,
        "max": None,
    }


def test_the_benchmark_keeps_to_its_own_database_and_redis_database():
    assert (
        bench_pipeline.bench_database_url("postgres://postgres@127.0.0.1:5432/postgres")
        == "postgres://postgres@127.0.0.1:5432/rna_bench"
    )
    assert (
        bench_pipeline.bench_redis_url("redis://127.0.0.1:6379/15") == "redis://127.0.0.1:6379/13"
    )
    with pytest.raises(bench_pipeline.BenchError, match="tests'"):
        bench_pipeline.bench_redis_url("redis://127.0.0.1:6379/0", db=15)
    with pytest.raises(bench_pipeline.BenchError, match="test database"):
        bench_pipeline.bench_database_url("postgres://postgres@127.0.0.1/postgres", "test_postgres")


def test_a_missed_target_says_by_how_much():
    report = {
        "end_to_end_ms": {
            "frame_to_command": bench_pipeline.percentiles([100.0] * 19 + [180.0]),
            "frame_to_alert": bench_pipeline.percentiles([]),
        }
    }
    found = bench_pipeline.verdicts(report)
    assert found["frame_to_command"] == {
        "target_p95_ms": 150.0,
        "p95_ms": 100.0,
        "met": True,
        "missed_by_ms": None,
    }
    report["end_to_end_ms"]["frame_to_command"] = bench_pipeline.percentiles([180.0] * 20)
    assert bench_pipeline.verdicts(report)["frame_to_command"]["missed_by_ms"] == 30.0
    assert bench_pipeline.verdicts(report)["frame_to_alert"]["met"] is False


def test_the_embedded_benchmark_streams_and_writes_a_full_report(tmp_path):
    report_file = tmp_path / "bench_pipeline.json"
    env = {k: v for k, v in os.environ.items() if k not in ("DATABASE_URL", "REDIS_URL")}
    run = subprocess.run(
        [sys.executable, "manage.py", "bench_pipeline", "--embedded", "--seconds", "3"]
        + ["--warmup", "0", "--json", str(report_file)],
        cwd=settings.BASE_DIR,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert run.returncode == 0, run.stderr[-3000:]
    assert "frame -> command" in run.stdout and "CPU % of a core" in run.stdout
    report = json.loads(report_file.read_text())
    assert set(report["end_to_end_ms"]) == {
        "frame_to_decided",
        "frame_to_command",
        "frame_to_timeline_point",
        "frame_to_alert",
    }
    for figures in report["end_to_end_ms"].values():
        assert set(figures) == {"n", "p50", "p95", "p99", "max"}
    assert report["counts"]["frames_sent"] > 0
    assert report["counts"]["decided"] > 0
    assert report["end_to_end_ms"]["frame_to_decided"]["n"] == report["counts"]["decided"]
    assert {"robot -> stored", "  face_detection", "  decision"} <= set(report["stages_ms"])
    assert {"shed", "refused", "still_waiting"} <= set(report["counts"])
    assert set(report["dropped"]) == {"not_stored", "robot_errors", "reasons", "drained"}
    assert report["throughput_per_s"]["frames_sent"] > 0
    assert "daphne" in report["processes"]
    assert all(
        {"cpu_percent", "peak_rss_mib"} <= set(usage) for usage in report["processes"].values()
    )
    assert set(report["targets"]) == {"frame_to_command", "frame_to_alert"}
    assert report["machine"]["load_average"]
