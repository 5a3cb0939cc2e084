"""Perception fusion: one emotion distribution from face, speech and gesture.

Each modality gives probabilities over six emotions plus neutral and a confidence. The
fused distribution is their confidence-weighted mean. The fused confidence adds up the
present modalities' confidences, each counted by how much that modality can be trusted,
so a missing modality lowers confidence instead of reading as a calm zero.
"""

from dataclasses import dataclass, field
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from robot.vocabulary import EMOTIONS, MODALITY_RELIABILITY, NEGATIVE_EMOTIONS, SOURCES


class PerceptionError(ValueError):
    """A modality's estimate cannot be read; the message names the modality and field."""


Probability = Annotated[float, Field(ge=0, le=1, allow_inf_nan=False)]


class EmotionEstimate(BaseModel):
    """One modality's reading, as a robot sends it: probabilities over the emotions (any
    omitted is 0) and how sure it is. The one schema of an estimate: the robot protocol
    validates what robots send with it, and fusion what is stored."""

    model_config = ConfigDict(extra="forbid", frozen=True, strict=True)

    probabilities: dict[Literal[EMOTIONS], Probability]
    confidence: Probability = 1.0


class StoredEstimate(EmotionEstimate):
    """An estimate as an observation keeps it, with who read it."""

    source: Literal[SOURCES] = "server"
    # The version of the server's model that read it.
    model: str | int | None = None


@dataclass(frozen=True)
class ModalityEstimate:
    probabilities: dict[str, float]
    confidence: float
    source: str = "server"

    @classmethod
    def parse(cls, modality: str, raw) -> "ModalityEstimate":
        """The stored estimate, its probabilities normalised; ``PerceptionError`` naming the
        modality and the field when it cannot be read."""
        if modality not in MODALITY_RELIABILITY:
            known = ", ".join(MODALITY_RELIABILITY)
            raise PerceptionError(f"unknown modality {modality!r}; known: {known}")
        try:
            estimate = StoredEstimate.model_validate(raw)
        except ValidationError as error:
            first = error.errors()[0]
            where = ".".join(str(part) for part in (modality, *first["loc"]))
            raise PerceptionError(f"{where}: {first['msg']}") from None
        total = sum(estimate.probabilities.values())
        if total <= 0:
            raise PerceptionError(f"{modality}.probabilities: all zero")
        normalised = {e: estimate.probabilities.get(e, 0.0) / total for e in EMOTIONS}
        return cls(normalised, estimate.confidence, estimate.source)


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
        negative = sum(self.distribution[e] for e in NEGATIVE_EMOTIONS)
        return max(-1.0, min(1.0, self.distribution["happiness"] - negative))

    @property
    def negative(self) -> float:
        return sum(self.distribution.get(e, 0.0) for e in NEGATIVE_EMOTIONS)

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
    return sum(probabilities.get(emotion, 0.0) for emotion in NEGATIVE_EMOTIONS) / total
