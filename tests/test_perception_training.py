"""Experts train and score perception models on their own examples, one folder per emotion."""

import csv
import io

import cv2
import numpy as np
import pytest
from django.core.management import call_command
from skimage import data as sample_images

from robot.models import PerceptionModel
from robot.perception.registry import active_expression_model, deactivate
from robot.tooling.training import Evaluation

pytestmark = pytest.mark.django_db


def portrait():
    photo = cv2.cvtColor(sample_images.astronaut(), cv2.COLOR_RGB2BGR)
    return photo[20:220, 130:330]


def variations(image, count, seed):
    """Shifted, scaled and slightly turned copies, as a camera would see one face over time."""
    rng = np.random.default_rng(seed)
    h, w = image.shape[:2]
    for _ in range(count):
        turn = cv2.getRotationMatrix2D((w / 2, h / 2), rng.uniform(-8, 8), rng.uniform(0.9, 1.1))
        turn[:, 2] += rng.uniform(-8, 8, size=2)
        yield cv2.warpAffine(image, turn, (w, h), borderMode=cv2.BORDER_REFLECT)


@pytest.fixture
def faces(tmp_path):
    """Happiness: the smiling astronaut; sadness: her face upside down (the mouth turned)."""
    root = tmp_path / "faces"
    for folder, image in (("happy", portrait()), ("sad", cv2.flip(portrait(), 0))):
        (root / folder).mkdir(parents=True)
        for i, copy in enumerate(variations(image, 10, seed=len(folder))):
            cv2.imwrite(str(root / folder / f"{i}.jpg"), copy)
    return root


def rows_of_the_matrix(printed: str) -> dict[str, list[float]]:
    rows = {}
    for line in printed.splitlines():
        name, *cells = line.split()
        if name in ("Ang", "Hap", "Sad", "Surp", "Disg", "Fear") and "acc" in cells:
            rows[name] = [float(c) for c in cells[: cells.index("acc")]]
    return rows


def test_training_the_research_cnn_lowers_the_loss_and_stores_a_new_version(faces, tmp_path):
    out = io.StringIO()
    call_command(
        "train_expression", data=faces, arch="research", epochs=4, out=tmp_path / "m.pt", stdout=out
    )
    first = PerceptionModel.objects.get()
    losses = first.metadata["losses"]
    assert len(losses) == 4 and losses[-1] < losses[0]
    assert first.version == 1 and first.architecture == "research"
    assert first.classes == ["happiness", "sadness"]
    assert first.metadata["training_data"]["examples"] == {"happiness": 10, "sadness": 10}
    assert first.metadata["metrics"]["csv"].startswith("true,Ang,Hap,Sad")
    assert (tmp_path / "m.pt").stat().st_size == first.file.size
    assert "Stored face model v1 (research)" in out.getvalue()

    call_command(
        "train_expression", data=faces, arch="research", epochs=1, activate=True, stdout=out
    )
    second = PerceptionModel.objects.get(version=2)
    assert second.is_active
    # Workers follow the activation: the trained network now reads the faces, loaded once.
    model = active_expression_model()
    assert active_expression_model() is model
    assert (model.version, model.architecture) == ("face-v2", "research")
    assert set(model.probabilities([portrait()])[0]) >= {"happiness", "sadness", "neutral"}
    deactivate("face")
    assert active_expression_model().version == "fer-mini-xception"


def test_the_mini_xception_can_be_fine_tuned_from_the_shipped_weights(faces):
    call_command(
        "train_expression", data=faces, arch="mini_xception", epochs=2, stdout=io.StringIO()
    )
    model = PerceptionModel.objects.get()
    assert model.architecture == "mini_xception"
    assert model.metadata["losses"][-1] < model.metadata["losses"][0]


def test_evaluation_prints_the_research_table_whose_rows_sum_to_100(faces, tmp_path):
    out = io.StringIO()
    call_command(
        "evaluate_perception", modality="face", data=faces, csv=tmp_path / "e.csv", stdout=out
    )
    printed = out.getvalue()
    header = next(line for line in printed.splitlines() if line.startswith("true"))
    assert header.split()[3:] == ["Ang", "Hap", "Sad", "Surp", "Disg", "Fear"]
    rows = rows_of_the_matrix(printed)
    assert set(rows) == {"Hap", "Sad"}
    for cells in rows.values():
        assert sum(cells) == pytest.approx(100, abs=0.2)
    # The shipped model sees the smiling astronaut as happy, whatever the camera did.
    assert rows["Hap"][1] == 100.0
    assert "macro-F1" in printed
    saved = list(csv.reader((tmp_path / "e.csv").open()))
    assert saved[0][:7] == ["true", "Ang", "Hap", "Sad", "Surp", "Disg", "Fear"]
    assert saved[-1][0] == "overall"


def test_the_scores_follow_from_the_confusion_matrix():
    truth = ["anger"] * 4 + ["happiness"] * 2
    guess = ["anger", "anger", "anger", "happiness", "happiness", "happiness"]
    scores = Evaluation.of(truth, guess, ("anger", "happiness"))
    assert scores.percent.tolist() == [[75.0, 25.0], [0.0, 100.0]]
    assert scores.accuracy == pytest.approx(5 / 6 * 100)
    # F1(anger) = 2·1·0.75/1.75; F1(happiness) = 2·(2/3)·1/(5/3).
    assert scores.macro_f1 == pytest.approx((6 / 7 + 0.8) / 2)


def test_an_evaluation_of_a_stored_model_is_kept_in_its_metadata(faces, tmp_path):
    call_command("train_expression", data=faces, epochs=1, activate=True, stdout=io.StringIO())
    call_command(
        "evaluate_perception",
        modality="face",
        data=faces,
        csv=tmp_path / "e.csv",
        stdout=io.StringIO(),
    )
    evaluations = PerceptionModel.objects.get().metadata["evaluations"]
    assert len(evaluations) == 1
    assert evaluations[0]["csv"] == (tmp_path / "e.csv").read_text()
    assert sum(evaluations[0]["confusion_percent"][1]) == pytest.approx(100)
