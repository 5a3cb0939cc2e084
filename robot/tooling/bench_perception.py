"""How long perception takes per frame on this machine, stage by stage."""

import base64
import statistics
import time

import numpy as np
import torch

from robot.link.protocol import Pcm
from robot.perception.expression import ExpressionModel
from robot.perception.faces import crop, largest_face, read_jpeg
from robot.perception.vision import read_frame
from robot.perception.voice import pcm_level_db

STAGES = ("decode", "face_detection", "expression", "head_pitch", "level")


def sample_chunk(rate: int = 16000, seconds: float = 0.2) -> Pcm:
    """One observation's audio: a fifth of a second of a voiced tone."""
    t = np.arange(int(rate * seconds)) / rate
    samples = (0.1 * np.sin(2 * np.pi * 180 * t) * 32767).astype("<i2")
    return Pcm(rate=rate, samples=base64.b64encode(samples.tobytes()).decode())


def bench(jpeg: bytes, model: ExpressionModel, frames: int = 50, warmup: int = 3) -> dict:
    """Per-stage milliseconds over ``frames`` frames: {stage: {"median", "p95"}}, and total."""
    chunk = sample_chunk()
    runs: dict[str, list[float]] = {stage: [] for stage in (*STAGES, "total")}
    for index in range(warmup + frames):
        started = time.perf_counter()
        reading = read_frame(jpeg, model)
        clock = time.perf_counter()
        pcm_level_db(chunk, 90.0)
        level_ms = (time.perf_counter() - clock) * 1000
        total_ms = (time.perf_counter() - started) * 1000
        if index < warmup:
            continue
        for stage in STAGES[:-1]:
            runs[stage].append(reading.timings_ms.get(stage, 0.0))
        runs["level"].append(level_ms)
        runs["total"].append(total_ms)
    return {
        stage: {
            "median": statistics.median(values),
            "p95": sorted(values)[max(0, round(0.95 * len(values)) - 1)],
        }
        for stage, values in runs.items()
    }


def bench_batches(
    jpeg: bytes, model: ExpressionModel, sizes=(1, 2, 4, 8), rounds: int = 30, warmup: int = 3
) -> dict[int, dict]:
    """The expression network's median time for a batch of the frame's face, at each size:
    {faces: {"batch_ms", "per_face_ms"}}. Perception workers read several robots' waiting
    faces in one batch (robot.pipeline)."""
    image = read_jpeg(jpeg)
    box = largest_face(image)
    if box is None:
        raise ValueError("the frame shows no face to read")
    face = crop(image, box)
    figures = {}
    for size in sizes:
        faces = [face] * size
        times = []
        for index in range(warmup + rounds):
            started = time.perf_counter()
            model.probabilities(faces)
            if index >= warmup:
                times.append((time.perf_counter() - started) * 1000)
        batch_ms = statistics.median(times)
        figures[size] = {"batch_ms": batch_ms, "per_face_ms": batch_ms / size}
    return figures


def machine() -> str:
    return f"torch {torch.__version__}, {torch.get_num_threads()} CPU threads"
