"""The voice: how loud the patient speaks, in the rule base's words, and the emotion in it."""

import base64
import io

import numpy as np
import pytest
from django.core.management import call_command

from robot.knowledge.rule_bases import active_rule_base
from robot.link.protocol import Pcm
from robot.models import PerceptionModel
from robot.perception import voice
from robot.perception.fusion import ModalityEstimate, fuse
from robot.perception.registry import active_speech_model

RATE = 16000
CALIBRATION_DB = 90.0


def sine(amplitude: float, hz: float = 220.0, seconds: float = 0.5) -> np.ndarray:
    t = np.arange(int(RATE * seconds)) / RATE
    return amplitude * np.sin(2 * np.pi * hz * t)


def as_pcm(samples: np.ndarray) -> Pcm:
    raw = (samples * 32767).astype("<i2").tobytes()
    return Pcm(rate=RATE, samples=base64.b64encode(raw).decode())


def utterance(mood: str, rng: np.random.Generator, seconds: float = 1.0) -> np.ndarray:
    """A voiced utterance with a mood's prosody: glad is high, lively and loud, sad low and flat."""
    pitch, swing, syllables, loudness = {
        "happy": (250.0, 0.25, 5.0, 0.5),
        "sad": (120.0, 0.03, 2.0, 0.06),
    }[mood]
    pitch *= rng.uniform(0.9, 1.1)
    t = np.arange(int(RATE * seconds)) / RATE
    f0 = pitch * (1 + swing * np.sin(2 * np.pi * 0.8 * t + rng.uniform(0, 6)))
    phase = 2 * np.pi * np.cumsum(f0) / RATE
    tone = sum(np.sin(k * phase) / k for k in range(1, 5))
    envelope = np.clip(np.sin(np.pi * syllables * t + rng.uniform(0, 3)), 0, None) ** 2
    return loudness * envelope * tone / 2 + rng.normal(0, 0.001, t.size)


@pytest.mark.django_db
def test_a_quiet_and_a_loud_sine_land_in_the_rule_bases_low_and_high_sound(baseline):
    engine = active_rule_base().engine
    quiet, loud = sine(0.005), sine(0.5)
    # A sine's RMS is its amplitude / √2: -49 dBFS + 90 = 41 dB; -9 dBFS + 90 = 81 dB.
    assert voice.level_db(quiet, CALIBRATION_DB) == pytest.approx(41.0, abs=0.1)
    assert voice.level_db(loud, CALIBRATION_DB) == pytest.approx(81.0, abs=0.1)
    assert voice.sound_class(voice.level_db(quiet, CALIBRATION_DB), engine) == "low"
    assert voice.sound_class(voice.level_db(loud, CALIBRATION_DB), engine) == "high"
    memberships = voice.sound_classes(voice.level_db(sine(0.1), CALIBRATION_DB), engine)
    assert max(memberships, key=memberships.get) == "normal"


def test_the_level_of_a_pcm_chunk_is_the_level_of_its_samples():
    tone = sine(0.1)
    assert voice.pcm_level_db(as_pcm(tone), CALIBRATION_DB) == pytest.approx(
        voice.level_db(tone, CALIBRATION_DB), abs=0.01
    )
    assert voice.pcm_level_db(as_pcm(np.zeros(800)), CALIBRATION_DB) == 0.0
    with pytest.raises(voice.PcmError, match="not 16-bit"):
        voice.pcm_level_db(Pcm(rate=RATE, samples=base64.b64encode(b"abc").decode()), 90)


def test_prosody_tells_a_lively_voice_from_a_flat_one():
    rng = np.random.default_rng(1)
    names = list(voice.FEATURES)
    glad, sad = (
        voice.prosody(utterance("happy", rng), RATE),
        voice.prosody(utterance("sad", rng), RATE),
    )
    assert 200 < glad[names.index("pitch_hz_mean")] < 300
    assert 100 < sad[names.index("pitch_hz_mean")] < 140
    assert glad[names.index("pitch_hz_std")] > 3 * sad[names.index("pitch_hz_std")]
    assert glad[names.index("syllables_per_s")] > sad[names.index("syllables_per_s")]


@pytest.mark.django_db
def test_the_untrained_speech_classifier_contributes_nothing():
    model = active_speech_model()
    assert not model.trained
    estimate = model.estimate(utterance("sad", np.random.default_rng(0)), RATE)
    assert estimate["confidence"] == 0.0
    face = ModalityEstimate.parse("face", {"probabilities": {"happiness": 0.8, "neutral": 0.2}})
    speech = ModalityEstimate.parse("speech", estimate)
    alone, both = fuse({"face": face}), fuse({"face": face, "speech": speech})
    assert both.distribution == alone.distribution
    assert both.confidence == alone.confidence


@pytest.mark.django_db
def test_a_trained_speech_classifier_hears_the_mood_and_is_stored_as_a_version(tmp_path):
    rng = np.random.default_rng(7)
    for mood in ("happy", "sad"):
        (tmp_path / mood).mkdir()
        for i in range(8):
            voice.write_wav(tmp_path / mood / f"{i}.wav", utterance(mood, rng), RATE)
    out = io.StringIO()
    call_command("train_speech", data=tmp_path, epochs=150, activate=True, stdout=out)
    stored = PerceptionModel.objects.get(modality="speech")
    assert stored.version == 1 and stored.is_active
    losses = stored.metadata["losses"]
    assert losses[-1] < losses[0] / 4
    model = active_speech_model()
    assert model.trained
    glad = model.estimate(utterance("happy", rng), RATE)
    sad = model.estimate(utterance("sad", rng), RATE)
    assert glad["confidence"] > 0
    assert glad["probabilities"]["happiness"] > 0.8
    assert sad["probabilities"]["sadness"] > 0.8

    scored = io.StringIO()
    call_command(
        "evaluate_perception",
        modality="speech",
        data=tmp_path,
        csv=tmp_path / "s.csv",
        stdout=scored,
    )
    rows = [line.split() for line in scored.getvalue().splitlines() if " acc " in line]
    assert [row[0] for row in rows] == ["Hap", "Sad"]
    for row in rows:
        assert sum(float(cell) for cell in row[1:7]) == pytest.approx(100, abs=0.2)
    assert (
        PerceptionModel.objects.get(modality="speech").metadata["evaluations"][0]["accuracy"] > 90
    )
