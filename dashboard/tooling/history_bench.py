"""What a month of history costs (``manage.py bench_history``): bytes per robot-day by tier,
the time and memory of the pages and exports a nurse opens over it, and a replay of a day.

Everything runs in this process, on the database the settings name: pages through Django's
test client as a signed-in nurse of the seeded ward, exports read chunk by chunk as a browser
would (the first byte, then the whole), a replay through ``dashboard.workbench.replay.run``.
Times are the median of a few runs; memory is tracemalloc's peak over a run of its own (above
what the process held before it), so tracing does not slow the timed runs.
"""

import datetime
import queue
import statistics
import threading
import time
import tracemalloc
from collections.abc import Callable
from dataclasses import dataclass, field

from django.conf import settings
from django.contrib.auth import get_user_model
from django.db import close_old_connections, connection
from django.db.models import Q, Sum
from django.test import Client, override_settings
from django.urls import reverse
from django.utils import timezone

from dashboard.models import Alert, AlertEvent, ReplayRun, Survey
from dashboard.tooling import history_seed
from dashboard.workbench import replay
from robot import pipeline
from robot.models import (
    Decision,
    Episode,
    MinuteRollup,
    Observation,
    Patient,
    RuleBaseVersion,
    Visit,
    VisitState,
    Ward,
)

MB = 1024 * 1024
TARGET_MS = 300.0
TARGET_EXPORT_MB = 200.0
TARGET_LONG_TERM_BYTES = 2 * MB
TARGET_RAW_BYTES = 2 * 1024
TARGET_REPLAY_S = 60.0

RAW_TABLES = {"observation": Observation, "decision": Decision}
LONG_TERM_TABLES = {
    "episode": Episode,
    "minute_rollup": MinuteRollup,
    "alert": Alert,
    "alert_event": AlertEvent,
    "survey": Survey,
    "visit": Visit,
}


class BenchError(Exception):
    """Nothing to measure: no seeded history in this database."""


def verdict(ok: bool) -> str:
    return "PASS" if ok else "FAIL"


# ---------------------------------------------------------------------------------- storage


def table_bytes() -> dict[str, int]:
    """Bytes on disk of each table, its indexes (and, on PostgreSQL, TOAST) with it."""
    tables = {name: model._meta.db_table for name, model in (RAW_TABLES | LONG_TERM_TABLES).items()}
    sizes = {}
    with connection.cursor() as cursor:
        if connection.vendor == "postgresql":
            for name, table in tables.items():
                cursor.execute("SELECT pg_total_relation_size(%s)", [table])
                sizes[name] = cursor.fetchone()[0]
        elif connection.vendor == "sqlite":
            cursor.execute(
                "SELECT m.tbl_name, SUM(s.pgsize) FROM dbstat s JOIN sqlite_master m "
                "ON m.name = s.name GROUP BY m.tbl_name"
            )
            by_table = dict(cursor.fetchall())
            sizes = {name: by_table.get(table, 0) for name, table in tables.items()}
        else:
            raise BenchError(f"no size of tables on {connection.vendor}")
    return sizes


@dataclass
class Storage:
    database: str
    robot_days: int
    frames: int
    decisions: int
    kept_decisions: int
    bytes: dict[str, int]
    rows: dict[str, int]

    @property
    def raw_bytes_per_row(self) -> float:
        """An observation and its decision: the tables' bytes over their rows."""
        return (self.bytes["observation"] + self.bytes["decision"]) / max(1, self.decisions)

    def long_term_per_robot_day(self) -> dict[str, float]:
        """What is kept for good, per robot-day: the behaviour changes (at a raw row's size
        each), the episodes, rollups, alerts and their events, surveys, visits."""
        days = max(1, self.robot_days)
        kept = {"behaviour_changes": self.kept_decisions * self.raw_bytes_per_row / days}
        for name in LONG_TERM_TABLES:
            kept[name] = self.bytes[name] / days
        return kept


def storage() -> Storage:
    kept = Q(call_raised=True) | ~Q(changes={})
    visits = Visit.objects.values_list("robot_id", "started_at")
    robot_days = len({(robot, started.date()) for robot, started in visits})
    rows = {name: model.objects.count() for name, model in (RAW_TABLES | LONG_TERM_TABLES).items()}
    return Storage(
        database=connection.vendor,
        robot_days=robot_days,
        frames=Episode.objects.aggregate(frames=Sum("frames"))["frames"] or 0,
        decisions=rows["decision"],
        kept_decisions=Decision.objects.filter(kept).count(),
        bytes=table_bytes(),
        rows=rows,
    )


# ------------------------------------------------------------------------------------ pages


