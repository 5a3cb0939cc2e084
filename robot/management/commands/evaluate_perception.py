from pathlib import Path

from django.core.management.base import BaseCommand, CommandError
from django.utils import timezone

from robot.models import PerceptionModel
from robot.perception.registry import active, load
from robot.tooling.training import evaluate_folder


class Command(BaseCommand):
    help = (
        "Score a perception model on DATA (a folder per emotion): the confusion matrix in percent "
        "(rows: true class; columns: predicted, Ang Hap Sad Surp Disg Fear), per-class and overall "
        "accuracy and macro-F1, saved as CSV and kept in the model's metadata."
    )

    def add_arguments(self, parser):
        parser.add_argument("--modality", choices=["face", "speech", "gesture"], required=True)
        parser.add_argument(
            "--data",
            required=True,
            type=Path,
            help="one folder per emotion (gestures: also a CSV of frames, as train_gesture reads)",
        )
        parser.add_argument(
            "--model-version",
            type=int,
            help="the stored version to score (default: the active one)",
        )
        parser.add_argument(
            "--csv", type=Path, help="where to save the table (default: evaluation-MODEL.csv here)"
        )

    def handle(self, *args, **options):
        modality = options["modality"]
        stored = self._stored(modality, options["model_version"])
        model = load(stored) if stored else active(modality)
        try:
            evaluation = evaluate_folder(modality, model, options["data"])
        except ValueError as error:
            raise CommandError(str(error)) from None
        name = f"{modality}-v{stored.version}" if stored else f"{modality}-shipped"
        path = options["csv"] or Path(f"evaluation-{name}.csv")
        path.write_text(evaluation.csv())
        if stored:
            record = {
                "data": str(options["data"]),
                "at": timezone.now().isoformat(),
                "csv_file": str(path),
                **evaluation.as_dict(),
            }
            stored.metadata = {
                **stored.metadata,
                "evaluations": [*stored.metadata.get("evaluations", []), record],
            }
            stored.save(update_fields=["metadata"])
        self.stdout.write(f"{name} on {options['data']}:")
        self.stdout.write(evaluation.table())
        self.stdout.write(f"Saved as {path}.")

    def _stored(self, modality: str, version: int | None) -> PerceptionModel | None:
        models = PerceptionModel.objects.filter(modality=modality)
        if version is None:
            return models.filter(is_active=True).first()
        found = models.filter(version=version).first()
        if found is None:
            raise CommandError(f"there is no {modality} model version {version}")
        return found
