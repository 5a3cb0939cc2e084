from robot.management.training import TrainingCommand
from robot.models import PerceptionModel
from robot.tooling.training import train_speech


class Command(TrainingCommand):
    help = (
        "Train the prosodic speech-emotion classifier on DIR (one folder of 16-bit WAV files per "
        "emotion) and store it as the next version of the speech model."
    )
    modality = PerceptionModel.Modality.SPEECH

    def train(self, data, options, **settings):
        return train_speech(data, **settings)
