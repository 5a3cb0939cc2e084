"""What one decision costs as a visit's and its patient's history grows.

A ward runs for months, so the cost of deciding a frame must not grow with the frames decided
before it. The benchmark decides frames through the live pipeline (``robot.pipeline.run``: the
round's turn, perception, the decision step, the stored rows, the ward told) at the start of a
visit, then writes ``earlier`` more decided frames into that same visit and patient (in bulk,
copies of a real decision, as the raw tier holds them) and decides frames again: once in the long
visit, and, interleaved frame by frame so the machine's load weighs on both alike, at the start of
a fresh visit of another patient in the same, now large, database. It prints the per-decision
times and the queries each decision asked.
"""

import datetime
import statistics
import time
from dataclasses import dataclass

from django.db import connection, transaction
from django.db.models import Count
from django.test.utils import CaptureQueriesContext
from django.utils import timezone

from robot import pipeline
from robot.knowledge.rule_bases import ensure_baseline
from robot.models import Decision, Observation, Patient, Robot, Visit, VisitState, Ward
from robot.tooling import bench_pipeline

BENCH_WARD = "Decision benchmark ward"
FPS = 5.0
BATCH = 2_000
# Most a decision's time may grow with history (the target).
MOST_GROWTH = 0.10
TRANSACTION_CONTROL = ("BEGIN", "COMMIT", "SAVEPOINT", "RELEASE SAVEPOINT", "ROLLBACK")


def reads_and_writes(statements: list[str]) -> list[str]:
    """The statements that read or write, without the transaction's own (BEGIN, savepoints,
    COMMIT), which come beside them on every backend's turn in their own number."""
    return [sql for sql in statements if not sql.upper().startswith(TRANSACTION_CONTROL)]


# A calm patient, with the face estimate the robot's client read (no frame to read).
EMOTIONS = {
    "face": {
        "probabilities": {"neutral": 0.8, "happiness": 0.1, "sadness": 0.1},
        "confidence": 0.9,
    }
}


class BenchError(Exception):
    pass


@dataclass
class Phase:
    name: str
    times_ms: list[float]
    queries: list[int]

    def summary(self) -> dict:
        ordered = sorted(self.times_ms)
        return {
            "phase": self.name,
            "decisions": len(ordered),
            "median_ms": round(statistics.median(ordered), 2),
            "p95_ms": round(ordered[int(0.95 * (len(ordered) - 1))], 2),
            "queries": max(self.queries),
        }


class Bench:
    """One patient's visit that grows, and fresh visits to compare it with."""

    def __init__(self):
        ensure_baseline()
        if Ward.objects.filter(name=BENCH_WARD).exists():
            raise BenchError(
                f"The database already holds {BENCH_WARD!r}: run the benchmark on a database "
                "of its own (--database) or remove that ward first."
            )
        self.ward = Ward.objects.create(name=BENCH_WARD)
        self.start = timezone.now() - datetime.timedelta(days=1)
        self.patients = 0
        self.long = self.new_visit()

    def new_visit(self) -> "GrowingVisit":
        self.patients += 1
        number = self.patients
        robot = Robot.objects.create(
            name=f"Decision bench {number}", serial=f"DBENCH-{number:03d}", ward=self.ward
        )
        patient = Patient.objects.create(
            hospital_id=f"DBENCH-{number}",
            full_name=f"Benchmark patient {number}",
            date_of_birth="1950-01-01",
            ward=self.ward,
            room=str(number),
            assigned_robot=robot,
        )
        visit = Visit.objects.create(robot=robot, patient=patient)
        return GrowingVisit(visit, self.start)


class GrowingVisit:
    def __init__(self, visit: Visit, start: datetime.datetime):
        self.visit = visit
        self.start = start
        self.frames = 0

    def next_ts(self) -> datetime.datetime:
        ts = self.start + datetime.timedelta(seconds=self.frames / FPS)
        self.frames += 1
        return ts

    def decide_one(self) -> tuple[float, int]:
        """Store the robot's next frame and decide it: its time in ms and the queries asked."""
        observation = Observation.objects.create(
            robot=self.visit.robot,
            visit=self.visit,
            seq=self.frames,
            ts=self.next_ts(),
            sound_db=55.0 + (self.frames % 7),
            head_pitch=float(self.frames % 5),
            emotions=EMOTIONS,
        )
        with CaptureQueriesContext(connection) as asked:
            started = time.perf_counter()
            decision, waiting = pipeline.run(observation.pk)
            elapsed = (time.perf_counter() - started) * 1000
        if decision is None or waiting:
            raise BenchError(f"frame {observation.pk} was not decided")
        queries = [q["sql"] for q in asked.captured_queries]
        connection.queries_log.clear()  # kept by Django across captures, and bounded
        return elapsed, len(reads_and_writes(queries))

    def add_earlier(self, count: int, progress=None) -> float:
        """Write ``count`` more decided frames into the visit, copies of its last decision at
        the robot's later times; the rows written a second."""
        template = Decision.objects.filter(visit=self.visit).order_by("-ts").first()
        if template is None:
            raise BenchError("decide some frames first: the copies are of a real decision")
        observation = template.observation
        started = time.perf_counter()
        written = 0
        while written < count:
            size = min(BATCH, count - written)
            stamps = [self.next_ts() for _ in range(size)]
            with transaction.atomic():
                observations = Observation.objects.bulk_create(
                    Observation(
                        robot_id=observation.robot_id,
                        visit_id=observation.visit_id,
                        seq=self.frames - size + n,
                        ts=ts,
                        sound_db=observation.sound_db,
                        head_pitch=observation.head_pitch,
                        emotions=observation.emotions,
                        environment=observation.environment,
                        status=Observation.Status.DECIDED,
                    )
                    for n, ts in enumerate(stamps)
                )
                Decision.objects.bulk_create(
                    _copy(template, made.pk, made.ts) for made in observations
                )
            written += size
            if progress:
                progress(written)
        # The visit's memory moves on to the last of them, as the live pipeline's would.
        VisitState.objects.filter(visit=self.visit).update(last_ts=stamps[-1])
        return count / (time.perf_counter() - started)


