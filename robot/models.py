"""The records everything else hangs on: wards, the patients in them and their robots."""

import datetime
import hashlib
import secrets
import uuid

from django.conf import settings
from django.core.exceptions import ValidationError
from django.core.validators import MaxLengthValidator
from django.db import models, transaction
from django.urls import reverse
from django.utils import timezone

from robot import events
from robot.cognition.cognitive_appraisal import Weights, WeightsError
from robot.precision import CompactJSON

TOKEN_PREFIX = "rna_"

# What recording keeps, in the words the consent question and the recordings page both use.
RECORDING_WORDS = (
    "While recording, the robot keeps camera frames of the visit; sound is never kept, "
    "only its level."
)
CLINICAL_NOTES_MAX = 4000


class Ward(models.Model):
    name = models.CharField(max_length=100, unique=True)
    description = models.CharField(max_length=200, blank=True)

    class Meta:
        ordering = ["name"]

    def __str__(self) -> str:
        return self.name

    def get_absolute_url(self) -> str:
        return reverse("dashboard-ward", args=[self.pk])


def _hash_token(raw_token: str) -> str:
    # Tokens carry 256 random bits, so a fast hash is enough: there is nothing to brute-force.
    return hashlib.sha256(raw_token.encode()).hexdigest()


class Robot(models.Model):
    name = models.CharField(max_length=100)
    serial = models.CharField(max_length=64, unique=True)
    ward = models.ForeignKey(Ward, on_delete=models.PROTECT, related_name="robots")
    token_hash = models.CharField(max_length=64, unique=True, null=True, blank=True, editable=False)
    token_hint = models.CharField(max_length=12, blank=True, editable=False)
    token_issued_at = models.DateTimeField(null=True, blank=True, editable=False)
    last_seen = models.DateTimeField(null=True, blank=True, editable=False)
    # Telemetry, as the robot last reported it.
    battery = models.FloatField(null=True, blank=True, editable=False, help_text="0 to 1")
    kickstand = models.CharField(max_length=10, blank=True, editable=False)
    pole_height = models.FloatField(null=True, blank=True, editable=False, help_text="0 to 1")
    rtt_ms = models.FloatField("round trip (ms)", null=True, blank=True, editable=False)
    approach_target_cm = models.FloatField(
        null=True, blank=True, editable=False, help_text="Set while approaching a patient."
    )

    class Meta:
        ordering = ["name"]
        permissions = [("command_robot", "Can send commands to a robot")]

    def __str__(self) -> str:
        return f"{self.name} ({self.serial})"

    @property
    def has_token(self) -> bool:
        return bool(self.token_hash)

    def issue_token(self) -> str:
        """Give the robot a new token, revoking any old one; the plain token is returned once."""
        raw_token = TOKEN_PREFIX + secrets.token_urlsafe(32)
        self.token_hash = _hash_token(raw_token)
        self.token_hint = raw_token[: len(TOKEN_PREFIX) + 4]
        self.token_issued_at = timezone.now()
        self.save(update_fields=["token_hash", "token_hint", "token_issued_at"])
        self._close_old_sockets()
        return raw_token

    def revoke_token(self) -> None:
        """The robot can no longer sign in, and its open sockets close within a second."""
        self.token_hash = None
        self.token_hint = ""
        self.token_issued_at = None
        self.save(update_fields=["token_hash", "token_hint", "token_issued_at"])
        self._close_old_sockets()

    def _close_old_sockets(self) -> None:
        robot_id = self.pk
        # Robust: with the channel layer down the socket still closes at its next message.
        transaction.on_commit(lambda: events.revoke_robot(robot_id), robust=True)

    @classmethod
    def authenticate(cls, raw_token: str) -> "Robot | None":
        """The robot holding this token, or None for an unknown or revoked one."""
        if not isinstance(raw_token, str) or not raw_token.startswith(TOKEN_PREFIX):
            return None
        return cls.objects.filter(token_hash=_hash_token(raw_token)).first()


