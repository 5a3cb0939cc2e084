from django import forms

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
    patient = forms.ModelChoiceField(Patient.objects.all(), required=False)
    ward = forms.ModelChoiceField(Ward.objects.all(), required=False)
    start = forms.DateTimeField(widget=forms.DateTimeInput(attrs={"type": "datetime-local"}))
    end = forms.DateTimeField(widget=forms.DateTimeInput(attrs={"type": "datetime-local"}))

    def clean(self):
        data = super().clean()
        if bool(data.get("ward")) == bool(data.get("patient")):
            raise forms.ValidationError("Choose a patient or a ward.")
        if data.get("start") and data.get("end") and not data["start"] < data["end"]:
            raise forms.ValidationError("The window needs a start before its end.")
        return data
