"""Perception keeps up with the robot's camera: a frame takes well under 100 ms here."""

import io

import pytest
from django.core.management import call_command

pytestmark = pytest.mark.django_db


def test_the_benchmark_prints_each_stage_and_a_frame_is_well_under_100_ms():
    out = io.StringIO()
    call_command("bench_perception", frames=5, stdout=out)
    rows = {line.split()[0]: line.split()[1:] for line in out.getvalue().splitlines()[2:]}
    assert set(rows) == {"decode", "face_detection", "expression", "head_pitch", "level", "total"}
    median_total = float(rows["total"][0])
    assert 0 < median_total < 100
    assert float(rows["expression"][0]) > 0