class Patient(models.Model):
    hospital_id = models.CharField(
        "hospital identifier",
        max_length=32,
        unique=True,
        help_text="The hospital's own identifier (e.g. the MRN); stored in capitals.",
        error_messages={"unique": "A patient with this hospital identifier already exists."},
    )
    full_name = models.CharField(max_length=200)
    date_of_birth = models.DateField()
    ward = models.ForeignKey(Ward, on_delete=models.PROTECT, related_name="patients")
    room = models.CharField(max_length=20)
    # A TextField with a limit, not a varchar: notes written before the limit stay readable.
    clinical_notes = models.TextField(
        blank=True,
        max_length=CLINICAL_NOTES_MAX,
        validators=[
            MaxLengthValidator(
                CLINICAL_NOTES_MAX,
                message="Keep the clinical notes to %(limit_value)s characters "
                "(%(show_value)s now).",
            )
        ],
    )
    consent_to_recording = models.BooleanField(
        default=False,
        help_text=f"The patient agreed to recording. {RECORDING_WORDS}",
    )
    assigned_robot = models.ForeignKey(
        Robot, on_delete=models.SET_NULL, null=True, blank=True, related_name="patients"
    )
    created_at = models.DateTimeField(auto_now_add=True)
    updated_at = models.DateTimeField(auto_now=True)

    class Meta:
        ordering = ["ward__name", "room", "full_name"]

    def __str__(self) -> str:
        return f"{self.full_name} ({self.hospital_id})"

    def get_absolute_url(self) -> str:
        return reverse("dashboard-patient", args=[self.pk])

    def clean(self) -> None:
        # Identifiers differ in case between systems; one spelling keeps them unique.
        self.hospital_id = (self.hospital_id or "").strip().upper()
        self.full_name = (self.full_name or "").strip()
        self.room = (self.room or "").strip()
        errors = {}
        if self.date_of_birth:
            if self.date_of_birth > timezone.localdate():
                errors["date_of_birth"] = "The date of birth cannot be in the future."
            elif self.date_of_birth < datetime.date(1900, 1, 1):
                errors["date_of_birth"] = "The date of birth must be in 1900 or later."
        if self.assigned_robot_id and self.ward_id:
            robot = self.assigned_robot
            if robot.ward_id != self.ward_id:
                errors["assigned_robot"] = (
                    f"{robot.name} serves {robot.ward}, not this patient's ward."
                )
        if errors:
            raise ValidationError(errors)


class Visit(models.Model):
    """A robot's time beside one patient; appraisal state and decisions belong to a visit."""

    robot = models.ForeignKey(Robot, on_delete=models.PROTECT, related_name="visits")
    patient = models.ForeignKey(Patient, on_delete=models.PROTECT, related_name="visits")
    started_at = models.DateTimeField(default=timezone.now)
    ended_at = models.DateTimeField(null=True, blank=True)
    recording_requested = models.BooleanField(
        default=False, help_text="An operator asked the robot to record this visit."
    )

    class Meta:
        ordering = ["-started_at"]

    def __str__(self) -> str:
        return (
            f"{self.robot.name} with {self.patient.full_name} from {self.started_at:%Y-%m-%d %H:%M}"
        )

    def save(self, *args, **kwargs) -> None:
        new = self._state.adding
        super().save(*args, **kwargs)
        if new:
            # The workers claim a visit by its memory row, so every visit has one from the start.
            VisitState.objects.get_or_create(visit=self)

    def get_recording_url(self) -> str:
        return reverse("dashboard-recording", args=[self.patient_id, self.pk])


