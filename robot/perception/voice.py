"""What the microphone tells: the sound level, its fuzzy class, and the emotion in the voice.

The level is the RMS of 16-bit PCM in dB full scale plus the microphone's calibration (the
dB SPL of a full-scale sine), so a robot's level and the server's agree. The speech-emotion
classifier reads prosody only (energy, pitch, speaking rate): no speech-emotion model with
weights can be installed offline, so it is trained here on a deployment's own recordings,
and until then it says nothing (confidence 0).
"""

import base64
import binascii
import io
import math
import wave

import numpy as np

from robot.perception.classifier import FeatureModel

MAX_DB = 140.0
FRAME_S, HOP_S = 0.025, 0.010
PITCH_HZ = (75.0, 400.0)
FEATURES = (
    "energy_db_mean",
    "energy_db_std",
    "pitch_hz_mean",
    "pitch_hz_std",
    "pitch_hz_range",
    "voiced_fraction",
    "syllables_per_s",
    "zero_crossing_rate",
)


class PcmError(ValueError):
    """A PCM chunk that cannot be read; the message says why, naming ``pcm.samples``."""


def pcm_samples(pcm) -> np.ndarray:
    """A PCM chunk's samples in [-1, 1] (``pcm`` has ``samples``, base64 of 16-bit little-endian
    samples, and ``rate``); ``PcmError`` when malformed."""
    try:
        raw = base64.b64decode(pcm.samples, validate=True)
    except (binascii.Error, ValueError):
        raise PcmError("pcm.samples: not base64") from None
    if len(raw) % 2 or not raw:
        raise PcmError("pcm.samples: not 16-bit samples")
    samples = np.frombuffer(raw, dtype="<i2")
    if samples.size > pcm.rate:
        raise PcmError("pcm.samples: longer than one second")
    return samples.astype(np.float64) / 32768.0


def level_db(samples: np.ndarray, calibration_db: float) -> float:
    """RMS level of samples in [-1, 1]: dBFS + calibration, within [0, 140]; silence is 0."""
    rms = math.sqrt(float(np.mean(np.square(samples, dtype=np.float64)))) if samples.size else 0.0
    if rms == 0:
        return 0.0
    return max(0.0, min(MAX_DB, 20 * math.log10(rms) + calibration_db))


# The observation's environment keeps a chunk's prosody under this key (never the audio), so
# the perception worker can read the emotion in the patient's voice.
SPEECH_FEATURES = "speech_prosody"
MIN_SPEECH_S = 0.25


def speech_features(samples: np.ndarray, rate: int) -> list[float] | None:
    """A PCM chunk's prosody (``FEATURES``), or None when it is too short to tell."""
    if samples.size < rate * MIN_SPEECH_S:
        return None
    features = prosody(samples, rate)
    if not np.all(np.isfinite(features)):
        return None
    return [round(float(value), 5) for value in features]


def pcm_wav(pcm) -> bytes:
    """A PCM chunk as a WAV file's bytes, to keep until perception reads it; ``PcmError`` when
    it cannot be read."""
    samples = pcm_samples(pcm)
    out = io.BytesIO()
    with wave.open(out, "wb") as wav:
        wav.setnchannels(1)
        wav.setsampwidth(2)
        wav.setframerate(pcm.rate)
        wav.writeframes((samples * 32768.0).astype("<i2").tobytes())
    return out.getvalue()


def pcm_level_db(pcm, calibration_db: float) -> float:
    return level_db(pcm_samples(pcm), calibration_db)


def sound_classes(level: float, engine) -> dict[str, float]:
    """The level's membership in each term of the rule base's ``sound`` input."""
    variable = next((v for v in engine.inputs if v.name == "sound"), None)
    if variable is None:
        raise ValueError("the rule base has no 'sound' input")
    clipped = min(max(level, variable.minimum), variable.maximum)
    return {term.name: float(term.membership(clipped)) for term in variable.terms}


def sound_class(level: float, engine) -> str:
    """The ``sound`` term the level belongs to most (ties: the first term)."""
    memberships = sound_classes(level, engine)
    return max(memberships, key=memberships.get)


