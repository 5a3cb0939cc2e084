"""What people do in the browser: the wards nurses belong to, the alerts they answer, surveys."""

from django.conf import settings
from django.core.validators import MaxLengthValidator
from django.db import models
from django.utils import timezone

from robot.models import Decision, Patient, Ward

SURVEY_COMMENT_MAX = 1000


class WardMembership(models.Model):
    """A nurse belongs to a ward: they see its patients and answer its alerts, no one else's.

    Experts and admins see every ward (the ``view_all_wards`` permission of their roles).
    A ward's charge nurse is the one an unanswered alert escalates to.
    """

    user = models.ForeignKey(
        settings.AUTH_USER_MODEL, on_delete=models.CASCADE, related_name="ward_memberships"
    )
    ward = models.ForeignKey(Ward, on_delete=models.CASCADE, related_name="memberships")
    is_charge_nurse = models.BooleanField(
        default=False, help_text="Unanswered alerts of this ward escalate to the charge nurse."
    )

    class Meta:
        ordering = ["ward__name", "user__username"]
        constraints = [
            models.UniqueConstraint(fields=["user", "ward"], name="one_membership_per_ward"),
            models.UniqueConstraint(
                fields=["ward"],
                condition=models.Q(is_charge_nurse=True),
                name="one_charge_nurse_per_ward",
                violation_error_message="This ward already has a charge nurse.",
            ),
        ]
        permissions = [("view_all_wards", "Can see every ward, not only those one belongs to")]

    def __str__(self) -> str:
        role = "charge nurse" if self.is_charge_nurse else "nurse"
        return f"{self.user} ({role} of {self.ward})"


class Alert(models.Model):
    """The robot's call for the nurses, from raised to resolved; one open alert per patient."""

    class State(models.TextChoices):
        ACTIVE = "active", "active"
        ACKNOWLEDGED = "acknowledged", "acknowledged"
        RESOLVED = "resolved", "resolved"

    class Priority(models.TextChoices):
        HIGH = "high", "high"
        MEDIUM = "medium", "medium"

    class Outcome(models.TextChoices):
        NEEDED = "needed", "the call was needed"
        FALSE_ALARM = "false_alarm", "false alarm"
        MISSED = "missed", "a missed call, reported by a nurse"

    patient = models.ForeignKey(Patient, on_delete=models.PROTECT, related_name="alerts")
    ward = models.ForeignKey(Ward, on_delete=models.PROTECT, related_name="alerts")
    room = models.CharField(max_length=20)
    decision = models.ForeignKey(
        Decision,
        on_delete=models.PROTECT,
        null=True,
        blank=True,
        related_name="alerts",
        help_text="The latest decision that called the nurses.",
    )
    priority = models.CharField(max_length=6, choices=Priority.choices)
    reason = models.TextField()
    state = models.CharField(max_length=12, choices=State.choices, default=State.ACTIVE)
    calls = models.PositiveIntegerField(default=1, help_text="Calls merged into this alert.")
    raised_at = models.DateTimeField(default=timezone.now)
    last_call_at = models.DateTimeField(default=timezone.now)
    acknowledged_at = models.DateTimeField(null=True, blank=True)
    acknowledged_by = models.ForeignKey(
        settings.AUTH_USER_MODEL,
        on_delete=models.PROTECT,
        null=True,
        blank=True,
        related_name="+",
    )
    resolved_at = models.DateTimeField(null=True, blank=True)
    resolved_by = models.ForeignKey(
        settings.AUTH_USER_MODEL,
        on_delete=models.PROTECT,
        null=True,
        blank=True,
        related_name="+",
    )
    outcome = models.CharField(max_length=12, choices=Outcome.choices, blank=True)
    escalate_at = models.DateTimeField(
        null=True,
        blank=True,
        help_text="When the alert escalates if nobody has acknowledged it by then; the sweep "
        "fires it.",
    )
    escalated_at = models.DateTimeField(null=True, blank=True)
    escalated_to = models.CharField(
        max_length=150, blank=True, help_text="Who heard of it when nobody answered in time."
    )
    escalated_to_person = models.ForeignKey(
        settings.AUTH_USER_MODEL,
        on_delete=models.SET_NULL,
        null=True,
        blank=True,
        related_name="+",
        help_text="The charge nurse it escalated to: she sees it on whichever ward page she has "
        "open.",
    )
    realert_at = models.DateTimeField(
        null=True,
        blank=True,
        help_text="When an acknowledged alert is announced again if the patient is still calling.",
    )
    realerted_at = models.DateTimeField(null=True, blank=True)
    realerts = models.PositiveIntegerField(
        default=0, help_text="Times it was announced again after an acknowledgement."
    )
    calls_since_acknowledged = models.PositiveIntegerField(
        default=0, help_text="Calls folded in since the last acknowledgement: still calling."
    )

    class Meta:
        ordering = ["-raised_at"]
        constraints = [
            models.UniqueConstraint(
                fields=["patient"],
                condition=~models.Q(state="resolved"),
                name="one_open_alert_per_patient",
            )
        ]
        indexes = [
            models.Index(fields=["ward", "state"]),
            # The ward board's "last call" of each patient, whatever their history.
            models.Index(fields=["patient", "-last_call_at"], name="alert_last_call_by_patient"),
            models.Index(
                fields=["escalate_at"],
                condition=models.Q(escalate_at__isnull=False),
                name="alert_escalation_due",
            ),
            models.Index(
                fields=["realert_at"],
                condition=models.Q(realert_at__isnull=False),
                name="alert_realert_due",
            ),
        ]
        permissions = [("answer_alert", "Can acknowledge and resolve alerts, report missed calls")]

    def __str__(self) -> str:
        return f"{self.get_priority_display()} alert for {self.patient.full_name} ({self.state})"