class RobotSession(models.Model):
    """One authenticated connection of a robot; a robot that reconnects may resume it."""

    robot = models.ForeignKey(Robot, on_delete=models.CASCADE, related_name="sessions")
    key = models.CharField(max_length=32, unique=True)
    started_at = models.DateTimeField(default=timezone.now)
    last_seen = models.DateTimeField(default=timezone.now)
    ended_at = models.DateTimeField(null=True, blank=True)
    address = models.CharField(max_length=64, blank=True)
    capabilities = models.JSONField(default=dict)

    class Meta:
        ordering = ["-started_at"]
        indexes = [
            # "Is the robot online?" on every ward board: its open session, whatever its history.
            models.Index(
                fields=["robot"],
                condition=models.Q(ended_at__isnull=True),
                name="robot_open_session",
            )
        ]

    def __str__(self) -> str:
        return f"session {self.key[:8]} of {self.robot.name}"


class RobotCommand(models.Model):
    """A command sent to a robot; it must be acknowledged before it expires."""

    key = models.CharField(max_length=32, unique=True)
    robot = models.ForeignKey(Robot, on_delete=models.CASCADE, related_name="commands")
    name = models.CharField(max_length=16)
    args = models.JSONField(default=dict)
    created_at = models.DateTimeField(default=timezone.now)
    expires_at = models.DateTimeField()
    hold_until = models.DateTimeField(
        null=True, blank=True, help_text="Drive only: resent until then unless stopped."
    )
    sent_at = models.DateTimeField(null=True, blank=True)
    acked_at = models.DateTimeField(null=True, blank=True)
    decision = models.ForeignKey(
        "Decision", on_delete=models.SET_NULL, null=True, blank=True, related_name="commands"
    )
    issued_by = models.ForeignKey(
        settings.AUTH_USER_MODEL, on_delete=models.SET_NULL, null=True, blank=True
    )

    class Meta:
        ordering = ["-created_at"]
        indexes = [models.Index(fields=["robot", "acked_at"])]

    def __str__(self) -> str:
        return f"{self.name} {self.args} to {self.robot.name} ({self.status})"

    @property
    def status(self) -> str:
        if self.acked_at:
            return "acknowledged"
        if self.expires_at <= timezone.now():
            return "expired unacknowledged"
        return "sent" if self.sent_at else "waiting"


class Observation(models.Model):
    """What the robot sensed at one moment (``ts``: see robot/link/clock.py)."""

    class Status(models.TextChoices):
        PENDING = "pending", "waiting for cognition"
        DECIDED = "decided", "decided"
        REFUSED = "refused", "refused"
        # Under load a newer frame of the same robot superseded it before it was read.
        SHED = "shed", "shed under load"

    robot = models.ForeignKey(Robot, on_delete=models.PROTECT, related_name="observations")
    visit = models.ForeignKey(Visit, on_delete=models.PROTECT, related_name="observations")
    session = models.ForeignKey(
        RobotSession, on_delete=models.SET_NULL, null=True, blank=True, related_name="observations"
    )
    seq = models.PositiveBigIntegerField(help_text="The robot's message sequence number.")
    message_id = models.CharField(
        max_length=64, blank=True, help_text="The id of the robot's observation message."
    )
    ts = models.DateTimeField(
        help_text="When the robot sensed it: the robot's clock within the tolerance, else the "
        "server's; never earlier than the visit's observations before it."
    )
    robot_ts = models.DateTimeField(
        null=True, blank=True, help_text="When the robot sensed it, by the robot's own clock."
    )
    # When ts is not robot_ts: {"robot_ts", "skew_s", "rebased": "ahead"|"behind"|"order"}.
    clock = models.JSONField(encoder=CompactJSON, default=dict, blank=True)
    received_at = models.DateTimeField(auto_now_add=True)
    sound_db = models.FloatField(null=True, blank=True)
    head_pitch = models.FloatField(null=True, blank=True, help_text="Degrees, downwards positive.")
    distance_cm = models.FloatField(null=True, blank=True)
    user_action = models.CharField(max_length=32, blank=True)
    # modality -> {"probabilities": {emotion: p}, "confidence": c, "source": "client"|"server"}
    emotions = models.JSONField(encoder=CompactJSON, default=dict, blank=True)
    environment = models.JSONField(encoder=CompactJSON, default=dict, blank=True)
    frame = models.FileField(upload_to="frames/%Y/%m/%d/", blank=True)
    frame_kind = models.CharField(max_length=5, blank=True, help_text="face crop or whole frame")
    # A PCM chunk as the robot sent it, kept only until perception has read its level and
    # prosody: the sound itself is never kept.
    audio = models.FileField(upload_to="audio/%Y/%m/%d/", blank=True)
    status = models.CharField(max_length=10, choices=Status.choices, default=Status.PENDING)
    # Why it was refused or shed, in words.
    refusal = models.CharField(max_length=200, blank=True)

    class Meta:
        ordering = ["ts", "seq"]
        indexes = [
            models.Index(fields=["visit", "ts"]),
            # The workers look up the visits with waiting frames at every turn: keep it small.
            models.Index(
                fields=["visit", "ts"],
                condition=models.Q(status="pending"),
                name="observation_pending_by_visit",
            ),
            # Recorded frames are few among a month of observations: a patient's page counts
            # each recent visit's kept frames without a scan.
            models.Index(
                fields=["visit", "ts"], condition=~models.Q(frame=""), name="recorded_frame"
            ),
            models.Index(fields=["ts"], name="observation_by_ts"),
        ]
        permissions = [("view_recording", "Can see and play the recorded frames of visits")]
        constraints = [
            models.UniqueConstraint(
                fields=["session", "seq"],
                name="one_observation_per_session_and_seq",
                violation_error_message="This observation was already received.",
            )
        ]

    def __str__(self) -> str:
        return f"observation {self.pk} of {self.robot.name} at {self.ts:%H:%M:%S.%f}"


