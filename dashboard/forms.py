from django import forms

from dashboard.access import robots_of, wards_of
from dashboard.models import Survey
from robot.models import Patient


class PatientForm(forms.ModelForm):
    def __init__(self, *args, user, **kwargs):
        super().__init__(*args, **kwargs)
        # A nurse admits patients to, and moves them between, her own wards only.
        self.fields["ward"].queryset = wards_of(user)
        self.fields["assigned_robot"].queryset = robots_of(user)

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
        widgets = {
            "date_of_birth": forms.DateInput(attrs={"type": "date"}),
            "clinical_notes": forms.Textarea(attrs={"rows": 5}),
        }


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
        error_messages = {
            name: {
                "invalid_choice": "Choose a rating from 1 (poor) to 3 (very good).",
                "required": "Choose a rating from 1 (poor) to 3 (very good).",
            }
            for name in Survey.QUESTIONS
        }
