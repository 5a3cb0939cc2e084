"""How long perception takes per frame on this machine, stage by stage."""

import base64
import statistics
import time

import numpy as np
import torch

from robot.perception.expression import ExpressionModel
from robot.perception.vision import read_frame
from robot.perception.voice import pcm_level_db
from robot.protocol import Pcm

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


def machine() -> str:
    return f"torch {torch.__version__}, {torch.get_num_threads()} CPU threads"