class RuleBaseVersion(models.Model):
    """One saved version of the fuzzy rule base, in FCL; exactly one is active."""

    fcl = models.TextField("FCL text")
    author = models.ForeignKey(
        settings.AUTH_USER_MODEL, on_delete=models.SET_NULL, null=True, blank=True
    )
    created_at = models.DateTimeField(default=timezone.now)
    note = models.CharField(max_length=200, blank=True)
    is_active = models.BooleanField(default=False)

    class Meta:
        ordering = ["-created_at", "-pk"]
        constraints = [
            models.UniqueConstraint(
                fields=["is_active"],
                condition=models.Q(is_active=True),
                name="one_active_rule_base",
                violation_error_message="Only one rule-base version can be active.",
            )
        ]
        permissions = [("activate_rulebaseversion", "Can activate a rule-base version")]

    def __str__(self) -> str:
        return f"rule base v{self.pk}" + (" (active)" if self.is_active else "")


class WeightProfile(models.Model):
    """The cognitive appraisal's weights (W_EA + W_FKBS + W_P = 1): global, per ward or patient."""

    ward = models.OneToOneField(
        Ward, on_delete=models.CASCADE, null=True, blank=True, related_name="weight_profile"
    )
    patient = models.OneToOneField(
        Patient, on_delete=models.CASCADE, null=True, blank=True, related_name="weight_profile"
    )
    w_ea = models.FloatField("W_EA (emotion appraisal)", default=0.25)
    w_fkbs = models.FloatField("W_FKBS (fuzzy knowledge base)", default=0.5)
    w_p = models.FloatField("W_P (perception)", default=0.25)
    revision = models.PositiveIntegerField(default=1, editable=False)

    class Meta:
        constraints = [
            models.CheckConstraint(
                condition=~(models.Q(ward__isnull=False) & models.Q(patient__isnull=False)),
                name="weights_for_a_ward_or_a_patient_not_both",
            ),
            models.UniqueConstraint(
                fields=["ward"],
                condition=models.Q(ward__isnull=True, patient__isnull=True),
                name="one_global_weight_profile",
                violation_error_message="There is already a global weight profile.",
            ),
        ]

    def __str__(self) -> str:
        return f"weights for {self.scope}: {self.w_ea:.2f} / {self.w_fkbs:.2f} / {self.w_p:.2f}"

    def save(self, *args, **kwargs) -> None:
        # Checked on every save, not only in forms: a profile that does not sum to 1 never exists.
        self.clean()
        super().save(*args, **kwargs)

    @classmethod
    def for_patient(cls, patient) -> "WeightProfile":
        """The weights in force for a patient: their own, else their ward's, else the global
        profile (made with the research's defaults if there is none yet)."""
        profile = (
            cls.objects.filter(patient=patient).first()
            or cls.objects.filter(ward_id=patient.ward_id).first()
            or cls.objects.filter(ward__isnull=True, patient__isnull=True).first()
        )
        return profile or cls.objects.create()

    @property
    def scope(self) -> str:
        if self.patient_id:
            return f"patient {self.patient}"
        if self.ward_id:
            return f"ward {self.ward}"
        return "all wards"

    @property
    def weights(self) -> Weights:
        return Weights(ea=self.w_ea, fkbs=self.w_fkbs, p=self.w_p)

    def set_weights(self, weights: Weights) -> None:
        self.w_ea, self.w_fkbs, self.w_p = weights.ea, weights.fkbs, weights.p

    def clean(self) -> None:
        try:
            Weights(ea=self.w_ea, fkbs=self.w_fkbs, p=self.w_p)
        except WeightsError as error:
            raise ValidationError(str(error)) from None


