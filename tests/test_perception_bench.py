"""Perception keeps up with the robot's camera: a frame takes well under 100 ms here."""

import io

import pytest
from django.core.management import CommandError, call_command

pytestmark = pytest.mark.django_db


def test_the_benchmark_prints_each_stage_and_a_frame_is_well_under_100_ms():
    out = io.StringIO()
    call_command("bench_perception", frames=5, stdout=out)
    stages = out.getvalue().split("\n\n")[0]
    rows = {line.split()[0]: line.split()[1:] for line in stages.splitlines()[2:]}
    assert set(rows) == {"decode", "face_detection", "expression", "head_pitch", "level", "total"}
    median_total = float(rows["total"][0])
    assert 0 < median_total < 100
    assert float(rows["expression"][0]) > 0


def test_the_benchmark_prints_the_networks_time_per_face_at_each_batch_size():
    out = io.StringIO()
    call_command("bench_perception", frames=1, batches="1,4", stdout=out)
    batches = out.getvalue().split("\n\n")[1].splitlines()[2:]
    rows = {int(line.split()[0]): [float(v) for v in line.split()[1:]] for line in batches}
    assert set(rows) == {1, 4}
    for faces, (batch_ms, per_face_ms) in rows.items():
        assert batch_ms > 0
        assert per_face_ms == pytest.approx(batch_ms / faces, abs=0.01)


def test_the_benchmark_refuses_batch_sizes_that_are_not_whole_numbers():
    with pytest.raises(CommandError, match="whole numbers"):
        call_command("bench_perception", frames=1, batches="1,many")
