"""Training and evaluating perception models on a folder of examples, one folder per emotion.

Training holds a share of each class out, scores the network on it in the research's layout,
and returns everything a ``PerceptionModel`` keeps: the file, the classes, and metadata that
summarise the data, the settings, the loss per epoch and the metrics.
"""

import csv
import io
import random
from collections import Counter
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np
import torch
from torch import nn
from tqdm import tqdm

from robot.perception import expression, gesture, voice
from robot.perception.expression import (
    RESEARCH_CLASSES,
    SHORT_NAMES,
    TABLE_ORDER,
    emotion_name,
)
from robot.perception.faces import crop, largest_face
from robot.perception.registry import dump_network, register

IMAGE_SUFFIXES = {".jpg", ".jpeg", ".png", ".bmp"}
AUDIO_SUFFIXES = {".wav"}


def pick_device(name: str | None = None) -> torch.device:
    """CUDA when present, unless a device is named."""
    if name:
        return torch.device(name)
    return torch.device("cuda" if torch.cuda.is_available() else "cpu")


def labelled_files(root: Path, suffixes: set[str]) -> tuple[list[tuple[Path, str]], tuple]:
    """Every example under root as (file, emotion), and the emotions in the research's order."""
    root = Path(root)
    if not root.is_dir():
        raise ValueError(f"{root} is not a folder")
    examples = []
    for folder in sorted(p for p in root.iterdir() if p.is_dir()):
        emotion = emotion_name(folder.name)
        files = sorted(p for p in folder.iterdir() if p.suffix.lower() in suffixes)
        examples += [(path, emotion) for path in files]
    classes = tuple(e for e in TABLE_ORDER if any(label == e for _, label in examples))
    if len(classes) < 2:
        raise ValueError(f"{root} needs examples of two emotions or more, in one folder each")
    return examples, classes


def split(examples: list, share: float, seed: int) -> tuple[list, list]:
    """A stratified hold-out: ``share`` of each class (at least one, when it has two)."""
    rng = random.Random(seed)
    by_class: dict[str, list] = {}
    for example in examples:
        by_class.setdefault(example[1], []).append(example)
    train, held_out = [], []
    for items in by_class.values():
        rng.shuffle(items)
        count = min(len(items) - 1, max(1, round(len(items) * share))) if share else 0
        held_out += items[:count]
        train += items[count:]
    return train, held_out


# ------------------------------------------------------------------ metrics