class WeightChange(models.Model):
    """Who changed a weight profile, when, why, and from what to what; each can be reverted."""

    profile = models.ForeignKey(WeightProfile, on_delete=models.CASCADE, related_name="changes")
    changed_at = models.DateTimeField(default=timezone.now)
    changed_by = models.ForeignKey(
        settings.AUTH_USER_MODEL, on_delete=models.SET_NULL, null=True, blank=True
    )
    reason = models.CharField(max_length=200)
    before = models.JSONField()
    after = models.JSONField()
    reverts = models.ForeignKey(
        "self", on_delete=models.SET_NULL, null=True, blank=True, related_name="reverted_by"
    )

    class Meta:
        ordering = ["-changed_at", "-pk"]

    def __str__(self) -> str:
        def shown(weights: dict) -> str:
            return " / ".join(f"{weights[unit]:.2f}" for unit in ("ea", "fkbs", "p"))

        return f"{self.profile.scope}: {shown(self.before)} -> {shown(self.after)} ({self.reason})"


class KnowledgeFact(models.Model):
    """A system fact of the knowledge base (a threshold, a ward setting), global or per ward."""

    key = models.CharField(max_length=64)
    value = models.JSONField()
    ward = models.ForeignKey(Ward, on_delete=models.CASCADE, null=True, blank=True)
    note = models.CharField(max_length=200, blank=True)

    class Meta:
        constraints = [
            models.UniqueConstraint(
                fields=["key"], condition=models.Q(ward__isnull=True), name="one_global_fact"
            ),
            models.UniqueConstraint(fields=["key", "ward"], name="one_fact_per_ward"),
        ]

    def __str__(self) -> str:
        return f"{self.key} = {self.value!r}" + (f" on {self.ward}" if self.ward_id else "")


class KnowledgeRevision(models.Model):
    """The knowledge base's revision: a token written anew with every change to what a decision
    reads besides its visit (facts, weights, the active rule base and perception models, face
    enrolments). Workers keep what they read under the token and read again when it changes
    (robot.revision). One row."""

    token = models.UUIDField(default=uuid.uuid4)
    changed_at = models.DateTimeField(auto_now=True)

    def __str__(self) -> str:
        return f"knowledge revision {self.token} ({self.changed_at:%Y-%m-%d %H:%M:%S})"


