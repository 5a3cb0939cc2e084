from django import forms

from robot.models import Patient


class PatientForm(forms.ModelForm):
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
