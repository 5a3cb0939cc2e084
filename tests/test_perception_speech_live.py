"""The emotion in the patient's voice, read from the robot's live PCM chunks.

The link keeps each chunk as it came until perception has read its level and prosody (never
longer); perception reads the prosody with the active speech model, which says nothing until
trained.
"""

import io

import numpy as np
import pytest
from django.core.files.base import ContentFile
from django.core.management import call_command

from robot.perception import voice
from robot.pipeline import decide
from tests.cognition import observe, perceive
from tests.test_perception_voice import RATE, utterance

pytestmark = pytest.mark.django_db


def test_a_chunk_long_enough_to_tell_keeps_its_prosody_and_a_short_one_does_not():
    speech = utterance("happy", np.random.default_rng(1))
    features = voice.speech_features(speech, RATE)
    assert len(features) == len(voice.FEATURES) and all(np.isfinite(features))
    assert voice.speech_features(speech[: RATE // 10], RATE) is None


def _spoken(visit, mood: str, seconds: float):
    wav = io.BytesIO()
    voice.write_wav(wav, utterance(mood, np.random.default_rng(3)), RATE)
    observation = observe(visit, seconds, sound=None)
    observation.audio.save("spoken.wav", ContentFile(wav.getvalue()))
    return observation


def test_until_a_speech_model_is_trained_the_voice_adds_no_estimate(visit):
    observation = _spoken(visit, "sad", 0)
    assert perceive(observation.pk).speech is None
    decision = decide(observation.pk, perceive(observation.pk))
    assert "speech" not in decision.perception["modalities"]


def test_a_trained_speech_model_reads_the_mood_of_live_speech(visit, tmp_path):
    rng = np.random.default_rng(7)
    for mood in ("happy", "sad"):
        (tmp_path / mood).mkdir()
        for i in range(8):
            voice.write_wav(tmp_path / mood / f"{i}.wav", utterance(mood, rng), RATE)
    call_command("train_speech", data=tmp_path, epochs=150, activate=True, stdout=io.StringIO())
    observation = _spoken(visit, "sad", 0)
    heard = perceive(observation.pk).speech
    assert heard["source"] == "server" and heard["confidence"] > 0
    assert heard["probabilities"]["sadness"] > 0.8
    decision = decide(observation.pk, perceive(observation.pk))
    assert "speech" in decision.perception["modalities"]
    stored = observation.__class__.objects.get(pk=observation.pk)
    assert stored.emotions["speech"][0] == heard
    # Read, then gone: its level stays, the sound itself is never kept.
    assert stored.sound_db > 0 and not stored.audio
