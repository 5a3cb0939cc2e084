import json
import os
from pathlib import Path

import dj_database_url
from django.core.management import call_command
from django.core.management.base import BaseCommand, CommandError

from robot.tooling import bench_pipeline


class Command(BaseCommand):
    help = (
        "Benchmark the whole pipeline: N simulated robots stream real JPEG frames to a stack "
        "started for the run; latency per stage and from a frame leaving the robot to its "
        "command at the robot and its alert at a signed-in dashboard, throughput, frames shed "
        "and why, CPU and memory of each process."
    )

    def add_arguments(self, parser):
        parser.add_argument("--robots", type=int, default=1)
        parser.add_argument("--fps", type=float, default=5.0)
        parser.add_argument("--seconds", type=float, default=30.0, help="Streaming time.")
        parser.add_argument(
            "--embedded",
            action="store_true",
            help="The embedded default: SQLite and tasks inside the one ASGI process.",
        )
        parser.add_argument("--json", dest="json_file", help="Write the report here too.")
        parser.add_argument(
            "--find-capacity",
            action="store_true",
            help="Add robots at --fps until p95 frame -> command passes 500 ms; print the most.",
        )
        parser.add_argument("--max-robots", type=int, default=32)
        parser.add_argument(
            "--max-shed",
            type=float,
            default=0.05,
            help="With --find-capacity: the share of frames that may be shed (default 0.05).",
        )
        parser.add_argument("--warmup", type=float, default=5.0, help="Unmeasured seconds first.")
        parser.add_argument("--perception-concurrency", type=int, default=2)
        parser.add_argument("--redis-db", type=int, default=bench_pipeline.BENCH_REDIS_DB)
        parser.add_argument("--database", default=bench_pipeline.BENCH_DATABASE)

    def handle(self, *args, **options):
        if options["robots"] < 1 or not 0 < options["fps"] <= 30 or options["seconds"] <= 0:
            raise CommandError("--robots must be 1 or more, --fps in (0, 30], --seconds above 0")
        data_dir = bench_pipeline.temporary_data_dir()
        try:
            database_url, redis_url = self._where(options, data_dir)
            call_command("migrate", verbosity=0)
            stack = bench_pipeline.start_stack(
                data_dir, database_url, redis_url, options["perception_concurrency"]
            )
            try:
                report = self._measure(stack, options)
            finally:
                stack.stop()
        except bench_pipeline.BenchError as error:
            raise CommandError(str(error)) from None
        finally:
            bench_pipeline.remove_data_dir(data_dir)
        if options["json_file"]:
            Path(options["json_file"]).write_text(json.dumps(report, indent=2, default=str))
            self.stdout.write(f"JSON written to {options['json_file']}")

    def _where(self, options, data_dir: Path):
        """The benchmark's own database and Redis database; this process uses them too."""
        mode = "embedded: SQLite, tasks in the ASGI process"
        if options["embedded"]:
            bench_pipeline.use_database(bench_pipeline.sqlite_config(data_dir))
            self.mode = mode
            return None, None
        database_url, redis_url = os.environ.get("DATABASE_URL"), os.environ.get("REDIS_URL")
        if not database_url or not redis_url:
            raise CommandError(
                "Give DATABASE_URL (PostgreSQL) and REDIS_URL for the stack, or pass --embedded"
            )
        database_url = bench_pipeline.bench_database_url(database_url, options["database"])
        redis_url = bench_pipeline.bench_redis_url(redis_url, options["redis_db"])
        bench_pipeline.create_postgresql_database(database_url)
        bench_pipeline.use_database(dj_database_url.parse(database_url))
        bench_pipeline.flush_redis(redis_url)
        self.mode = (
            f"Redis {redis_url}, PostgreSQL database {options['database']}, Celery workers "
            f"(perception -c {options['perception_concurrency']}, cognition,default -c 1)"
        )
        return database_url, redis_url

    def _measure(self, stack, options) -> dict:
        fps, seconds = options["fps"], options["seconds"]
        most = options["max_robots"] if options["find_capacity"] else options["robots"]
        ward_id, fleet, cookie = bench_pipeline.prepare_ward(most)
        if options["warmup"] > 0:
            self.stdout.write(f"Warming up for {options['warmup']:g} s ...")
            bench_pipeline.run_once(stack, ward_id, fleet[:1], cookie, fps, options["warmup"])
        if not options["find_capacity"]:
            report = self._one(stack, ward_id, fleet, cookie, fps, seconds)
            self.stdout.write(bench_pipeline.table(report))
            return report
        return self._capacity(stack, ward_id, fleet, cookie, fps, seconds, options["max_shed"])

    def _one(self, stack, ward_id, fleet, cookie, fps, seconds) -> dict:
        raw = bench_pipeline.run_once(stack, ward_id, fleet, cookie, fps, seconds)
        report = bench_pipeline.analyse(raw, fleet)
        report["mode"] = self.mode
        report["machine"] = bench_pipeline.machine()
        report["targets"] = bench_pipeline.verdicts(report)
        return report

    def _capacity(self, stack, ward_id, fleet, cookie, fps, seconds, max_shed) -> dict:
        """Double the robots until a run fails, then halve the gap: the most that passed."""
        steps, passed, failed = [], 0, None
        count = 1
        while count and count <= len(fleet):
            report = self._one(stack, ward_id, fleet[:count], cookie, fps, seconds)
            ok, why = bench_pipeline.sustains(report, max_shed)
            steps.append({"robots": count, "sustained": ok, "why": why, "report": report})
            self.stdout.write(
                f"{count:>3} robot(s): {'sustained' if ok else 'not sustained'} ({why}; "
                f"load {report['machine']['load_average']})"
            )
            if ok:
                passed = count
            else:
                failed = count
            if failed is None:
                count *= 2
            else:
                count = (passed + failed) // 2 if failed - passed > 1 else 0
        if failed is None and passed < len(fleet):
            passed_note = f" (stopped at --max-robots {len(fleet)})"
        else:
            passed_note = ""
        self.stdout.write(
            f"Most robots sustained at {fps:g} fps (p95 frame -> command within "
            f"{bench_pipeline.CAPACITY_P95_MS:g} ms, at most {max_shed:.0%} shed): "
            f"{passed}{passed_note}"
        )
        best = next((s["report"] for s in steps if s["robots"] == passed), None)
        if best is not None:
            self.stdout.write(bench_pipeline.table(best))
        return {"capacity": passed, "fps": fps, "max_shed": max_shed, "steps": steps}
