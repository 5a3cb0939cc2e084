from robot.management.training import TrainingCommand
from robot.models import PerceptionModel
from robot.perception.expression import ARCHITECTURES
from robot.tooling.training import train_expression


class Command(TrainingCommand):
    help = (
        "Train a facial-expression model on DIR (one folder of images per emotion) and store it "
        "as the next version of the face model."
    )
    modality = PerceptionModel.Modality.FACE
    default_epochs = 10
    default_learning_rate = 1e-3

    def add_arguments(self, parser):
        super().add_arguments(parser)
        parser.add_argument("--arch", choices=sorted(ARCHITECTURES), default="research")
        parser.add_argument("--batch-size", type=int, default=16)

    def train(self, data, options, **settings):
        return train_expression(
            data, architecture=options["arch"], batch_size=options["batch_size"], **settings
        )
