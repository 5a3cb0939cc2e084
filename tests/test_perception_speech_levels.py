"""Real synthesised speech, spoken softly and at a normal voice, lands in the rule base's sound
classes the way the research's ``sound`` input expects.

The speech comes from espeak-ng (``make espeak-ng`` installs it). Without it these tests skip
on a laptop; with RNA_REQUIRE_BROWSER=1 (CI, which installs it with the browser) they fail.
"""

import base64
import os
import shutil
import subprocess

import numpy as np
import pytest
from django.conf import settings

from robot.knowledge.rule_bases import active_rule_base
from robot.link.protocol import Pcm
from robot.perception import voice

SENTENCE = "The patient says she feels a little better this morning."


def espeak_ng() -> str:
    found = shutil.which("espeak-ng")
    if found is None:
        reason = "espeak-ng is not installed (make espeak-ng)"
        if os.environ.get("RNA_REQUIRE_BROWSER") == "1":
            pytest.fail(f"{reason} (RNA_REQUIRE_BROWSER=1: CI needs these tests)")
        pytest.skip(reason)
    return found


def spoken(tmp_path, amplitude: int) -> tuple[np.ndarray, int]:
    """The sentence as espeak-ng says it at that amplitude (0-200; 100 is its normal voice)."""
    path = tmp_path / f"speech-{amplitude}.wav"
    subprocess.run(
        [espeak_ng(), "-a", str(amplitude), "-w", str(path), SENTENCE],
        check=True,
        capture_output=True,
        timeout=30,
    )
    return voice.read_wav(path)


def chunk_levels(samples: np.ndarray, rate: int) -> list[float]:
    """The levels a robot reports: one per second of 16-bit PCM, as the protocol carries it."""
    levels = []
    for start in range(0, samples.size - rate // 2, rate):
        raw = (samples[start : start + rate] * 32767).astype("<i2").tobytes()
        chunk = Pcm(rate=rate, samples=base64.b64encode(raw).decode())
        levels.append(voice.pcm_level_db(chunk, settings.ROBOT_MIC_CALIBRATION_DB))
    return levels


@pytest.mark.django_db
def test_soft_speech_is_low_and_a_normal_voice_is_normal_or_high(tmp_path, baseline):
    engine = active_rule_base().engine
    soft, rate = spoken(tmp_path, 5)
    normal, _ = spoken(tmp_path, 100)
    calibration = settings.ROBOT_MIC_CALIBRATION_DB
    soft_db, normal_db = voice.level_db(soft, calibration), voice.level_db(normal, calibration)
    # espeak-ng's amplitude is not linear, but twenty times it is well over 20 dB louder.
    assert normal_db - soft_db > 20
    assert voice.sound_class(soft_db, engine) == "low"
    assert voice.sound_class(normal_db, engine) in {"normal", "high"}
    # Second by second, as a robot sends it, each chunk of speech falls in the same classes.
    assert {voice.sound_class(level, engine) for level in chunk_levels(soft, rate)} == {"low"}
    assert {voice.sound_class(level, engine) for level in chunk_levels(normal, rate)} <= {
        "normal",
        "high",
    }