@dataclass
class Measured:
    name: str
    ms: float
    peak_mb: float
    status: int
    detail: str = ""
    first_byte_ms: float | None = None
    bytes: int = 0
    seconds: float | None = None

    @property
    def ok(self) -> bool:
        fast = (self.first_byte_ms if self.first_byte_ms is not None else self.ms) < TARGET_MS
        return self.status == 200 and fast and self.peak_mb < TARGET_EXPORT_MB


@dataclass
class Read:
    first_ms: float
    whole_ms: float
    bytes: int
    lines: int
    status: int
    complete: bool = True


def _first_row(unit: str, lines: int, chunks: int) -> bool:
    """Whether an export has sent its first row: a CSV's line after its header, an NDJSON's
    first line, a Bundle's first entry (the chunk after its envelope)."""
    if unit == "CSV":
        return lines >= 2
    if unit == "NDJSON":
        return lines >= 1
    return chunks >= 2


def _get(client: Client, url: str, first_row: str | None = None, limit_s: float | None = None):
    """One GET read as a browser reads it: the time to its first row (``first_row``: the
    export's kind; else its first chunk) and to its last, its bytes and lines; reading stops
    at the first row, or after ``limit_s``, if asked."""
    started = time.perf_counter()
    response = client.get(url)
    first = None
    size = lines = 0
    complete = True
    chunks = response.streaming_content if response.streaming else [response.content]
    for count, chunk in enumerate(chunks, start=1):
        size += len(chunk)
        lines += chunk.count(b"\n")
        if first is None and (first_row is None or _first_row(first_row, lines, count)):
            first = time.perf_counter() - started
            if first_row is not None:
                complete = False
                break
        if limit_s is not None and time.perf_counter() - started > limit_s:
            complete = False
            break
    response.close()
    whole = time.perf_counter() - started
    return Read((first or whole) * 1000, whole * 1000, size, lines, response.status_code, complete)


def _peak_mb(call: Callable[[], object]) -> float:
    tracemalloc.start()
    try:
        call()
        return tracemalloc.get_traced_memory()[1] / MB
    finally:
        tracemalloc.stop()


def measure_page(client: Client, name: str, url: str, runs: int) -> Measured:
    _get(client, url)  # warm: templates compiled, the rule base read
    reads = [_get(client, url) for _ in range(runs)]
    peak = _peak_mb(lambda: _get(client, url))
    ms = statistics.median(read.whole_ms for read in reads)
    return Measured(name, ms, peak, reads[-1].status, detail=f"{reads[-1].bytes / 1024:,.0f} KiB")


# The traced run of a long export stops here: its memory has long reached its steady state.
TRACED_EXPORT_S = 20.0


def measure_export(client: Client, name: str, url: str, runs: int, unit: str) -> Measured:
    """The first row (median of ``runs``), one whole run timed, then one traced for memory."""
    firsts = [_get(client, url, first_row=unit).first_ms for _ in range(runs)]
    whole = _get(client, url)
    traced: list[Read] = []
    peak = _peak_mb(lambda: traced.append(_get(client, url, limit_s=TRACED_EXPORT_S)))
    seconds = whole.whole_ms / 1000
    rows = max(0, whole.lines - 1) if unit == "CSV" else whole.lines
    rate = f"{whole.bytes / MB / seconds:,.1f} MB/s" if seconds else ""
    if unit != "JSON" and seconds:
        rate += f", {rows / seconds:,.0f} rows/s"
    note = "" if traced[0].complete else f"; memory over its first {TRACED_EXPORT_S:g} s"
    return Measured(
        name,
        whole.whole_ms,
        peak,
        whole.status,
        detail=f"{whole.bytes / MB:,.1f} MB {unit}"
        + (f", {rows:,} rows" if unit != "JSON" else "")
        + f", {rate}{note}",
        first_byte_ms=statistics.median(firsts),
        bytes=whole.bytes,
        seconds=seconds,
    )


def pages(patient: Patient, nurse, runs: int = 3, export_days: int = 30) -> list[Measured]:
    # Static files are found where they lie: no collectstatic is needed to measure.
    storages = {
        **settings.STORAGES,
        "staticfiles": {"BACKEND": "django.contrib.staticfiles.storage.StaticFilesStorage"},
    }
    with override_settings(STORAGES=storages):
        return _pages(patient, nurse, runs, export_days)


