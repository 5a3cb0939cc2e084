from django import forms

from dashboard.access import robots_of, wards_of
from dashboard.fields import DayField
from dashboard.models import SURVEY_COMMENT_MAX, Survey
from robot.models import CLINICAL_NOTES_MAX, Patient


def _too_long(what: str, limit: int) -> dict:
    """The message of a text over its limit, the same words as the model's own check."""
    return {"max_length": f"Keep {what} to {limit} characters (%(show_value)s now)."}


class PatientForm(forms.ModelForm):
    def __init__(self, *args, user, **kwargs):
        super().__init__(*args, **kwargs)
        # A nurse admits patients to, and moves them between, her own wards only.
        wards = wards_of(user)
        self.fields["ward"].queryset = wards
        self.fields["assigned_robot"].queryset = robots_of(user)
        # A nurse of one ward does not choose it: it is hers.
        if self.instance.pk is None and not self.initial.get("ward"):
            only = list(wards[:2])
            if len(only) == 1:
                self.initial["ward"] = only[0].pk
                self.fields["ward"].empty_label = None

    class Meta:
        model = Patient
        fields = [
            "hospital_id",
            "full_name",
            "date_of_birth",
            "ward",
            "room",
            "assigned_robot",
            "consent_to_recording",
            "clinical_notes",
        ]
        field_classes = {"date_of_birth": DayField}
        widgets = {"clinical_notes": forms.Textarea(attrs={"rows": 5})}
        help_texts = {"clinical_notes": f"Up to {CLINICAL_NOTES_MAX} characters."}
        error_messages = {"clinical_notes": _too_long("the clinical notes", CLINICAL_NOTES_MAX)}


class SurveyForm(forms.ModelForm):
    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        # Radio buttons with the number beside each word, and no empty choice to click.
        for name in Survey.QUESTIONS:
            self.fields[name].choices = [(n, f"{n} {label}") for n, label in Survey.Rating.choices]

    class Meta:
        model = Survey
        fields = ["user_friendly", "real_time", "proper_results", "comment"]
        labels = Survey.QUESTIONS
        widgets = {
            "user_friendly": forms.RadioSelect,
            "real_time": forms.RadioSelect,
            "proper_results": forms.RadioSelect,
            "comment": forms.Textarea(attrs={"rows": 3}),
        }
        help_texts = {"comment": f"Up to {SURVEY_COMMENT_MAX} characters."}
        error_messages = {
            **{
                name: {
                    "invalid_choice": "Choose a rating from 1 (poor) to 3 (very good).",
                    "required": "Choose a rating from 1 (poor) to 3 (very good).",
                }
                for name in Survey.QUESTIONS
            },
            "comment": _too_long("the comment", SURVEY_COMMENT_MAX),
        }