class VisitState(models.Model):
    """What the robot remembers of one visit between frames: the decision's memory (the emotion
    appraisal and the behaviour gates), perception's (the last frames' faces and the recent
    sound levels), and when the workers last served the visit (overload is shared fairly).

    Its row is the visit's lock: one worker at a time reads and decides a visit's frames.
    """

    visit = models.OneToOneField(Visit, on_delete=models.CASCADE, related_name="state")
    last_ts = models.DateTimeField(null=True, blank=True)
    state = models.JSONField(default=dict, help_text="The decision step's memory of the visit.")
    perception = models.JSONField(
        default=dict, help_text="Perception's memory: recent frames' readings and sound levels."
    )
    served_at = models.DateTimeField(
        null=True, blank=True, help_text="When a worker last decided a frame of the visit."
    )
    episode = models.ForeignKey(
        "Episode",
        on_delete=models.SET_NULL,
        null=True,
        blank=True,
        related_name="+",
        help_text="The visit's episode the next decision may extend.",
    )

    class Meta:
        indexes = [models.Index(fields=["served_at"])]

    def __str__(self) -> str:
        return f"memory of {self.visit}"


class Decision(models.Model):
    """What the robot decided from one observation, with everything needed to explain it."""

    observation = models.OneToOneField(
        Observation, on_delete=models.CASCADE, related_name="decision"
    )
    visit = models.ForeignKey(Visit, on_delete=models.PROTECT, related_name="decisions")
    patient = models.ForeignKey(Patient, on_delete=models.PROTECT, related_name="decisions")
    robot = models.ForeignKey(Robot, on_delete=models.PROTECT, related_name="decisions")
    ts = models.DateTimeField()
    decided_at = models.DateTimeField(auto_now_add=True)
    inputs = models.JSONField(
        encoder=CompactJSON, help_text="Fuzzy inputs, and which were missing."
    )
    perception = models.JSONField(
        encoder=CompactJSON, help_text="Fused emotion distribution, valence and confidence."
    )
    memberships = models.JSONField(encoder=CompactJSON)
    rule_strengths = models.JSONField(encoder=CompactJSON)
    reasons = models.JSONField(
        encoder=CompactJSON,
        default=dict,
        help_text="For each behaviour, the rules that fired for it, as data (rule, strength, "
        "each condition with its degree).",
    )
    proposals = models.JSONField(
        encoder=CompactJSON, help_text="X_EA, X_FKBS and X_P for each behaviour."
    )
    weights = models.JSONField(encoder=CompactJSON)
    appraisal = models.JSONField(encoder=CompactJSON, help_text="C for each behaviour.")
    affect = models.JSONField(
        encoder=CompactJSON, help_text="The robot's own affect from the emotion appraisal."
    )
    actions = models.JSONField(
        encoder=CompactJSON, help_text="Actions in force: call_nurses, record_data."
    )
    expression = models.CharField(max_length=10)
    call_raised = models.BooleanField(default=False, help_text="This decision started a call.")
    changes = models.JSONField(
        encoder=CompactJSON, default=dict, help_text="Behaviours that started or stopped."
    )
    rule_base = models.ForeignKey(RuleBaseVersion, on_delete=models.PROTECT)
    weight_profile = models.ForeignKey(
        WeightProfile, on_delete=models.SET_NULL, null=True, blank=True
    )
    weight_revision = models.PositiveIntegerField(null=True, blank=True)
    timings_ms = models.JSONField(encoder=CompactJSON, default=dict)

    class Meta:
        ordering = ["-ts"]
        indexes = [
            models.Index(fields=["patient", "-ts"]),
            # The admin's list and the history's purge walk decisions by time.
            models.Index(fields=["ts"], name="decision_by_ts"),
        ]

    def __str__(self) -> str:
        return f"decision {self.pk} for {self.patient.full_name} at {self.ts:%H:%M:%S}"


