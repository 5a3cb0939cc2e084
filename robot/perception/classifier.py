"""A small trainable classifier from a modality's measured features to RNA's emotions.

Speech (prosody) and head gestures (movement) both read a handful of numbers per example:
their features are standardised with the training set's mean and spread and go through a
small network. Until a deployment trains one on its own examples, it says nothing: its
estimates carry confidence 0, so the fusion reads the other modalities alone.
"""

from dataclasses import dataclass
from typing import ClassVar

import numpy as np
import torch
from torch import nn

from robot.vocabulary import EMOTIONS

TRAINED_CONFIDENCE = 0.9


class FeatureNet(nn.Module):
    """Standardised features to emotion logits: one hidden layer, with a little dropout."""

    def __init__(self, classes: int, features: int, hidden: int = 16):
        super().__init__()
        self.layers = nn.Sequential(
            nn.Linear(features, hidden), nn.ReLU(), nn.Dropout(0.1), nn.Linear(hidden, classes)
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.layers(x)


@dataclass
class FeatureModel:
    """A feature classifier with its feature scaling; a subclass names its ``FEATURES``."""

    network: FeatureNet | None
    classes: tuple[str, ...]
    mean: np.ndarray
    scale: np.ndarray
    version: str = "untrained"

    FEATURES: ClassVar[tuple[str, ...]] = ()

    @classmethod
    def network_for(cls, classes: int) -> FeatureNet:
        return FeatureNet(classes, len(cls.FEATURES))

    @classmethod
    def untrained(cls):
        count = len(cls.FEATURES)
        return cls(None, EMOTIONS, np.zeros(count), np.ones(count))

    @classmethod
    def from_file(cls, contents: dict, version: str):
        classes = tuple(contents["classes"])
        network = cls.network_for(len(classes))
        network.load_state_dict(contents["state_dict"])
        network.eval()
        mean, scale = contents["feature_mean"].numpy(), contents["feature_scale"].numpy()
        return cls(network, classes, mean, scale, version)

    @property
    def trained(self) -> bool:
        return self.network is not None

    def standardise(self, features: np.ndarray) -> torch.Tensor:
        return torch.from_numpy(((features - self.mean) / self.scale).astype(np.float32))

    @torch.inference_mode()
    def probabilities(self, features: np.ndarray) -> list[dict[str, float]]:
        """Each row of features' distribution over RNA's emotions."""
        if not self.trained:
            return [dict.fromkeys(EMOTIONS, 1.0 / len(EMOTIONS)) for _ in np.atleast_2d(features)]
        output = torch.softmax(self.network(self.standardise(np.atleast_2d(features))), dim=1)
        readings = []
        for row in output.numpy():
            reading = dict.fromkeys(EMOTIONS, 0.0)
            reading.update({name: float(p) for name, p in zip(self.classes, row, strict=True)})
            readings.append(reading)
        return readings

    def estimate_of(self, features: np.ndarray) -> dict:
        """The modality's estimate for the fusion: confidence 0 until trained."""
        return {
            "probabilities": self.probabilities(features)[0],
            "confidence": TRAINED_CONFIDENCE if self.trained else 0.0,
            "source": "server",
            "model": self.version,
        }
