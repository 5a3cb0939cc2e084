from django.core.management.base import BaseCommand, CommandError

from robot.perception.registry import active_expression_model
from robot.tooling.bench_perception import bench, bench_batches, machine
from robot.tooling.simulator import FaceCamera


class Command(BaseCommand):
    help = (
        "Time perception on this machine, stage by stage (decode, face detection, expression, "
        "head pitch, sound level), on a 640×480 frame of a face 60 cm from the camera."
    )

    def add_arguments(self, parser):
        parser.add_argument("--frames", type=int, default=50)
        parser.add_argument("--distance", type=float, default=60.0, help="cm from the camera")
        parser.add_argument(
            "--batches",
            default="1,2,4,8",
            help="batch sizes to time the expression network at, comma-separated",
        )

    def handle(self, *args, **options):
        if options["frames"] < 1:
            raise CommandError("--frames must be 1 or more")
        try:
            sizes = [int(size) for size in options["batches"].split(",")]
        except ValueError:
            raise CommandError("--batches takes whole numbers, e.g. 1,2,4,8") from None
        if not sizes or min(sizes) < 1:
            raise CommandError("--batches takes sizes of 1 or more")
        model = active_expression_model()
        jpeg = FaceCamera().jpeg(options["distance"])
        timings = bench(jpeg, model, options["frames"])
        self.stdout.write(f"{options['frames']} frames, model {model.version}, {machine()}")
        self.stdout.write(f"{'stage':<16}{'median ms':>10}{'p95 ms':>10}")
        for stage, figures in timings.items():
            self.stdout.write(f"{stage:<16}{figures['median']:>10.2f}{figures['p95']:>10.2f}")
        self.stdout.write("")
        self.stdout.write("expression network, faces read together (median of 30 passes)")
        self.stdout.write(f"{'faces':<16}{'batch ms':>10}{'per face':>10}")
        for size, figures in bench_batches(jpeg, model, sizes).items():
            self.stdout.write(
                f"{size:<16}{figures['batch_ms']:>10.2f}{figures['per_face_ms']:>10.2f}"
            )
