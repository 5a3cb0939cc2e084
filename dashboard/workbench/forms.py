import datetime

from django import forms
from django.utils import timezone

from dashboard.fields import MomentField
from robot.models import Patient, RuleBaseVersion, Ward


class StartDraftForm(forms.Form):
    version = forms.ModelChoiceField(RuleBaseVersion.objects.all(), empty_label=None)
    title = forms.CharField(max_length=120, required=False)


class SaveVersionForm(forms.Form):
    note = forms.CharField(max_length=200, help_text="What changed, and why.")
    activate = forms.BooleanField(required=False, label="Activate it now")


class ImportForm(forms.Form):
    file = forms.FileField(label="An .fcl, .fis or .fll file")


class WeightsForm(forms.Form):
    ea = forms.FloatField(label="W_EA (emotion appraisal)", min_value=0, max_value=1)
    fkbs = forms.FloatField(label="W_FKBS (rules)", min_value=0, max_value=1)
    p = forms.FloatField(label="W_P (perception)", min_value=0, max_value=1)
    reason = forms.CharField(max_length=200, required=False)


class NewProfileForm(forms.Form):
    ward = forms.ModelChoiceField(Ward.objects.all(), required=False)
    patient = forms.ModelChoiceField(Patient.objects.all(), required=False)

    def clean(self):
        data = super().clean()
        if bool(data.get("ward")) == bool(data.get("patient")):
            raise forms.ValidationError("Choose a ward or a patient.")
        return data


class ReplayForm(forms.Form):
    """A patient or a ward, and a window: the last day unless the expert says otherwise."""

    DEFAULT_WINDOW = datetime.timedelta(days=1)

    patient = forms.ModelChoiceField(Patient.objects.all(), required=False)
    ward = forms.ModelChoiceField(Ward.objects.all(), required=False)
    start = MomentField(
        help_text="A moment like 16 Dec 2026 09:30.",
        error_messages={
            "required": "Give the start of the window, a date and a time.",
            "invalid": "Write the start as a date and a time, like 16 Dec 2026 09:30.",
        },
    )
    end = MomentField(
        error_messages={
            "required": "Give the end of the window, a date and a time.",
            "invalid": "Write the end as a date and a time, like 16 Dec 2026 10:30.",
        },
    )

    @classmethod
    def last_day(cls, now: datetime.datetime | None = None) -> "ReplayForm":
        """The unbound form, its window the last day up to this minute (hospital time)."""
        end = timezone.localtime(now or timezone.now()).replace(second=0, microsecond=0)
        return cls(initial={"start": end - cls.DEFAULT_WINDOW, "end": end})

    def clean(self):
        data = super().clean()
        if bool(data.get("ward")) == bool(data.get("patient")):
            raise forms.ValidationError("Choose a patient or a ward.")
        if data.get("start") and data.get("end") and not data["start"] < data["end"]:
            raise forms.ValidationError("The window needs a start before its end.")
        return data
