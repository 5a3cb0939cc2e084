"""Model quality: the experts' page of perception model versions, their scores and activation.

Each evaluation is shown as the research prints it: the confusion matrix in percent, rows the
true class and columns the predicted one (Ang, Hap, Sad, Surp, Disg, Fear), with per-class
and overall accuracy and macro-F1. The views are thin; the functions below build what they show.
"""

from django.contrib import messages
from django.shortcuts import get_object_or_404, redirect, render
from django.utils.text import capfirst
from django.views.decorators.http import require_POST

from dashboard.access import requires
from robot.models import PerceptionModel
from robot.perception.expression import SHORT_NAMES, TABLE_ORDER
from robot.perception.registry import activate_model

WITHOUT_AN_ACTIVE_VERSION = {
    PerceptionModel.Modality.FACE: "the shipped mini-Xception (fer, FER2013) reads faces",
    PerceptionModel.Modality.SPEECH: "speech contributes nothing to the emotion",
    PerceptionModel.Modality.GESTURE: "head gestures contribute nothing to the emotion",
}


def heatmap(evaluation: dict) -> dict:
    """The plotly heatmap of a stored evaluation: z in percent, rows the true class.

    A class without examples has no row to score: its cells are blank (None), not 0%.
    """
    names = [SHORT_NAMES.get(name, name) for name in evaluation["classes"]]
    counts = evaluation["counts"]
    z = [
        list(row) if sum(counts[index]) else [None] * len(row)
        for index, row in enumerate(evaluation["confusion_percent"])
    ]
    return {"x": names, "y": names, "z": z, "counts": counts}


def scored(evaluation: dict, title: str) -> dict:
    """One evaluation as the page shows it: its table's rows, scores and heatmap."""
    rows = [
        {
            "name": SHORT_NAMES.get(name, name),
            "accuracy": evaluation["per_class_accuracy"][name],
            "f1": evaluation["f1"].get(name),
            "examples": sum(evaluation["counts"][index]),
        }
        for index, name in enumerate(evaluation["classes"])
        if name in evaluation["per_class_accuracy"]
    ]
    return {
        "title": title,
        "data": evaluation.get("data", ""),
        "at": evaluation.get("at", ""),
        "accuracy": evaluation["accuracy"],
        "macro_f1": evaluation["macro_f1"],
        "rows": rows,
        "heatmap": heatmap(evaluation),
    }


def evaluations_of(model: PerceptionModel) -> list[dict]:
    """The held-out score from training, then every later evaluation, oldest first."""
    shown = []
    if model.metadata.get("metrics"):
        shown.append(scored(model.metadata["metrics"], "Held out at training"))
    for number, evaluation in enumerate(model.metadata.get("evaluations", []), start=1):
        shown.append(scored(evaluation, f"Evaluation {number}"))
    return shown


def _in_table_order(counts: dict) -> dict:
    """Counts per emotion in the research's order (the database may keep another)."""
    rank = {name: index for index, name in enumerate(TABLE_ORDER)}
    return dict(sorted(counts.items(), key=lambda item: (rank.get(item[0], len(rank)), item[0])))


def summary(model: PerceptionModel) -> dict:
    """A version's line in the list: what it learned from and how well it scores."""
    data = model.metadata.get("training_data") or {}
    latest = evaluations_of(model)
    return {
        "model": model,
        "folder": data.get("folder", ""),
        "examples": _in_table_order(data.get("examples", {})),
        "train": data.get("train"),
        "held_out": data.get("held_out"),
        "score": latest[-1] if latest else None,
        "evaluations": len(model.metadata.get("evaluations", [])),
    }


def modalities() -> list[dict]:
    """Every modality with its versions, newest first, and what runs when none is active."""
    versions = PerceptionModel.objects.order_by("modality", "-version")
    shown = []
    for modality in PerceptionModel.Modality:
        its = [summary(model) for model in versions if model.modality == modality]
        shown.append(
            {
                "name": modality.value,
                "label": modality.label,
                "versions": its,
                "active": any(row["model"].is_active for row in its),
                "fallback": WITHOUT_AN_ACTIVE_VERSION[modality],
            }
        )
    return shown


@requires("robot.view_perceptionmodel")
def model_list(request):
    return render(request, "dashboard/models/list.html", {"modalities": modalities()})


@requires("robot.view_perceptionmodel")
def model_detail(request, pk):
    model = get_object_or_404(PerceptionModel, pk=pk)
    shown = evaluations_of(model)
    return render(
        request,
        "dashboard/models/detail.html",
        {
            "model": model,
            "summary": summary(model),
            "settings": [
                (name.replace("_", " "), value)
                for name, value in model.metadata.get("settings", {}).items()
            ],
            "losses": model.metadata.get("losses", []),
            "evaluations": shown,
            "heatmaps": [evaluation["heatmap"] for evaluation in shown],
        },
    )


@require_POST
@requires("robot.activate_perceptionmodel")
def model_activate(request, pk):
    model = get_object_or_404(PerceptionModel, pk=pk)
    activate_model(model)
    label = capfirst(model.get_modality_display())
    messages.success(
        request, f"{label} model v{model.version} is active from the workers' next observation."
    )
    return redirect("dashboard-models")