class AlertEvent(models.Model):
    """One thing that happened to an alert, who did it and when: its history, as nurses see it."""

    class Kind(models.TextChoices):
        RAISED = "raised", "raised"
        CALLED = "called", "called again"
        ACKNOWLEDGED = "acknowledged", "acknowledged"
        REALERTED = "realerted", "re-alerted"
        ESCALATED = "escalated", "escalated"
        RESOLVED = "resolved", "resolved"
        REPORTED = "reported", "reported as a missed call"

    alert = models.ForeignKey(Alert, on_delete=models.CASCADE, related_name="events")
    kind = models.CharField(max_length=12, choices=Kind.choices)
    at = models.DateTimeField(default=timezone.now)
    by = models.ForeignKey(
        settings.AUTH_USER_MODEL,
        on_delete=models.PROTECT,
        null=True,
        blank=True,
        related_name="+",
    )
    note = models.CharField(max_length=200, blank=True)

    class Meta:
        ordering = ["at", "pk"]
        indexes = [models.Index(fields=["alert", "kind", "-at"])]

    def __str__(self) -> str:
        return f"{self.alert_id} {self.kind} at {self.at:%H:%M:%S}"


class Survey(models.Model):
    """A patient's rating of the robot on the research's three questions (1 poor … 3 very good)."""

    class Rating(models.IntegerChoices):
        POOR = 1, "poor"
        GOOD = 2, "good"
        VERY_GOOD = 3, "very good"

    QUESTIONS = {
        "user_friendly": "Is the robot user-friendly?",
        "real_time": "Does it respond in real time?",
        "proper_results": "Does it give proper results?",
    }

    patient = models.ForeignKey(Patient, on_delete=models.PROTECT, related_name="surveys")
    user_friendly = models.PositiveSmallIntegerField(choices=Rating.choices)
    real_time = models.PositiveSmallIntegerField(choices=Rating.choices)
    proper_results = models.PositiveSmallIntegerField(choices=Rating.choices)
    # A TextField with a limit, not a varchar: comments written before the limit stay readable.
    comment = models.TextField(
        blank=True,
        max_length=SURVEY_COMMENT_MAX,
        validators=[
            MaxLengthValidator(
                SURVEY_COMMENT_MAX,
                message="Keep the comment to %(limit_value)s characters (%(show_value)s now).",
            )
        ],
    )
    recorded_by = models.ForeignKey(settings.AUTH_USER_MODEL, on_delete=models.PROTECT)
    recorded_at = models.DateTimeField(default=timezone.now)

    class Meta:
        ordering = ["-recorded_at"]
        constraints = [
            models.CheckConstraint(
                condition=models.Q(user_friendly__range=(1, 3))
                & models.Q(real_time__range=(1, 3))
                & models.Q(proper_results__range=(1, 3)),
                name="survey_ratings_1_to_3",
            )
        ]

    def __str__(self) -> str:
        return f"survey of {self.patient.full_name} on {self.recorded_at:%Y-%m-%d}"


