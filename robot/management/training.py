"""What the perception training commands share: their options, and train → store → report."""

from pathlib import Path

from django.core.management.base import BaseCommand, CommandError


class TrainingCommand(BaseCommand):
    """Train one modality's model on ``--data`` and store it as that modality's next version."""

    modality: str
    data_help = "one folder per emotion"
    default_epochs = 200
    default_learning_rate = 1e-2

    def add_arguments(self, parser):
        parser.add_argument("--data", required=True, type=Path, help=self.data_help)
        parser.add_argument("--epochs", type=int, default=self.default_epochs)
        parser.add_argument("--learning-rate", type=float, default=self.default_learning_rate)
        parser.add_argument("--weight-decay", type=float, default=1e-4, help="L2 regularisation")
        parser.add_argument("--held-out", type=float, default=0.2, help="share kept for scoring")
        parser.add_argument("--device", help="cpu or cuda (default: cuda when present)")
        parser.add_argument("--out", type=Path, help="also write the model file here")
        parser.add_argument("--activate", action="store_true", help="make it the active model")
        parser.add_argument("--note", default="")

    def train(self, data: Path, options: dict, **settings):
        """The trained model (``robot.tooling.training``'s result) for these settings."""
        raise NotImplementedError

    def handle(self, *args, **options):
        if options["epochs"] < 1:
            raise CommandError("--epochs must be 1 or more")
        if not options["data"].exists():
            raise CommandError(f"{options['data']} does not exist")
        try:
            trained = self.train(
                options["data"],
                options,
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
            self.modality,
            activate=options["activate"],
            note=options["note"],
            copy_to=options["out"],
        )
        self.stdout.write(trained.summary(model))
