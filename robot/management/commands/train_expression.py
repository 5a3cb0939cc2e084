from pathlib import Path

from django.core.management.base import BaseCommand, CommandError

from robot.models import PerceptionModel
from robot.perception.expression import ARCHITECTURES
from robot.perception.training import train_expression


class Command(BaseCommand):
    help = (
        "Train a facial-expression model on DIR (one folder of images per emotion) and store it "
        "as the next version of the face model."
    )

    def add_arguments(self, parser):
        parser.add_argument("--data", required=True, type=Path, help="one folder per emotion")
        parser.add_argument("--arch", choices=sorted(ARCHITECTURES), default="research")
        parser.add_argument("--epochs", type=int, default=10)
        parser.add_argument("--batch-size", type=int, default=16)
        parser.add_argument("--learning-rate", type=float, default=1e-3)
        parser.add_argument("--weight-decay", type=float, default=1e-4, help="L2 regularisation")
        parser.add_argument("--held-out", type=float, default=0.2, help="share kept for scoring")
        parser.add_argument("--device", help="cpu or cuda (default: cuda when present)")
        parser.add_argument("--out", type=Path, help="also write the model file here")
        parser.add_argument("--activate", action="store_true", help="make it the active model")
        parser.add_argument("--note", default="")

    def handle(self, *args, **options):
        if options["epochs"] < 1:
            raise CommandError("--epochs must be 1 or more")
        try:
            trained = train_expression(
                options["data"],
                architecture=options["arch"],
                epochs=options["epochs"],
                batch_size=options["batch_size"],
                learning_rate=options["learning_rate"],
                weight_decay=options["weight_decay"],
                held_out=options["held_out"],
                device=options["device"],
                progress=options["verbosity"] > 0,
            )
        except ValueError as error:
            raise CommandError(str(error)) from None
        model = trained.store(
            PerceptionModel.Modality.FACE,
            activate=options["activate"],
            note=options["note"],
            copy_to=options["out"],
        )
        self.stdout.write(trained.summary(model))