COPIED = (
    "inputs",
    "perception",
    "memberships",
    "rule_strengths",
    "reasons",
    "proposals",
    "weights",
    "appraisal",
    "affect",
    "actions",
    "expression",
    "rule_base_id",
    "weight_profile_id",
    "weight_revision",
    "timings_ms",
)


def _copy(template: Decision, observation_id: int, ts: datetime.datetime) -> Decision:
    return Decision(
        observation_id=observation_id,
        visit_id=template.visit_id,
        patient_id=template.patient_id,
        robot_id=template.robot_id,
        ts=ts,
        changes={},
        **{field: getattr(template, field) for field in COPIED},
    )


def fresh_postgresql_database(url: str) -> None:
    """Drop and create the benchmark's own database, so every run starts from nothing."""
    from urllib.parse import urlsplit, urlunsplit

    import dj_database_url
    import psycopg

    name = dj_database_url.parse(url)["NAME"]
    server = urlunsplit(urlsplit(url)._replace(path="/postgres"))
    connection.close()
    with psycopg.connect(server, autocommit=True) as admin:
        admin.execute(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)')
    bench_pipeline.create_postgresql_database(url)


def run(earlier: int, sample: int, warmup: int, say=print) -> dict:
    """The benchmark: phases' summaries, the history's size and the verdict."""
    bench = Bench()
    for _ in range(warmup):
        bench.long.decide_one()
    start = Phase("start of a visit (empty history)", [], [])
    for _ in range(sample):
        elapsed, queries = bench.long.decide_one()
        start.times_ms.append(elapsed)
        start.queries.append(queries)
    say(_line(start.summary()))

    say(f"Writing {earlier:,} earlier decisions into the same visit and patient ...")
    rate = bench.long.add_earlier(earlier)
    say(f"  {rate:,.0f} observation+decision rows a second")

    fresh_visit = bench.new_visit()
    for _ in range(warmup):
        fresh_visit.decide_one()
        bench.long.decide_one()
    fresh = Phase("start of a visit (beside the history)", [], [])
    late = Phase(f"after {earlier:,} earlier decisions", [], [])
    # Interleaved, frame by frame: whatever else the machine does weighs on both alike.
    for _ in range(sample):
        for phase, visit in ((fresh, fresh_visit), (late, bench.long)):
            elapsed, queries = visit.decide_one()
            phase.times_ms.append(elapsed)
            phase.queries.append(queries)
    summaries = [start.summary(), fresh.summary(), late.summary()]
    for summary in summaries[1:]:
        say(_line(summary))

    history = (
        Decision.objects.filter(visit=bench.long.visit)
        .aggregate(decisions=Count("pk"))
        .get("decisions")
    )
    growth = summaries[2]["median_ms"] / summaries[1]["median_ms"] - 1
    verdict = {
        "decisions_in_the_visit": history,
        "growth": round(growth, 3),
        "queries_bounded": summaries[2]["queries"] <= summaries[1]["queries"],
        "passed": growth <= MOST_GROWTH and summaries[2]["queries"] <= summaries[1]["queries"],
    }
    say(
        f"Median after {history:,} decisions in the visit against a visit's start: "
        f"{growth:+.1%} (target at most +{MOST_GROWTH:.0%}); queries "
        f"{summaries[1]['queries']} and {summaries[2]['queries']}: "
        f"{'PASS' if verdict['passed'] else 'FAIL'}"
    )
    return {"phases": summaries, **verdict}


def _line(summary: dict) -> str:
    return (
        f"{summary['phase']:<42} {summary['decisions']:>5} decisions  median "
        f"{summary['median_ms']:>7.2f} ms  p95 {summary['p95_ms']:>7.2f} ms  "
        f"{summary['queries']} queries each"
    )
