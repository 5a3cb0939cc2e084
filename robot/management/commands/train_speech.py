from pathlib import Path

from django.core.management.base import BaseCommand, CommandError

from robot.models import PerceptionModel
from robot.perception.training import train_speech


class Command(BaseCommand):
    help = (
        "Train the prosodic speech-emotion classifier on DIR (one folder of 16-bit WAV files per "
        "emotion) and store it as the next version of the speech model."
    )

    def add_arguments(self, parser):
        parser.add_argument("--data", required=True, type=Path, help="one folder per emotion")
        parser.add_argument("--epochs", type=int, default=200)
        parser.add_argument("--learning-rate", type=float, default=1e-2)
        parser.add_argument("--weight-decay", type=float, default=1e-4)
        parser.add_argument("--held-out", type=float, default=0.2, help="share kept for scoring")
        parser.add_argument("--device", help="cpu or cuda (default: cuda when present)")
        parser.add_argument("--out", type=Path, help="also write the model file here")
        parser.add_argument("--activate", action="store_true", help="make it the active model")
        parser.add_argument("--note", default="")

    def handle(self, *args, **options):
        if options["epochs"] < 1:
            raise CommandError("--epochs must be 1 or more")
        try:
            trained = train_speech(
                options["data"],
                epochs=options["epochs"],
                learning_rate=options["learning_rate"],
                weight_decay=options["weight_decay"],
                held_out=options["held_out"],
                device=options["device"],
                progress=options["verbosity"] > 0,
            )
        except ValueError as error:
            raise CommandError(str(error)) from None
        model = trained.store(
            PerceptionModel.Modality.SPEECH,
            activate=options["activate"],
            note=options["note"],
            copy_to=options["out"],
        )
        self.stdout.write(trained.summary(model))
