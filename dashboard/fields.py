"""Form fields for days and moments written the way every page writes them (timefmt):
``14 Mar 1941`` and ``16 Dec 2026 16:14``, ISO accepted too. Plain text boxes, since a
browser's own date box writes the date in its own locale (``12/16/2026, 04:14 PM``)."""

import datetime

from django import forms
from django.core.exceptions import ValidationError
from django.utils import timezone

from dashboard import timefmt


class DayInput(forms.TextInput):
    def format_value(self, value):
        if isinstance(value, datetime.date):
            return timefmt.day(value)
        return super().format_value(value)


class MomentInput(forms.TextInput):
    def format_value(self, value):
        if isinstance(value, datetime.datetime):
            return timefmt.minute(value)
        return super().format_value(value)


class DayField(forms.DateField):
    widget = DayInput

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("help_text", "A day like 14 Mar 1941.")
        super().__init__(*args, **kwargs)

    def to_python(self, value):
        if value in self.empty_values:
            return None
        if isinstance(value, datetime.date):
            return value
        day = timefmt.parse_day(str(value))
        if day is None:
            raise ValidationError(self.error_messages["invalid"], code="invalid")
        return day


class MomentField(forms.DateTimeField):
    """A moment at the hospital (``TIME_ZONE``)."""

    widget = MomentInput

    def to_python(self, value):
        if value in self.empty_values:
            return None
        if isinstance(value, datetime.datetime):
            return value
        moment = timefmt.parse_moment(str(value))
        if moment is None:
            raise ValidationError(self.error_messages["invalid"], code="invalid")
        if timezone.is_naive(moment):
            moment = timezone.make_aware(moment)
        return moment