def _pages(patient: Patient, nurse, runs: int, export_days: int) -> list[Measured]:
    client = Client(HTTP_HOST="localhost")
    client.force_login(nurse)
    newest = Episode.objects.filter(patient=patient).order_by("-started_at").first()
    measured = [
        measure_page(client, "ward page", reverse("dashboard-ward", args=[patient.ward_id]), runs),
        measure_page(client, "patient page", reverse("dashboard-patient", args=[patient.pk]), runs),
    ]
    timeline = reverse("dashboard-timeline", args=[patient.pk])
    for label, hours in (("1 h", 1), ("24 h", 24), ("7 d", 24 * 7), ("30 d", 24 * 30)):
        measured.append(
            measure_page(client, f"timeline {label}", f"{timeline}?hours={hours}", runs)
        )
    report = reverse("dashboard-patient-report", args=[patient.pk])
    measured.append(measure_page(client, "week report", report, runs))
    if newest is not None:
        episode = reverse("dashboard-episode", args=[patient.pk, newest.pk])
        measured.append(measure_page(client, "episode (newest)", episode, runs))
    today = timezone.localdate()
    period = f"from={today - datetime.timedelta(days=export_days - 1)}&to={today}"
    mine = f"{period}&patient={patient.pk}"
    exports = [
        ("decisions CSV", "dashboard-decisions-csv", [], mine, "CSV"),
        ("episodes CSV", "dashboard-episodes-csv", [], mine, "CSV"),
        ("minutes CSV", "dashboard-minutes-csv", [], mine, "CSV"),
        ("alerts CSV", "dashboard-alerts-csv", [], mine, "CSV"),
        ("FHIR Bundle", "dashboard-patient-fhir", [patient.pk], period, "JSON"),
        ("FHIR Bulk manifest", "dashboard-fhir-bulk", [], mine, "JSON"),
        ("FHIR Bulk Observation", "dashboard-fhir-bulk-file", ["Observation"], mine, "NDJSON"),
    ]
    for label, name, args, query, unit in exports:
        url = f"{reverse(name, args=args)}?{query}"
        measured.append(measure_export(client, f"{label} ({export_days} d)", url, runs, unit))
    return measured


# ----------------------------------------------------------------------------------- replay


@dataclass
class ReplayResult:
    seconds: float
    observations: int
    changed: int
    status: str
    live: dict = field(default_factory=dict)


def newest_day(patient: Patient) -> tuple[datetime.datetime, datetime.datetime]:
    """The patient's newest robot-day: from its first visit's start to its last visit's end."""
    last = Visit.objects.filter(patient=patient).order_by("-started_at").first()
    if last is None:
        raise BenchError(f"{patient} has no visits")
    day = last.started_at.date()
    visits = Visit.objects.filter(patient=patient, started_at__date=day)
    start = visits.order_by("started_at").values_list("started_at", flat=True).first()
    return start, last.ended_at or timezone.now()


def run_replay(patient: Patient, nurse, with_live_robot: bool = False) -> ReplayResult:
    start, end = newest_day(patient)
    fcl = RuleBaseVersion.objects.get(is_active=True).fcl
    job = ReplayRun.objects.create(fcl=fcl, patient=patient, start=start, end=end, created_by=nurse)
    live = LiveRobot(patient) if with_live_robot else None
    if live:
        live.start()
    started = time.perf_counter()
    try:
        status = replay.run(job.pk)
    finally:
        seconds = time.perf_counter() - started
        if live:
            live.stop()
    job.refresh_from_db()
    result = job.result or {}
    return ReplayResult(
        seconds,
        result.get("observations", 0),
        result.get("changed", 0),
        status or "gone",
        live.report() if live else {},
    )


class LiveRobot:
    """A robot beside the patient streaming at ``fps`` while the replay runs: a thread stores
    its observations as the link does, another decides them through the pipeline as a
    cognition worker does (frames that wait behind a newer one are shed, as live)."""

    def __init__(self, patient: Patient, fps: float = 5.0):
        self.patient, self.fps = patient, fps
        self.robot = patient.assigned_robot
        self.visit = Visit.objects.create(robot=self.robot, patient=patient)
        self.waiting: queue.Queue[int | None] = queue.Queue()
        self.stopping = threading.Event()
        self.threads = [
            threading.Thread(target=self._stream, daemon=True),
            threading.Thread(target=self._decide, daemon=True),
        ]

    def start(self) -> None:
        for thread in self.threads:
            thread.start()

    def stop(self) -> None:
        self.stopping.set()
        self.threads[0].join()
        self.waiting.put(None)
        self.threads[1].join(timeout=60)

    def _stream(self) -> None:
        try:
            every = 1.0 / self.fps
            began = time.monotonic()
            for seq in range(1, 10**9):
                if self.stopping.is_set():
                    return
                now = timezone.now()
                observation = Observation.objects.create(
                    robot=self.robot,
                    visit=self.visit,
                    seq=seq,
                    ts=now,
                    robot_ts=now,
                    sound_db=60.0,
                    head_pitch=0.0,
                    emotions={
                        "face": {
                            "probabilities": history_seed.FACES["calm"],
                            "confidence": 0.9,
                            "source": "client",
                        }
                    },
                )
                self.waiting.put(observation.pk)
                pause = began + seq * every - time.monotonic()
                if pause > 0:
                    time.sleep(pause)
        finally:
            close_old_connections()

    def _decide(self) -> None:
        try:
            while True:
                observation_id = self.waiting.get()
                if observation_id is None:
                    return
                _, still_waiting = pipeline.run(observation_id)
                if still_waiting:
                    self.waiting.put(observation_id)
        finally:
            close_old_connections()

    def report(self) -> dict:
        frames = Observation.objects.filter(visit=self.visit)
        latencies = sorted(
            (decided - received).total_seconds() * 1000
            for received, decided in Decision.objects.filter(visit=self.visit).values_list(
                "observation__received_at", "decided_at"
            )
        )

        def pct(p: float) -> float | None:
            if not latencies:
                return None
            return latencies[min(len(latencies) - 1, round(p * (len(latencies) - 1)))]

        VisitState.objects.filter(visit=self.visit).update(served_at=timezone.now())
        Visit.objects.filter(pk=self.visit.pk).update(ended_at=timezone.now())
        return {
            "frames": frames.count(),
            "decided": len(latencies),
            "shed": frames.filter(status=Observation.Status.SHED).count(),
            "waiting": frames.filter(status=Observation.Status.PENDING).count(),
            "p50_ms": pct(0.5),
            "p95_ms": pct(0.95),
        }