class Episode(models.Model):
    """A contiguous span of one visit in one emotion state and one behaviour, kept for good.

    Kept up to date as decisions come (robot.history): a nurse reads a visit as a few episodes
    ("distressed, calling, 40 s") rather than as thousands of per-frame decisions, and they
    stay when the per-frame records are gone.
    """

    visit = models.ForeignKey(Visit, on_delete=models.PROTECT, related_name="episodes")
    patient = models.ForeignKey(Patient, on_delete=models.PROTECT, related_name="episodes")
    started_at = models.DateTimeField()
    ended_at = models.DateTimeField()
    mood = models.CharField(max_length=12, help_text="distressed, calm, content or not read")
    actions = models.JSONField(default=list, help_text="Actions in force: call_nurses, ...")
    expression = models.CharField(max_length=10)
    frames = models.PositiveIntegerField(default=1)
    valence_sum = models.FloatField(default=0.0, help_text="Sum of the frames' valences.")
    valence_frames = models.PositiveIntegerField(default=0, help_text="Frames with a valence.")
    valence_min = models.FloatField(null=True, blank=True)
    valence_max = models.FloatField(null=True, blank=True)
    call_max = models.FloatField(default=0.0, help_text="The highest C for calling.")
    calls = models.PositiveIntegerField(default=0, help_text="Calls that started in it.")
    reasons = models.JSONField(
        default=dict, help_text="Rule number -> frames in which it fired for calling."
    )
    first_decision = models.ForeignKey(
        "Decision", on_delete=models.SET_NULL, null=True, blank=True, related_name="+"
    )

    class Meta:
        ordering = ["-started_at"]
        indexes = [
            models.Index(fields=["patient", "-started_at"]),
            models.Index(fields=["patient", "ended_at"]),
        ]

    def __str__(self) -> str:
        return f"{self.mood} episode of {self.patient} from {self.started_at:%Y-%m-%d %H:%M:%S}"

    @property
    def valence_mean(self) -> float | None:
        return self.valence_sum / self.valence_frames if self.valence_frames else None

    @property
    def peak_valence(self) -> float | None:
        """The most telling valence: the lowest when distressed, else the highest."""
        return self.valence_min if self.mood == "distressed" else self.valence_max


class MinuteRollup(models.Model):
    """One patient's minute, kept for good once its per-frame records are gone: how many frames,
    in what emotion state, what each modality read, how strongly each behaviour was asked for,
    what was missing, what was called."""

    patient = models.ForeignKey(Patient, on_delete=models.PROTECT, related_name="minutes")
    minute = models.DateTimeField(help_text="The minute's start.")
    frames = models.PositiveIntegerField()
    # mood -> frames
    moods = models.JSONField(default=dict)
    valence_mean = models.FloatField(null=True, blank=True)
    valence_min = models.FloatField(null=True, blank=True)
    valence_max = models.FloatField(null=True, blank=True)
    # reading -> [mean, min, max, frames]: sound, head, each modality's negative share
    readings = models.JSONField(default=dict)
    # What the timeline draws over long windows, as columns the database can aggregate.
    face_negative = models.FloatField(null=True, blank=True)
    speech_negative = models.FloatField(null=True, blank=True)
    gesture_negative = models.FloatField(null=True, blank=True)
    call_mean = models.FloatField(null=True, blank=True)
    call_max = models.FloatField(null=True, blank=True)
    smile_mean = models.FloatField(null=True, blank=True)
    smile_max = models.FloatField(null=True, blank=True)
    record_mean = models.FloatField(null=True, blank=True)
    record_max = models.FloatField(null=True, blank=True)
    smiles = models.PositiveIntegerField(default=0, help_text="Smiles that started.")
    recordings = models.PositiveIntegerField(default=0, help_text="Recordings that started.")
    # action or "smile" -> frames it was in force
    behaviour = models.JSONField(default=dict)
    # input -> frames it was not measured
    missing = models.JSONField(default=dict)
    calls = models.PositiveIntegerField(default=0)

    class Meta:
        ordering = ["minute"]
        constraints = [
            models.UniqueConstraint(fields=["patient", "minute"], name="one_rollup_per_minute")
        ]

    def __str__(self) -> str:
        return f"{self.patient} at {self.minute:%Y-%m-%d %H:%M}"


