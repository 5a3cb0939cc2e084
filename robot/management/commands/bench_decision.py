import os

import dj_database_url
from django.core.management import call_command
from django.core.management.base import BaseCommand, CommandError

from robot.tooling import bench_decision, bench_pipeline

BENCH_DATABASE = "rna_bench_decision"


class Command(BaseCommand):
    help = (
        "Time a decision through the live pipeline at the start of a visit and after many "
        "earlier decisions in the same visit and patient (default 100,000), on a database of "
        "the benchmark's own: PostgreSQL from DATABASE_URL, or SQLite with --embedded."
    )

    def add_arguments(self, parser):
        parser.add_argument("--earlier", type=int, default=100_000)
        parser.add_argument("--decisions", type=int, default=300, help="Timed per phase.")
        parser.add_argument("--warmup", type=int, default=30, help="Untimed decisions first.")
        parser.add_argument("--embedded", action="store_true", help="SQLite, as the demo runs.")
        parser.add_argument("--database", default=BENCH_DATABASE)

    def handle(self, *args, **options):
        if options["earlier"] < 1 or options["decisions"] < 10 or options["warmup"] < 0:
            raise CommandError("--earlier must be 1 or more, --decisions 10 or more")
        data_dir = bench_pipeline.temporary_data_dir()
        try:
            where = self._use_own_database(options, data_dir)
            call_command("migrate", verbosity=0)
            self.stdout.write(f"Decision cost on {where}; {bench_pipeline.machine()}")
            bench_decision.run(
                options["earlier"], options["decisions"], options["warmup"], self.stdout.write
            )
        except (bench_decision.BenchError, bench_pipeline.BenchError) as error:
            raise CommandError(str(error)) from None
        finally:
            bench_pipeline.remove_data_dir(data_dir)

    def _use_own_database(self, options, data_dir) -> str:
        if options["embedded"]:
            bench_pipeline.use_database(bench_pipeline.sqlite_config(data_dir))
            return "SQLite (the embedded default), a new database"
        database_url = os.environ.get("DATABASE_URL")
        if not database_url or not database_url.startswith("postgres"):
            raise CommandError("Give DATABASE_URL (PostgreSQL), or pass --embedded")
        url = bench_pipeline.bench_database_url(database_url, options["database"])
        bench_decision.fresh_postgresql_database(url)
        bench_pipeline.use_database(dj_database_url.parse(url))
        return f"PostgreSQL, database {options['database']} made anew"