# ------------------------------------------------------------------------------------ table


def seeded_patient() -> tuple[Patient, object]:
    ward = Ward.objects.filter(name__startswith=history_seed.WARD_PREFIX).order_by("pk").first()
    if ward is None:
        raise BenchError("No seeded history here: run without --skip-seed (or seed_history).")
    patient = Patient.objects.filter(ward=ward, assigned_robot__isnull=False).order_by("pk").first()
    nurse = get_user_model().objects.get(username=history_seed.NURSE_NAME)
    return patient, nurse


def storage_lines(found: Storage) -> list[str]:
    raw = found.raw_bytes_per_row
    long_term = found.long_term_per_robot_day()
    total = sum(long_term.values())
    lines = [
        f"Storage on {found.database}: {found.robot_days} robot-days, "
        f"{found.decisions:,} decisions kept now ({found.kept_decisions:,} of them behaviour "
        "changes, kept for good)",
        f"  {'table':<22}{'rows':>12}{'MB':>10}",
    ]
    for name in (*RAW_TABLES, *LONG_TERM_TABLES):
        lines.append(f"  {name:<22}{found.rows[name]:>12,}{found.bytes[name] / MB:>10.1f}")
    lines += [
        f"  raw tier: {raw:,.0f} B per observation+decision (target <= "
        f"{TARGET_RAW_BYTES:,} B) {verdict(raw <= TARGET_RAW_BYTES)}",
        f"  raw tier per robot-day at 12 h and 5 fps: {raw * 216_000 / MB:,.0f} MB",
        "  long-term per robot-day:",
    ]
    for name, size in long_term.items():
        lines.append(f"    {name:<20}{size / 1024:>10,.1f} KiB")
    lines.append(
        f"    {'total':<20}{total / 1024:>10,.1f} KiB (target <= "
        f"{TARGET_LONG_TERM_BYTES / MB:g} MB) {verdict(total <= TARGET_LONG_TERM_BYTES)}"
    )
    return lines


def page_lines(measured: list[Measured]) -> list[str]:
    lines = [
        f"  {'page / export':<34}{'first row':>11}{'whole':>10}{'peak MB':>9}  {'':4}  detail",
    ]
    for m in measured:
        first = f"{m.first_byte_ms:,.0f} ms" if m.first_byte_ms is not None else ""
        lines.append(
            f"  {m.name:<34}{first:>11}{m.ms:>8,.0f} ms{m.peak_mb:>9.1f}  {verdict(m.ok):4}  "
            f"{m.detail}" + ("" if m.status == 200 else f" (HTTP {m.status})")
        )
    return lines


def replay_lines(result: ReplayResult) -> list[str]:
    ok = result.seconds < TARGET_REPLAY_S and result.status == ReplayRun.Status.DONE
    lines = [
        f"  replay of one robot-day: {result.seconds:,.1f} s for {result.observations:,} "
        f"observations ({result.observations / max(result.seconds, 1e-9):,.0f}/s), "
        f"{result.changed} decisions changed, {result.status} (target < "
        f"{TARGET_REPLAY_S:g} s) {verdict(ok)}"
    ]
    live = result.live
    if live:
        p50 = "-" if live["p50_ms"] is None else f"{live['p50_ms']:,.0f} ms"
        p95 = "-" if live["p95_ms"] is None else f"{live['p95_ms']:,.0f} ms"
        lines.append(
            f"  live robot meanwhile: {live['frames']} frames, {live['decided']} decided, "
            f"{live['shed']} shed, {live['waiting']} still waiting; received -> decided "
            f"p50 {p50}, p95 {p95}"
        )
    else:
        lines.append("  (no live robot streamed during the replay: pass --with-live-robot)")
    return lines
