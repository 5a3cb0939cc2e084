"""The records everything else hangs on: wards, the patients in them and their robots."""

import datetime
import hashlib
import hmac
import secrets

from django.core.exceptions import ValidationError
from django.db import models
from django.urls import reverse
from django.utils import timezone

TOKEN_PREFIX = "rna_"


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

    class Meta:
        ordering = ["name"]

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
        return raw_token

    def revoke_token(self) -> None:
        self.token_hash = None
        self.token_hint = ""
        self.token_issued_at = None
        self.save(update_fields=["token_hash", "token_hint", "token_issued_at"])

    def token_matches(self, raw_token: str) -> bool:
        return bool(self.token_hash) and hmac.compare_digest(
            self.token_hash, _hash_token(raw_token)
        )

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
    clinical_notes = models.TextField(blank=True)
    consent_to_recording = models.BooleanField(
        default=False,
        help_text="The patient agreed that the robot may keep frames and sound of their visits.",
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
