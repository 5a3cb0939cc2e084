from django import forms
from django.contrib import admin, messages

from robot.cognition.explain import explain
from robot.knowledge.rule_bases import activate_version, compile_rule_base
from robot.models import (
    Decision,
    KnowledgeFact,
    Observation,
    Patient,
    Robot,
    RuleBaseVersion,
    Visit,
    Ward,
    WeightChange,
    WeightProfile,
)


@admin.register(Ward)
class WardAdmin(admin.ModelAdmin):
    list_display = ["name", "description"]
    search_fields = ["name"]


@admin.register(Patient)
class PatientAdmin(admin.ModelAdmin):
    list_display = ["full_name", "hospital_id", "ward", "room", "consent_to_recording"]
    list_filter = ["ward", "consent_to_recording"]
    search_fields = ["full_name", "hospital_id", "room"]


@admin.register(Robot)
class RobotAdmin(admin.ModelAdmin):
    list_display = ["name", "serial", "ward", "token_hint", "token_issued_at", "last_seen"]
    list_filter = ["ward"]
    search_fields = ["name", "serial"]
    readonly_fields = ["token_hint", "token_issued_at", "last_seen"]
    actions = ["issue_new_token", "revoke_token"]

    @admin.action(description="Issue a new token (revokes the old one)", permissions=["change"])
    def issue_new_token(self, request, queryset):
        for robot in queryset:
            token = robot.issue_token()
            self.message_user(
                request,
                f"New token for {robot}: {token} — copy it now, it is not shown again.",
                messages.WARNING,
            )

    @admin.action(description="Revoke the token", permissions=["change"])
    def revoke_token(self, request, queryset):
        for robot in queryset:
            robot.revoke_token()
        self.message_user(request, f"Revoked the tokens of {queryset.count()} robot(s).")


class RuleBaseVersionForm(forms.ModelForm):
    class Meta:
        model = RuleBaseVersion
        fields = ["fcl", "note"]
        widgets = {
            "fcl": forms.Textarea(attrs={"rows": 30, "cols": 100, "class": "vLargeTextField"})
        }

    def clean_fcl(self):
        fcl = self.cleaned_data["fcl"]
        compile_rule_base(fcl)
        return fcl


@admin.register(RuleBaseVersion)
class RuleBaseVersionAdmin(admin.ModelAdmin):
    """Never edited in place: a change is a new version, so old decisions stay explained."""

    form = RuleBaseVersionForm
    list_display = ["__str__", "note", "author", "created_at", "is_active"]
    actions = ["activate"]

    def has_change_permission(self, request, obj=None):
        return obj is None and super().has_change_permission(request, obj)

    def has_delete_permission(self, request, obj=None):
        return False

    def save_model(self, request, obj, form, change):
        obj.author = request.user
        super().save_model(request, obj, form, change)

    @admin.action(description="Activate this version", permissions=["activate"])
    def activate(self, request, queryset):
        if queryset.count() != 1:
            self.message_user(request, "Choose exactly one version to activate.", messages.ERROR)
            return
        version = queryset.get()
        self.activate_version(request, version)
        self.message_user(request, f"Rule base v{version.pk} is now active; the robots use it now.")

    def activate_version(self, request, version) -> None:
        activate_version(version)

    def has_activate_permission(self, request):
        return request.user.has_perm("robot.activate_rulebaseversion")


@admin.register(WeightProfile)
class WeightProfileAdmin(admin.ModelAdmin):
    list_display = ["__str__", "w_ea", "w_fkbs", "w_p", "revision"]
    readonly_fields = ["revision"]


@admin.register(WeightChange)
class WeightChangeAdmin(admin.ModelAdmin):
    list_display = ["profile", "changed_at", "changed_by", "reason", "before", "after"]

    def has_add_permission(self, request):
        return False

    def has_change_permission(self, request, obj=None):
        return False


@admin.register(KnowledgeFact)
class KnowledgeFactAdmin(admin.ModelAdmin):
    list_display = ["key", "value", "ward", "note"]
    list_filter = ["ward"]


class ReadOnlyAdmin(admin.ModelAdmin):
    """The record of what the robot sensed and decided is evidence: nobody edits it."""

    def has_add_permission(self, request):
        return False

    def has_change_permission(self, request, obj=None):
        return False

    def has_delete_permission(self, request, obj=None):
        return False


@admin.register(Visit)
class VisitAdmin(ReadOnlyAdmin):
    list_display = ["__str__", "robot", "patient", "started_at", "ended_at"]


@admin.register(Observation)
class ObservationAdmin(ReadOnlyAdmin):
    list_display = ["__str__", "visit", "status", "sound_db", "head_pitch"]
    list_filter = ["status"]


@admin.register(Decision)
class DecisionAdmin(ReadOnlyAdmin):
    list_display = ["__str__", "actions", "expression", "call_raised", "rule_base"]
    list_filter = ["call_raised", "expression"]
    readonly_fields = ["explanation"]

    @admin.display(description="Explanation")
    def explanation(self, obj):
        return "\n".join(explain(obj))
