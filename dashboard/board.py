"""The ward board: a tile per patient, the one who needs a nurse first.

Whatever the length of the history, the board reads a bounded number of rows: each
patient's latest decision and latest call through their indexes, the ward's open alerts, and
the last ten minutes of decisions grouped in the database into five-second points (at most
121 a patient), so a ward with months of decisions opens as fast as a new one.
"""

import datetime
from dataclasses import dataclass, field

from django.db.models import Avg, Exists, FloatField, Max, OuterRef, Subquery
from django.db.models.fields.json import KT
from django.db.models.functions import Cast, ExtractSecond, Floor, Trunc
from django.utils import timezone

from dashboard import alerts
from dashboard.models import Alert
from robot.events import mood_of
from robot.models import Decision, RobotSession

SPARK_WINDOW = datetime.timedelta(minutes=10)
SPARK_STEP_S = 5
# A reading older than this is not the patient's state now: the tile says so.
STALE_AFTER = SPARK_WINDOW
NOT_WATCHED = "no recent reading"

# Who comes first: a call nobody answered, then a patient in distress or whose call is being
# seen to, then everyone else.
RANK_UNANSWERED, RANK_DISTRESSED, RANK_OTHERS = 0, 1, 2


@dataclass
class Tile:
    patient: object
    mood: str
    valence: float | None
    decided_at: datetime.datetime | None
    call: float | None
    alert: Alert | None
    last_call_at: datetime.datetime | None
    robot: object | None
    robot_online: bool
    since: datetime.datetime
    spark: list[tuple[float, float]] = field(default_factory=list)

    @property
    def rank(self) -> int:
        if self.alert is not None and self.alert.state == Alert.State.ACTIVE:
            return RANK_UNANSWERED
        if self.alert is not None or self.mood == "distressed":
            return RANK_DISTRESSED
        return RANK_OTHERS

    @property
    def order(self) -> tuple:
        """Longest-waiting call first; then the most distressed; then by room."""
        if self.rank == RANK_UNANSWERED:
            first = self.alert.raised_at.timestamp()
        elif self.rank == RANK_DISTRESSED and self.valence is not None:
            first = self.valence
        else:
            first = 0.0
        return (self.rank, first, self.patient.room, self.patient.full_name)

    @property
    def mood_slug(self) -> str:
        return self.mood.replace(" ", "-")

    @property
    def spark_points(self) -> list[list[float]]:
        """[[epoch milliseconds, valence], ...] for the page's script."""
        return [[round(at * 1000), round(v, 3)] for at, v in self.spark]

    @property
    def polyline(self) -> str:
        """The sparkline's points in its SVG's box: 600 wide (one a second), valence 1 on top."""
        start = self.since.timestamp()
        return " ".join(f"{at - start:.1f},{(1 - v) * 50:.1f}" for at, v in self.spark)


def latest_decisions(patient_ids) -> dict[int, dict]:
    """Each patient's latest decision (its valence, C for calling, time): one indexed row a
    patient, a query each. As one correlated subquery, PostgreSQL plans it once for every
    patient, by the history's time index, and for a patient with no recent decision walks the
    ward's whole history backwards before it finds none."""
    latest = {}
    for pk in patient_ids:
        row = (
            Decision.objects.filter(patient_id=pk)
            .order_by("-ts")
            .annotate(
                valence=Cast(KT("perception__valence"), FloatField()),
                call=Cast(KT("appraisal__call"), FloatField()),
            )
            .values("valence", "call", "ts")
            .first()
        )
        latest[pk] = row or {"valence": None, "call": None, "ts": None}
    return latest


def sparklines(patient_ids, now: datetime.datetime) -> dict[int, list[tuple[float, float]]]:
    """Each patient's valence over the last ten minutes, one mean per five seconds."""
    since = now - SPARK_WINDOW
    rows = (
        Decision.objects.filter(patient_id__in=patient_ids, ts__gte=since, ts__lte=now)
        .annotate(
            minute=Trunc("ts", "minute", tzinfo=datetime.UTC),
            slot=Floor(ExtractSecond("ts", tzinfo=datetime.UTC) / SPARK_STEP_S),
            valence=Cast(KT("perception__valence"), FloatField()),
        )
        .values("patient_id", "minute", "slot")
        .annotate(mean=Avg("valence"), at=Max("ts"))
        .order_by("patient_id", "minute", "slot")
    )
    lines: dict[int, list[tuple[float, float]]] = {pk: [] for pk in patient_ids}
    for row in rows:
        if row["mean"] is not None:
            lines[row["patient_id"]].append((row["at"].timestamp(), row["mean"]))
    return lines


def _tiles(patients, open_alerts: dict, now: datetime.datetime) -> list[Tile]:
    last_call = Alert.objects.filter(patient=OuterRef("pk")).order_by("-last_call_at")
    online = RobotSession.objects.filter(robot=OuterRef("assigned_robot"), ended_at__isnull=True)
    patients = list(
        patients.select_related("assigned_robot").annotate(
            last_call_at=Subquery(last_call.values("last_call_at")[:1]),
            robot_online=Exists(online),
        )
    )
    ids = [p.pk for p in patients]
    lines = sparklines(ids, now)
    latest = latest_decisions(ids)
    tiles = []
    for patient in patients:
        decision = latest[patient.pk]
        recent = decision["ts"] is not None and now - decision["ts"] <= STALE_AFTER
        tiles.append(
            Tile(
                patient=patient,
                mood=mood_of(decision["valence"]) if recent else NOT_WATCHED,
                valence=decision["valence"] if recent else None,
                decided_at=decision["ts"],
                call=decision["call"],
                alert=open_alerts.get(patient.pk),
                last_call_at=patient.last_call_at,
                robot=patient.assigned_robot,
                robot_online=bool(patient.assigned_robot_id and patient.robot_online),
                since=now - SPARK_WINDOW,
                spark=lines[patient.pk],
            )
        )
    return tiles


def ward_board(ward, now: datetime.datetime | None = None) -> list[Tile]:
    """The ward's tiles, in the order a nurse should look at them."""
    now = now or timezone.now()
    open_alerts = {
        alert.patient_id: alert
        for alert in alerts.open_alerts(ward.pk).filter(ward=ward).select_related("acknowledged_by")
    }
    return sorted(_tiles(ward.patients.all(), open_alerts, now), key=lambda tile: tile.order)


def patient_now(patient, now: datetime.datetime | None = None) -> Tile:
    """One patient's state now, as their tile on the board shows it."""
    now = now or timezone.now()
    alert = (
        Alert.objects.filter(patient=patient)
        .exclude(state=Alert.State.RESOLVED)
        .select_related("acknowledged_by")
        .first()
    )
    patients = type(patient).objects.filter(pk=patient.pk)
    return _tiles(patients, {patient.pk: alert} if alert else {}, now)[0]