@dataclass
class Evaluation:
    """A confusion matrix (rows: true class, columns: predicted) and the scores from it."""

    classes: tuple[str, ...]
    counts: np.ndarray

    @classmethod
    def of(cls, truth: list[str], predicted: list[str], classes) -> "Evaluation":
        index = {name: i for i, name in enumerate(classes)}
        counts = np.zeros((len(classes), len(classes)), dtype=np.int64)
        for true, guess in zip(truth, predicted, strict=True):
            counts[index[true], index[guess]] += 1
        return cls(tuple(classes), counts)

    @property
    def percent(self) -> np.ndarray:
        totals = self.counts.sum(axis=1, keepdims=True)
        return np.divide(
            100.0 * self.counts, totals, where=totals > 0, out=np.zeros(self.counts.shape)
        )

    @property
    def present(self) -> list[int]:
        return [i for i in range(len(self.classes)) if self.counts[i].sum()]

    @property
    def per_class_accuracy(self) -> dict[str, float]:
        return {self.classes[i]: float(self.percent[i, i]) for i in self.present}

    @property
    def accuracy(self) -> float:
        total = self.counts.sum()
        return float(100.0 * np.trace(self.counts) / total) if total else 0.0

    @property
    def f1(self) -> dict[str, float]:
        scores = {}
        for i in self.present:
            hit = self.counts[i, i]
            predicted, actual = self.counts[:, i].sum(), self.counts[i].sum()
            precision = hit / predicted if predicted else 0.0
            recall = hit / actual
            total = precision + recall
            scores[self.classes[i]] = float(2 * precision * recall / total) if total else 0.0
        return scores

    @property
    def macro_f1(self) -> float:
        scores = self.f1
        return sum(scores.values()) / len(scores) if scores else 0.0

    def table(self) -> str:
        """The matrix in percent as the research prints it, with per-class accuracy and F1."""
        names = [SHORT_NAMES[c] for c in self.classes]
        width = max(6, *(len(n) for n in names)) + 1
        lines = ["true \\ predicted".ljust(17) + "".join(n.rjust(width) for n in names)]
        f1 = self.f1
        for i in self.present:
            cells = "".join(f"{v:{width}.1f}" for v in self.percent[i])
            lines.append(
                f"{names[i]:<17}{cells}   acc {self.percent[i, i]:5.1f}%"
                f"  F1 {f1[self.classes[i]]:.3f}  n={self.counts[i].sum()}"
            )
        lines.append(f"overall accuracy {self.accuracy:.1f}%   macro-F1 {self.macro_f1:.3f}")
        return "\n".join(lines)

    def csv(self) -> str:
        out = io.StringIO()
        writer = csv.writer(out, lineterminator="\n")
        names = [SHORT_NAMES[c] for c in self.classes]
        writer.writerow(["true", *names, "accuracy_percent", "f1", "examples"])
        f1 = self.f1
        for i in self.present:
            writer.writerow(
                [
                    names[i],
                    *(f"{v:.2f}" for v in self.percent[i]),
                    f"{self.percent[i, i]:.2f}",
                    f"{f1[self.classes[i]]:.4f}",
                    int(self.counts[i].sum()),
                ]
            )
        writer.writerow(
            [
                "overall",
                *[""] * len(names),
                f"{self.accuracy:.2f}",
                f"{self.macro_f1:.4f}",
                int(self.counts.sum()),
            ]
        )
        return out.getvalue()

    def as_dict(self) -> dict:
        return {
            "classes": list(self.classes),
            "confusion_percent": np.round(self.percent, 2).tolist(),
            "counts": self.counts.tolist(),
            "per_class_accuracy": self.per_class_accuracy,
            "accuracy": self.accuracy,
            "f1": self.f1,
            "macro_f1": self.macro_f1,
            "csv": self.csv(),
        }


def table_classes(data_classes) -> tuple[str, ...]:
    """The research's six emotions, and neutral when the data has it."""
    return tuple(c for c in TABLE_ORDER if c in RESEARCH_CLASSES or c in data_classes)


def best_of(probabilities: dict[str, float], classes) -> str:
    """The most probable of the table's classes (a model's other classes do not compete)."""
    return max(classes, key=lambda c: probabilities.get(c, 0.0))


# ------------------------------------------------------------------ faces


def load_face(path: Path) -> np.ndarray:
    """The face in an example image: the detector's crop, or the whole image when it is one."""
    image = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if image is None:
        raise ValueError(f"{path} is not an image")
    box = largest_face(image)
    return crop(image, box) if box is not None else image