def read_wav(path) -> tuple[np.ndarray, int]:
    """Mono samples in [-1, 1] and the sample rate of a 16-bit PCM WAV file (a path or an
    open binary file)."""
    with wave.open(path if hasattr(path, "read") else str(path), "rb") as wav:
        if wav.getsampwidth() != 2:
            raise ValueError(f"{path}: only 16-bit PCM WAV files can be read")
        rate, channels = wav.getframerate(), wav.getnchannels()
        samples = np.frombuffer(wav.readframes(wav.getnframes()), dtype="<i2")
    samples = samples.reshape(-1, channels).mean(axis=1) if channels > 1 else samples
    return samples.astype(np.float64) / 32768.0, rate


def write_wav(path, samples: np.ndarray, rate: int) -> None:
    """Samples in [-1, 1] as a 16-bit PCM WAV file (a path or an open binary file)."""
    pcm = (np.clip(samples, -1, 1) * 32767).astype("<i2")
    with wave.open(path if hasattr(path, "write") else str(path), "wb") as wav:
        wav.setnchannels(1)
        wav.setsampwidth(2)
        wav.setframerate(rate)
        wav.writeframes(pcm.tobytes())


def _frames(samples: np.ndarray, rate: int) -> np.ndarray:
    size, hop = int(FRAME_S * rate), int(HOP_S * rate)
    if samples.size < size:
        samples = np.pad(samples, (0, size - samples.size))
    count = 1 + (samples.size - size) // hop
    index = np.arange(size)[None, :] + hop * np.arange(count)[:, None]
    return samples[index]


def _pitch(frame: np.ndarray, rate: int) -> float | None:
    """The frame's fundamental by autocorrelation, or None when it is not voiced."""
    frame = frame - frame.mean()
    energy = float(np.dot(frame, frame))
    if energy <= 1e-10:
        return None
    correlation = np.correlate(frame, frame, "full")[frame.size - 1 :] / energy
    low, high = int(rate / PITCH_HZ[1]), min(int(rate / PITCH_HZ[0]), frame.size - 1)
    if high <= low:
        return None
    lag = low + int(np.argmax(correlation[low:high]))
    return rate / lag if correlation[lag] > 0.5 else None


def prosody(samples: np.ndarray, rate: int) -> np.ndarray:
    """The prosodic features (``FEATURES``) of an utterance."""
    frames = _frames(samples, rate)
    rms = np.sqrt(np.mean(frames**2, axis=1))
    energy_db = 20 * np.log10(np.maximum(rms, 1e-5))
    loud = energy_db > energy_db.max() - 30
    pitches = [_pitch(frame, rate) for frame, on in zip(frames, loud, strict=True) if on]
    voiced = np.array([p for p in pitches if p is not None])
    # Syllables: peaks of the smoothed loudness that rise clearly above their surroundings.
    envelope = np.convolve(energy_db, np.ones(5) / 5, mode="same")
    peaks = (envelope[1:-1] > envelope[:-2]) & (envelope[1:-1] >= envelope[2:])
    peaks &= envelope[1:-1] > np.median(envelope) + 3
    duration = samples.size / rate
    crossings = np.mean(np.abs(np.diff(np.sign(samples)))) / 2 if samples.size > 1 else 0.0
    return np.array(
        [
            energy_db[loud].mean(),
            energy_db[loud].std(),
            voiced.mean() if voiced.size else 0.0,
            voiced.std() if voiced.size else 0.0,
            np.ptp(voiced) if voiced.size else 0.0,
            voiced.size / max(1, loud.sum()),
            peaks.sum() / max(duration, 1e-3),
            crossings,
        ],
        dtype=np.float32,
    )


class SpeechModel(FeatureModel):
    """The speech-emotion classifier over prosody; untrained, it says nothing."""

    FEATURES = FEATURES

    def estimate(self, samples: np.ndarray, rate: int) -> dict:
        """The speech modality's estimate for the fusion: confidence 0 until trained."""
        return self.estimate_of(prosody(samples, rate))