class HistoryHold(models.Model):
    """A window of raw history that must stay while someone works on it (a replay running):
    the purge passes over its observations until it is released or expires."""

    start = models.DateTimeField()
    end = models.DateTimeField()
    expires_at = models.DateTimeField()
    reason = models.CharField(max_length=200)

    def __str__(self) -> str:
        return f"hold {self.start:%Y-%m-%d %H:%M} to {self.end:%Y-%m-%d %H:%M}: {self.reason}"


class HistoryMark(models.Model):
    """How far the history's periodic work has got (robot.history): e.g. the minutes rolled up."""

    name = models.CharField(max_length=32, unique=True)
    at = models.DateTimeField()

    def __str__(self) -> str:
        return f"{self.name} up to {self.at}"


class PerceptionModel(models.Model):
    """A trained perception model: its file, what it reads, how it was trained and scored.

    At most one model per modality is active; workers load it once and follow an activation.
    With none active, a modality uses the model shipped with RNA (or none, for speech).
    """

    class Modality(models.TextChoices):
        FACE = "face", "facial expression"
        SPEECH = "speech", "speech emotion"
        GESTURE = "gesture", "head gesture"

    modality = models.CharField(max_length=10, choices=Modality.choices)
    version = models.PositiveIntegerField(editable=False)
    architecture = models.CharField(max_length=32)
    classes = models.JSONField(help_text="Output classes, in the network's order.")
    file = models.FileField(upload_to="perception_models/")
    metadata = models.JSONField(
        default=dict, blank=True, help_text="Training data, settings, metrics, confusion matrix."
    )
    is_active = models.BooleanField(default=False)
    created_at = models.DateTimeField(default=timezone.now)
    note = models.CharField(max_length=200, blank=True)

    class Meta:
        ordering = ["modality", "-version"]
        permissions = [("activate_perceptionmodel", "Can activate a perception model version")]
        constraints = [
            models.UniqueConstraint(
                fields=["modality", "version"], name="one_perception_model_per_version"
            ),
            models.UniqueConstraint(
                fields=["modality"],
                condition=models.Q(is_active=True),
                name="one_active_perception_model_per_modality",
                violation_error_message="Only one model per modality can be active.",
            ),
        ]

    def __str__(self) -> str:
        active = " (active)" if self.is_active else ""
        return f"{self.modality} model v{self.version} ({self.architecture}){active}"


class FaceEnrolment(models.Model):
    """One enrolled face of a patient or a clinician: the embedding of one photo.

    The embedding is what recognition needs; the photo itself is kept only for a patient who
    consented to recording, and never for a clinician.
    """

    patient = models.ForeignKey(
        Patient, on_delete=models.CASCADE, null=True, blank=True, related_name="faces"
    )
    user = models.ForeignKey(
        settings.AUTH_USER_MODEL,
        on_delete=models.CASCADE,
        null=True,
        blank=True,
        related_name="robot_faces",
    )
    embedding = models.JSONField(help_text="128 numbers: dlib's face embedding of the photo.")
    photo = models.FileField(upload_to="faces/", blank=True)
    created_at = models.DateTimeField(default=timezone.now)

    class Meta:
        ordering = ["-created_at"]
        constraints = [
            models.CheckConstraint(
                condition=models.Q(patient__isnull=False, user__isnull=True)
                | models.Q(patient__isnull=True, user__isnull=False),
                name="a_face_is_a_patients_or_a_users",
            )
        ]

    def __str__(self) -> str:
        return f"face of {self.patient or self.user}"