def augment(image: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Another lighting and tint of a face, mirrored half the time.

    Brightness ×0.6–1.4 and hue ±10° (OpenCV counts hue in steps of 2°).
    """
    hsv = cv2.cvtColor(image, cv2.COLOR_BGR2HSV).astype(np.int16)
    hsv[..., 0] = (hsv[..., 0] + rng.integers(-5, 6)) % 180
    hsv[..., 2] = np.clip(hsv[..., 2] * rng.uniform(0.6, 1.4), 0, 255)
    out = cv2.cvtColor(hsv.astype(np.uint8), cv2.COLOR_HSV2BGR)
    return cv2.flip(out, 1) if rng.random() < 0.5 else out


@dataclass
class Trained:
    contents: bytes
    architecture: str
    classes: tuple[str, ...]
    metadata: dict
    losses: list[float] = field(default_factory=list)
    evaluation: Evaluation | None = None

    def store(self, modality: str, activate: bool = False, note: str = "", copy_to=None):
        """Register it as the modality's next version (and write a copy of the file)."""
        if copy_to:
            Path(copy_to).write_bytes(self.contents)
        return register(
            modality,
            self.contents,
            self.architecture,
            self.classes,
            self.metadata,
            activate=activate,
            note=note,
        )

    def summary(self, model) -> str:
        shown = [f"{loss:.4f}" for loss in self.losses]
        if len(shown) > 12:
            shown = [*shown[:5], "…", *shown[-5:]]
        lines = [f"Loss per epoch ({len(self.losses)}): {', '.join(shown)}"]
        if self.evaluation is not None:
            lines += ["On the held-out examples:", self.evaluation.table()]
        lines.append(f"Stored {model} as {model.file.name}.")
        return "\n".join(lines)


def _fit(
    network: nn.Module,
    batches: Callable[[int], Iterable[tuple[torch.Tensor, torch.Tensor]]],
    epochs: int,
    learning_rate: float,
    weight_decay: float,
    device: torch.device,
    progress: bool,
) -> list[float]:
    """Train with Adam (weight decay = L2); the mean loss of each epoch."""
    network.to(device).train()
    optimiser = torch.optim.Adam(network.parameters(), lr=learning_rate, weight_decay=weight_decay)
    loss_of = nn.CrossEntropyLoss()
    losses = []
    bar = tqdm(range(epochs), desc="training", unit="epoch", disable=not progress)
    for epoch in bar:
        total, count = 0.0, 0
        for inputs, targets in batches(epoch):
            inputs, targets = inputs.to(device), targets.to(device)
            optimiser.zero_grad()
            loss = loss_of(network(inputs), targets)
            loss.backward()
            optimiser.step()
            total += loss.item() * len(targets)
            count += len(targets)
        losses.append(total / max(count, 1))
        bar.set_postfix(loss=f"{losses[-1]:.4f}")
    network.eval().cpu()
    return losses


def _batches(rows: list, batch_size: int, seed: int):
    order = list(range(len(rows)))
    random.Random(seed).shuffle(order)
    return [order[i : i + batch_size] for i in range(0, len(order), batch_size)]


def expression_network(architecture: str, classes: tuple[str, ...]) -> nn.Module:
    """A network to train: the mini-Xception starts from the shipped FER2013 weights."""
    if architecture != "mini_xception":
        return expression.build(architecture, classes)
    network = expression.load_fer_weights()
    if classes != expression.FER_CLASSES:
        network.head = nn.Conv2d(128, len(classes), 3, padding=1)
    return network


def train_expression(
    data: Path,
    architecture: str = "research",
    epochs: int = 10,
    batch_size: int = 16,
    learning_rate: float = 1e-3,
    weight_decay: float = 1e-4,
    held_out: float = 0.2,
    seed: int = 0,
    device: str | None = None,
    progress: bool = False,
) -> Trained:
    examples, classes = labelled_files(data, IMAGE_SUFFIXES)
    train, test = split(examples, held_out, seed)
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    network = expression_network(architecture, classes)
    model = expression.ExpressionModel(network, classes, architecture)
    faces = [
        (load_face(path), classes.index(label))
        for path, label in tqdm(train, desc="faces", unit="image", disable=not progress)
    ]

    def batches(epoch: int):
        for chosen in _batches(faces, batch_size, seed + epoch):
            inputs = np.stack([model.prepare(augment(faces[i][0], rng)) for i in chosen])
            targets = [faces[i][1] for i in chosen]
            yield torch.from_numpy(inputs), torch.tensor(targets)

    chosen_device = pick_device(device)
    losses = _fit(network, batches, epochs, learning_rate, weight_decay, chosen_device, progress)
    evaluation = None
    if test:
        evaluation = evaluate_expression(model, test, classes)
    metadata = {
        "training_data": {
            "folder": str(data),
            "examples": dict(Counter(label for _, label in examples)),
            "train": len(train),
            "held_out": len(test),
        },
        "settings": {
            "architecture": architecture,
            "epochs": epochs,
            "batch_size": batch_size,
            "learning_rate": learning_rate,
            "weight_decay": weight_decay,
            "augmentation": "brightness x0.6-1.4, hue +-10 degrees, mirror",
            "device": str(chosen_device),
            "seed": seed,
        },
        "losses": losses,
        "metrics": evaluation.as_dict() if evaluation else {},
    }
    contents = dump_network(network, architecture, classes)
    return Trained(contents, architecture, classes, metadata, losses, evaluation)


def evaluate_expression(model, examples: list[tuple[Path, str]], data_classes) -> Evaluation:
    columns = table_classes(data_classes)
    truth, predicted = [], []
    for path, label in tqdm(examples, desc="evaluating", unit="image", disable=len(examples) < 50):
        reading = model.probabilities([load_face(path)])[0]
        truth.append(label)
        predicted.append(best_of(reading, columns))
    return Evaluation.of(truth, predicted, columns)


# ------------------------------------------------------------------ features (speech, gesture)


def _fit_features(
    model_class,
    features: np.ndarray,
    labels: list[str],
    classes: tuple[str, ...],
    epochs: int,
    learning_rate: float,
    weight_decay: float,
    seed: int,
    device: str | None,
    progress: bool,
):
    """A ``FeatureModel`` of that class trained on the rows of ``features``; its losses."""
    torch.manual_seed(seed)
    mean = features.mean(axis=0)
    spread = features.std(axis=0)
    scale = np.where(spread > 1e-6, spread, 1.0)
    network = model_class.network_for(len(classes))
    model = model_class(network, classes, mean, scale)
    inputs = model.standardise(features)
    targets = torch.tensor([classes.index(label) for label in labels])
    losses = _fit(
        network,
        lambda epoch: [(inputs, targets)],
        epochs,
        learning_rate,
        weight_decay,
        pick_device(device),
        progress,
    )
    return model, losses


def _feature_model_file(model, architecture: str) -> bytes:
    return dump_network(
        model.network,
        architecture,
        model.classes,
        feature_mean=torch.from_numpy(model.mean.astype(np.float32)),
        feature_scale=torch.from_numpy(model.scale.astype(np.float32)),
    )


def _metadata(data, examples, train, test, settings: dict, losses, evaluation) -> dict:
    return {
        "training_data": {
            "folder": str(data),
            "examples": dict(Counter(label for _, label in examples)),
            "train": len(train),
            "held_out": len(test),
        },
        "settings": settings,
        "losses": losses,
        "metrics": evaluation.as_dict() if evaluation else {},
    }


# ------------------------------------------------------------------ speech


def speech_features(examples: list[tuple[Path, str]]) -> np.ndarray:
    rows = []
    for path, _ in tqdm(examples, desc="prosody", unit="file", disable=len(examples) < 50):
        samples, rate = voice.read_wav(path)
        rows.append(voice.prosody(samples, rate))
    return np.stack(rows)


def train_speech(
    data: Path,
    epochs: int = 200,
    learning_rate: float = 1e-2,
    weight_decay: float = 1e-4,
    held_out: float = 0.2,
    seed: int = 0,
    device: str | None = None,
    progress: bool = False,
) -> Trained:
    examples, classes = labelled_files(data, AUDIO_SUFFIXES)
    train, test = split(examples, held_out, seed)
    model, losses = _fit_features(
        voice.SpeechModel,
        speech_features(train),
        [label for _, label in train],
        classes,
        epochs,
        learning_rate,
        weight_decay,
        seed,
        device,
        progress,
    )
    evaluation = evaluate_speech(model, test, classes) if test else None
    settings = {
        "features": list(voice.FEATURES),
        "epochs": epochs,
        "learning_rate": learning_rate,
        "weight_decay": weight_decay,
        "seed": seed,
    }
    metadata = _metadata(data, examples, train, test, settings, losses, evaluation)
    contents = _feature_model_file(model, "prosody_mlp")
    return Trained(contents, "prosody_mlp", classes, metadata, losses, evaluation)


def evaluate_speech(model, examples: list[tuple[Path, str]], data_classes) -> Evaluation:
    columns = table_classes(data_classes)
    readings = model.probabilities(speech_features(examples)) if examples else []
    truth = [label for _, label in examples]
    return Evaluation.of(truth, [best_of(r, columns) for r in readings], columns)


# ------------------------------------------------------------------ gesture


def _read_track(rows, where: str) -> np.ndarray:
    try:
        track = np.array([(float(r["t"]), float(r["pitch"]), float(r["yaw"])) for r in rows])
    except (KeyError, TypeError, ValueError) as error:
        raise ValueError(f"{where}: every row needs numbers t, pitch and yaw ({error})") from None
    return track[np.argsort(track[:, 0], kind="stable")]


def gesture_sequences(data: Path) -> tuple[list[tuple[np.ndarray, str]], tuple]:
    """Recorded head tracks as (rows of t, pitch, yaw; emotion), and their emotions in order.

    ``data`` is one CSV of frames (columns sequence, t, pitch, yaw, emotion; a sequence's
    frames share its id and emotion), or a folder per emotion of CSVs (t, pitch, yaw), each
    file one sequence. t is in seconds; pitch and yaw in degrees, as the server reads them.
    """
    data = Path(data)
    sequences = []
    if data.is_file():
        with data.open(newline="") as opened:
            grouped: dict[str, list[dict]] = {}
            for row in csv.DictReader(opened):
                grouped.setdefault(row.get("sequence") or "", []).append(row)
        for name, rows in grouped.items():
            where = f"{data}, sequence {name!r}"
            labels = {row.get("emotion") or "" for row in rows}
            if len(labels) != 1:
                raise ValueError(f"{where}: one emotion per sequence, not {sorted(labels)}")
            sequences.append((_read_track(rows, where), emotion_name(labels.pop())))
        classes = tuple(e for e in TABLE_ORDER if any(label == e for _, label in sequences))
        if len(classes) < 2:
            raise ValueError(f"{data} needs sequences of two emotions or more")
    else:
        files, classes = labelled_files(data, {".csv"})
        for path, label in files:
            with path.open(newline="") as opened:
                sequences.append((_read_track(list(csv.DictReader(opened)), str(path)), label))
    return sequences, classes


def gesture_features(sequences: list[tuple[np.ndarray, str]]) -> tuple[np.ndarray, list[str]]:
    """The features of every window of the sequences, and each window's emotion."""
    rows, labels = [], []
    for track, label in sequences:
        for features in gesture.windows(track[:, 0], track[:, 1], track[:, 2]):
            rows.append(features)
            labels.append(label)
    if not rows:
        raise ValueError(
            f"no sequence has {gesture.MIN_FRAMES} frames within {gesture.WINDOW_S:g} seconds"
        )
    return np.stack(rows), labels


def train_gesture(
    data: Path,
    epochs: int = 200,
    learning_rate: float = 1e-2,
    weight_decay: float = 1e-4,
    held_out: float = 0.2,
    seed: int = 0,
    device: str | None = None,
    progress: bool = False,
) -> Trained:
    sequences, classes = gesture_sequences(data)
    # Whole sequences are held out, so no window of a scored sequence was trained on.
    train, test = split(sequences, held_out, seed)
    features, labels = gesture_features(train)
    model, losses = _fit_features(
        gesture.GestureModel,
        features,
        labels,
        classes,
        epochs,
        learning_rate,
        weight_decay,
        seed,
        device,
        progress,
    )
    evaluation = evaluate_gesture(model, test, classes) if test else None
    settings = {
        "features": list(gesture.FEATURES),
        "window_s": gesture.WINDOW_S,
        "windows": len(labels),
        "epochs": epochs,
        "learning_rate": learning_rate,
        "weight_decay": weight_decay,
        "seed": seed,
    }
    metadata = _metadata(data, sequences, train, test, settings, losses, evaluation)
    contents = _feature_model_file(model, "movement_mlp")
    return Trained(contents, "movement_mlp", classes, metadata, losses, evaluation)


def evaluate_gesture(model, sequences: list[tuple[np.ndarray, str]], data_classes) -> Evaluation:
    columns = table_classes(data_classes)
    features, truth = gesture_features(sequences)
    readings = model.probabilities(features)
    return Evaluation.of(truth, [best_of(r, columns) for r in readings], columns)


def evaluate_folder(modality: str, model, data: Path) -> Evaluation:
    """Score a model on every example of ``data`` (one folder per emotion, or a gesture CSV)."""
    if modality == "face":
        examples, classes = labelled_files(data, IMAGE_SUFFIXES)
        return evaluate_expression(model, examples, classes)
    if modality == "speech":
        if not model.trained:
            raise ValueError("no speech model is trained yet: train one with train_speech")
        examples, classes = labelled_files(data, AUDIO_SUFFIXES)
        return evaluate_speech(model, examples, classes)
    if modality == "gesture":
        if not model.trained:
            raise ValueError("no gesture model is trained yet: train one with train_gesture")
        sequences, classes = gesture_sequences(data)
        return evaluate_gesture(model, sequences, classes)
    raise ValueError(f"unknown modality {modality!r}; known: face, speech, gesture")
