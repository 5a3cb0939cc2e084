from django.core.management.base import BaseCommand, CommandError

from dashboard.tooling import history_seed


def add_seed_arguments(parser, days: int = 30) -> None:
    parser.add_argument("--robots", type=int, default=1)
    parser.add_argument("--days", type=int, default=days)
    parser.add_argument("--patients-per-ward", type=int, default=3)
    parser.add_argument("--fps", type=float, default=5.0)
    parser.add_argument("--hours-per-day", type=float, default=12.0)
    parser.add_argument(
        "--visit-minutes", type=int, default=60, help="Each visit's length (whole minutes)."
    )


def seed_options(options) -> history_seed.SeedOptions:
    seed = history_seed.SeedOptions(
        robots=options["robots"],
        days=options["days"],
        patients_per_ward=options["patients_per_ward"],
        fps=options["fps"],
        hours_per_day=options["hours_per_day"],
        visit_minutes=options["visit_minutes"],
    )
    minutes = seed.hours_per_day * 60
    if seed.robots < 1 or seed.days < 1 or seed.patients_per_ward < 1:
        raise CommandError("--robots, --days and --patients-per-ward must be 1 or more")
    if not 0 < seed.fps <= 30:
        raise CommandError("--fps must be in (0, 30]")
    if not 0 < minutes <= 24 * 60 or minutes != round(minutes) or seed.visit_minutes < 1:
        raise CommandError(
            "--hours-per-day must be whole minutes up to 24 h, --visit-minutes 1 or more"
        )
    return seed


class Command(BaseCommand):
    help = (
        "Write a ward's history in bulk, as the live pipeline and the history's purge leave "
        "it: per-frame records within the retention window, before it the behaviour changes, "
        "episodes, minute rollups, alerts and surveys. Refuses to seed into a database that "
        "already holds a seeded history."
    )

    def add_arguments(self, parser):
        add_seed_arguments(parser)

    def handle(self, *args, **options):
        try:
            report = history_seed.seed(seed_options(options))
        except history_seed.SeedError as error:
            raise CommandError(str(error)) from None
        for line in history_seed.summary(report):
            self.stdout.write(line)
