from django.core.management.base import BaseCommand, CommandError

from robot.perception.bench import bench, machine
from robot.perception.registry import active_expression_model
from robot.simulator import FaceCamera


class Command(BaseCommand):
    help = (
        "Time perception on this machine, stage by stage (decode, face detection, expression, "
        "head pitch, sound level), on a 640×480 frame of a face 60 cm from the camera."
    )

    def add_arguments(self, parser):
        parser.add_argument("--frames", type=int, default=50)
        parser.add_argument("--distance", type=float, default=60.0, help="cm from the camera")

    def handle(self, *args, **options):
        if options["frames"] < 1:
            raise CommandError("--frames must be 1 or more")
        model = active_expression_model()
        jpeg = FaceCamera().jpeg(options["distance"])
        timings = bench(jpeg, model, options["frames"])
        self.stdout.write(f"{options['frames']} frames, model {model.version}, {machine()}")
        self.stdout.write(f"{'stage':<16}{'median ms':>10}{'p95 ms':>10}")
        for stage, figures in timings.items():
            self.stdout.write(f"{stage:<16}{figures['median']:>10.2f}{figures['p95']:>10.2f}")
