from robot.management.training import TrainingCommand
from robot.models import PerceptionModel
from robot.tooling.training import train_gesture


class Command(TrainingCommand):
    help = (
        "Train the head-gesture emotion classifier on recorded head tracks and store it as the "
        "next version of the gesture model. DATA is a CSV of frames (columns sequence, t, pitch, "
        "yaw, emotion) or a folder per emotion of CSVs (t, pitch, yaw), one sequence a file."
    )
    modality = PerceptionModel.Modality.GESTURE
    data_help = "a CSV file or a folder"

    def train(self, data, options, **settings):
        return train_gesture(data, **settings)
