import platform

from django.core.management.base import BaseCommand, CommandError
from django.db import connection

from dashboard.management.commands.seed_history import add_seed_arguments, seed_options
from dashboard.tooling import history_bench, history_seed


class Command(BaseCommand):
    help = (
        "Seed a month of a ward's history (or reuse it with --skip-seed) and measure it on the "
        "database the settings name: bytes per robot-day by tier; time and peak memory of the "
        "ward and patient pages, the timeline over 1 h to 30 d, the week report, an episode "
        "and every export; a replay of one robot-day, with a live robot streaming meanwhile if "
        "asked. Each figure beside its target, PASS or FAIL."
    )

    def add_arguments(self, parser):
        add_seed_arguments(parser)
        parser.add_argument("--skip-seed", action="store_true", help="Reuse a seeded history.")
        parser.add_argument("--runs", type=int, default=3, help="Timed runs of each page.")
        parser.add_argument("--skip-replay", action="store_true")
        parser.add_argument(
            "--with-live-robot",
            action="store_true",
            help="Stream a live robot at 5 fps through the pipeline during the replay.",
        )

    def handle(self, *args, **options):
        out = self.stdout
        settings_dict = connection.settings_dict
        out.write(
            f"Database: {connection.vendor} {settings_dict['NAME']} "
            f"({platform.machine()}, Python {platform.python_version()})"
        )
        try:
            if not options["skip_seed"]:
                report = history_seed.seed(seed_options(options))
                for line in history_seed.summary(report):
                    out.write(line)
            patient, nurse = history_bench.seeded_patient()
            out.write("")
            for line in history_bench.storage_lines(history_bench.storage()):
                out.write(line)
            out.write("")
            out.write(
                f"Pages and exports for {patient.full_name} (median of {options['runs']} runs; "
                f"target: under {history_bench.TARGET_MS:g} ms to the page or to an export's "
                f"first row, under {history_bench.TARGET_EXPORT_MB:g} MB peak)"
            )
            measured = history_bench.pages(patient, nurse, runs=options["runs"])
            for line in history_bench.page_lines(measured):
                out.write(line)
            if not options["skip_replay"]:
                out.write("")
                result = history_bench.run_replay(patient, nurse, options["with_live_robot"])
                for line in history_bench.replay_lines(result):
                    out.write(line)
        except (history_seed.SeedError, history_bench.BenchError) as error:
            raise CommandError(str(error)) from None