class Draft(models.Model):
    """A rule base an expert is editing: inputs, outputs, terms and rules, not yet a version.

    ``spec`` is the rule base as plain data (see ``dashboard.workbench.spec``); it becomes a
    ``RuleBaseVersion`` only when the expert saves it.
    """

    title = models.CharField(max_length=120)
    spec = models.JSONField()
    base_version = models.ForeignKey(
        "robot.RuleBaseVersion",
        on_delete=models.SET_NULL,
        null=True,
        blank=True,
        related_name="drafts",
        help_text="The version this draft started from.",
    )
    author = models.ForeignKey(
        settings.AUTH_USER_MODEL, on_delete=models.SET_NULL, null=True, related_name="+"
    )
    created_at = models.DateTimeField(default=timezone.now)
    updated_at = models.DateTimeField(auto_now=True)
    saved_as = models.ForeignKey(
        "robot.RuleBaseVersion",
        on_delete=models.SET_NULL,
        null=True,
        blank=True,
        related_name="+",
        help_text="The version this draft was last saved as.",
    )

    class Meta:
        ordering = ["-updated_at", "-pk"]

    def __str__(self) -> str:
        return self.title


class AuditEntry(models.Model):
    """Who changed the robot's knowledge, when, what, and the state before and after."""

    class Action(models.TextChoices):
        DRAFT_STARTED = "draft.started", "started a draft"
        RULES_CHANGED = "rules.changed", "changed rules"
        TERM_CHANGED = "term.changed", "changed a term"
        TERM_ADDED = "term.added", "added a term"
        TERM_RENAMED = "term.renamed", "renamed a term"
        TERM_DELETED = "term.deleted", "deleted a term"
        VARIABLE_ADDED = "variable.added", "added a variable"
        LABELS_CHANGED = "labels.changed", "changed the words for nurses"
        VERSION_SAVED = "version.saved", "saved a version"
        VERSION_IMPORTED = "version.imported", "imported a rule base"
        VERSION_ACTIVATED = "version.activated", "activated a version"
        VERSION_ROLLED_BACK = "version.rolled_back", "rolled back to a version"
        WEIGHTS_CHANGED = "weights.changed", "changed weights"
        WEIGHTS_LEARNED = "weights.learned", "answered an alert, and the weights learned"
        WEIGHTS_REVERTED = "weights.reverted", "reverted a weight change"

    at = models.DateTimeField(default=timezone.now)
    actor = models.ForeignKey(
        settings.AUTH_USER_MODEL, on_delete=models.SET_NULL, null=True, related_name="+"
    )
    action = models.CharField(max_length=24, choices=Action.choices)
    summary = models.CharField(max_length=300)
    before = models.JSONField(null=True, blank=True)
    after = models.JSONField(null=True, blank=True)
    draft = models.ForeignKey(
        Draft, on_delete=models.SET_NULL, null=True, blank=True, related_name="audit"
    )
    version = models.ForeignKey(
        "robot.RuleBaseVersion",
        on_delete=models.SET_NULL,
        null=True,
        blank=True,
        related_name="+",
    )
    weight_change = models.ForeignKey(
        "robot.WeightChange",
        on_delete=models.SET_NULL,
        null=True,
        blank=True,
        related_name="+",
    )

    class Meta:
        ordering = ["-at", "-pk"]
        verbose_name_plural = "audit entries"

    def __str__(self) -> str:
        return f"{self.at:%Y-%m-%d %H:%M} {self.actor}: {self.summary}"


class ReplayRun(models.Model):
    """A backtest: recorded observations of a patient or ward re-run through a draft."""

    class Status(models.TextChoices):
        PENDING = "pending", "waiting"
        RUNNING = "running", "running"
        DONE = "done", "done"
        FAILED = "failed", "failed"

    draft = models.ForeignKey(Draft, on_delete=models.SET_NULL, null=True, related_name="replays")
    fcl = models.TextField(help_text="The draft as it was when the replay started.")
    patient = models.ForeignKey(Patient, on_delete=models.CASCADE, null=True, blank=True)
    ward = models.ForeignKey(Ward, on_delete=models.CASCADE, null=True, blank=True)
    start = models.DateTimeField()
    end = models.DateTimeField()
    created_by = models.ForeignKey(
        settings.AUTH_USER_MODEL, on_delete=models.SET_NULL, null=True, related_name="+"
    )
    created_at = models.DateTimeField(default=timezone.now)
    status = models.CharField(max_length=8, choices=Status.choices, default=Status.PENDING)
    done = models.PositiveIntegerField(default=0)
    total = models.PositiveIntegerField(default=0)
    heartbeat_at = models.DateTimeField(
        null=True, blank=True, help_text="When the run last moved: a worker that died stops it."
    )
    result = models.JSONField(null=True, blank=True)
    error = models.TextField(blank=True)

    class Meta:
        ordering = ["-created_at", "-pk"]
        constraints = [
            models.CheckConstraint(
                condition=models.Q(patient__isnull=False) | models.Q(ward__isnull=False),
                name="replay_of_a_patient_or_a_ward",
            )
        ]

    def __str__(self) -> str:
        return f"replay {self.pk} of {self.patient or self.ward}"
