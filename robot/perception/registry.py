"""Perception models as data: stored versions, the active one per modality, loaded once.

Like the rule base, each process loads a modality's active model once and follows the
knowledge base's revision (robot.revision) to see whether another has been activated since, so
workers follow an activation without a restart. With none active, faces are read by the shipped
mini-Xception and speech and gestures contribute nothing.
"""

import io
import threading
from collections.abc import Callable
from functools import partial

import torch
from django.core.files.base import ContentFile
from django.db import transaction
from django.db.models import Max

from robot import revision
from robot.models import PerceptionModel
from robot.perception import expression, gesture, voice

FORMAT = 1


def dump_network(network: torch.nn.Module, architecture: str, classes, **extra) -> bytes:
    """A model file: the weights, the architecture and classes, and any tensors it needs."""
    buffer = io.BytesIO()
    state = {name: tensor.detach().cpu() for name, tensor in network.state_dict().items()}
    torch.save(
        {
            "format": FORMAT,
            "architecture": architecture,
            "classes": list(classes),
            "state_dict": state,
            **extra,
        },
        buffer,
    )
    return buffer.getvalue()


def read_model_file(data: bytes) -> dict:
    """A model file's contents; tensors and plain values only (no code is unpickled)."""
    stored = torch.load(io.BytesIO(data), map_location="cpu", weights_only=True)
    if stored.get("format") != FORMAT:
        raise ValueError(f"unknown model file format {stored.get('format')!r}")
    return stored


@transaction.atomic
def register(
    modality: str,
    contents: bytes,
    architecture: str,
    classes,
    metadata: dict,
    activate: bool = False,
    note: str = "",
) -> PerceptionModel:
    """Store a new version of a modality's model; the next version number is the modality's."""
    latest = PerceptionModel.objects.filter(modality=modality).aggregate(Max("version"))
    version = (latest["version__max"] or 0) + 1
    model = PerceptionModel(
        modality=modality,
        version=version,
        architecture=architecture,
        classes=list(classes),
        metadata=metadata,
        note=note[:200],
    )
    model.file.save(f"{modality}-v{version}-{architecture}.pt", ContentFile(contents), save=False)
    model.save()
    if activate:
        activate_model(model)
    return model


@transaction.atomic
def activate_model(model: PerceptionModel) -> None:
    others = PerceptionModel.objects.filter(modality=model.modality, is_active=True)
    others.exclude(pk=model.pk).update(is_active=False)
    PerceptionModel.objects.filter(pk=model.pk).update(is_active=True)
    model.is_active = True
    revision.changed()


def deactivate(modality: str) -> None:
    """Go back to the shipped model (faces) or to none (speech, gestures)."""
    PerceptionModel.objects.filter(modality=modality, is_active=True).update(is_active=False)
    revision.changed()


def load(model: PerceptionModel):
    """The usable model of a stored version: an ``ExpressionModel``, ``SpeechModel`` or
    ``GestureModel``."""
    with model.file.open("rb") as stored:
        contents = read_model_file(stored.read())
    metadata = {**model.metadata, "version": model.version}
    name = f"{model.modality}-v{model.version}"
    if model.modality == PerceptionModel.Modality.FACE:
        network = expression.build(contents["architecture"], tuple(contents["classes"]))
        network.load_state_dict(contents["state_dict"])
        return expression.ExpressionModel(
            network, tuple(contents["classes"]), contents["architecture"], name, metadata
        )
    if model.modality == PerceptionModel.Modality.SPEECH:
        return voice.SpeechModel.from_file(contents, name)
    if model.modality == PerceptionModel.Modality.GESTURE:
        return gesture.GestureModel.from_file(contents, name)
    raise ValueError(f"no loader for {model.modality} models")


_lock = threading.Lock()
_loaded: dict[str, tuple[int, object]] = {}
SHIPPED: dict[str, Callable[[], object]] = {
    PerceptionModel.Modality.FACE: expression.default_model,
    PerceptionModel.Modality.SPEECH: voice.SpeechModel.untrained,
    PerceptionModel.Modality.GESTURE: gesture.GestureModel.untrained,
}


def _one_thread_for_inference() -> None:
    # OpenCV's detector and torch each keep a thread pool; alternating between them on every
    # frame makes torch's threads spin against OpenCV's (a face took 190-560 ms instead of 7).
    # A worker process reads one frame at a time, so one torch thread is also the fastest.
    if torch.get_num_threads() != 1:
        torch.set_num_threads(1)


def _active_id(modality: str) -> int:
    return (
        PerceptionModel.objects.filter(modality=modality, is_active=True)
        .values_list("pk", flat=True)
        .first()
    ) or 0


def active(modality: str):
    """The modality's active model, loaded once per process and version (0: the shipped one)."""
    _one_thread_for_inference()
    active_id = revision.kept(("model", modality), partial(_active_id, modality))
    with _lock:
        cached = _loaded.get(modality)
        if cached is None or cached[0] != active_id:
            if active_id:
                usable = load(PerceptionModel.objects.get(pk=active_id))
            else:
                usable = SHIPPED[modality]()
            _loaded[modality] = cached = (active_id, usable)
        return cached[1]


def active_expression_model() -> expression.ExpressionModel:
    return active(PerceptionModel.Modality.FACE)


def active_speech_model() -> "voice.SpeechModel":
    return active(PerceptionModel.Modality.SPEECH)


def active_gesture_model() -> "gesture.GestureModel":
    return active(PerceptionModel.Modality.GESTURE)
