"""Perception fusion: one emotion distribution from face, speech and gesture.

Each modality gives probabilities over six emotions plus neutral and a confidence. The
fused distribution is their confidence-weighted mean. The fused confidence adds up the
present modalities' confidences, each counted by how much that modality can be trusted,
so a missing modality lowers confidence instead of reading as a calm zero.
"""

import math
from dataclasses import dataclass, field

EMOTIONS = ("anger", "disgust", "fear", "happiness", "sadness", "surprise", "neutral")
NEGATIVE = ("anger", "disgust", "fear", "sadness", "surprise")
MODALITY_RELIABILITY = {"face": 0.5, "speech": 0.3, "gesture": 0.2}
SOURCES = ("server", "client")


class PerceptionError(ValueError):
    """A modality's estimate cannot be read; the message names the modality and field."""


@dataclass(frozen=True)
class ModalityEstimate:
    probabilities: dict[str, float]
    confidence: float
    source: str = "server"

    @classmethod
    def parse(cls, modality: str, raw: dict) -> "ModalityEstimate":
        if modality not in MODALITY_RELIABILITY:
            known = ", ".join(MODALITY_RELIABILITY)
            raise PerceptionError(f"unknown modality {modality!r}; known: {known}")
        if not isinstance(raw, dict):
            raise PerceptionError(f"{modality}: expected an object")
        probabilities = raw.get("probabilities")
        if not isinstance(probabilities, dict) or not probabilities:
            raise PerceptionError(f"{modality}.probabilities: expected emotion -> probability")
        unknown = sorted(set(probabilities) - set(EMOTIONS))
        if unknown:
            raise PerceptionError(
                f"{modality}.probabilities: unknown emotion {unknown[0]!r}; "
                f"known: {', '.join(EMOTIONS)}"
            )
        cleaned = {}
        for emotion in EMOTIONS:
            value = probabilities.get(emotion, 0.0)
            cleaned[emotion] = _unit(value, f"{modality}.probabilities.{emotion}", upper=None)
        total = sum(cleaned.values())
        if total <= 0:
            raise PerceptionError(f"{modality}.probabilities: all zero")
        confidence = _unit(raw.get("confidence", 1.0), f"{modality}.confidence", upper=1.0)
        source = raw.get("source", "server")
        if source not in SOURCES:
            raise PerceptionError(f"{modality}.source must be one of {', '.join(SOURCES)}")
        normalised = {emotion: value / total for emotion, value in cleaned.items()}
        return cls(probabilities=normalised, confidence=confidence, source=source)


def _unit(value, name: str, upper: float | None) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise PerceptionError(f"{name} must be a finite number, not {value!r}")
    if value < 0 or (upper is not None and value > upper):
        raise PerceptionError(f"{name} = {value:g} is outside [0, {upper or 'inf'}]")
    return float(value)


@dataclass(frozen=True)
class FusedEmotion:
    distribution: dict[str, float] = field(default_factory=dict)
    confidence: float = 0.0
    modalities: tuple[str, ...] = ()

    @property
    def present(self) -> bool:
        return bool(self.modalities) and self.confidence > 0

    @property
    def valence(self) -> float | None:
        """P(happiness) − P(sadness, fear, disgust, surprise, anger), in [-1, 1]."""
        if not self.present:
            return None
        negative = sum(self.distribution[e] for e in NEGATIVE)
        return max(-1.0, min(1.0, self.distribution["happiness"] - negative))

    @property
    def negative(self) -> float:
        return sum(self.distribution.get(e, 0.0) for e in NEGATIVE)

    def as_dict(self) -> dict:
        return {
            "distribution": self.distribution,
            "confidence": self.confidence,
            "modalities": list(self.modalities),
            "valence": self.valence,
        }


def choose_estimates(raw: dict) -> dict[str, ModalityEstimate]:
    """One estimate per modality; the server's models win over a client's own estimate.

    ``raw`` maps a modality to one estimate, or to a list of estimates from both sources.
    """
    chosen: dict[str, ModalityEstimate] = {}
    for modality, entry in raw.items():
        entries = entry if isinstance(entry, list) else [entry]
        estimates = [ModalityEstimate.parse(modality, item) for item in entries]
        estimates.sort(key=lambda estimate: SOURCES.index(estimate.source))
        if estimates:
            chosen[modality] = estimates[0]
    return chosen


def fuse(estimates: dict[str, ModalityEstimate]) -> FusedEmotion:
    weight_total = sum(e.confidence for e in estimates.values())
    if weight_total <= 0:
        return FusedEmotion(modalities=tuple(estimates))
    distribution = {
        emotion: sum(e.confidence * e.probabilities[emotion] for e in estimates.values())
        / weight_total
        for emotion in EMOTIONS
    }
    confidence = sum(MODALITY_RELIABILITY[m] * e.confidence for m, e in estimates.items())
    return FusedEmotion(
        distribution=distribution,
        confidence=min(1.0, confidence),
        modalities=tuple(sorted(estimates)),
    )


def negative_share(stored_estimate) -> float | None:
    """P(negative emotions) of one modality's stored estimate (the first, if several)."""
    if isinstance(stored_estimate, list):
        stored_estimate = stored_estimate[0] if stored_estimate else None
    if not isinstance(stored_estimate, dict):
        return None
    probabilities = stored_estimate.get("probabilities") or {}
    total = sum(probabilities.values())
    if not total:
        return None
    return sum(probabilities.get(emotion, 0.0) for emotion in NEGATIVE) / total
