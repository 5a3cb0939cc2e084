from django.contrib import admin
from django.db import transaction

from dashboard.models import Alert, AlertEvent, AuditEntry, Survey, WardMembership
from dashboard.workbench import audit, versions
from robot.admin import RuleBaseVersionAdmin
from robot.models import RuleBaseVersion


@admin.register(WardMembership)
class WardMembershipAdmin(admin.ModelAdmin):
    list_display = ["user", "ward", "is_charge_nurse"]
    list_filter = ["ward", "is_charge_nurse"]
    search_fields = ["user__username", "user__first_name", "user__last_name", "ward__name"]
    autocomplete_fields = ["user", "ward"]


class AlertEventInline(admin.TabularInline):
    """The alert's history, read-only: who did what, when."""

    model = AlertEvent
    fields = ["at", "kind", "by", "note"]
    readonly_fields = fields
    extra = 0
    can_delete = False

    def has_add_permission(self, request, obj=None):
        return False


@admin.register(Alert)
class AlertAdmin(admin.ModelAdmin):
    list_display = ["patient", "ward", "priority", "state", "raised_at", "outcome"]
    list_filter = ["ward", "state", "priority", "outcome"]
    readonly_fields = [field.name for field in Alert._meta.fields]
    inlines = [AlertEventInline]

    def has_add_permission(self, request):
        return False


@admin.register(Survey)
class SurveyAdmin(admin.ModelAdmin):
    list_display = ["patient", "recorded_at", "recorded_by", *Survey.QUESTIONS]
    readonly_fields = ["recorded_by", "recorded_at"]


@admin.register(AuditEntry)
class AuditEntryAdmin(admin.ModelAdmin):
    """The audit log is written by the workbench and read here; nobody edits history."""

    list_display = ["at", "actor", "action", "summary"]
    list_filter = ["action"]
    search_fields = ["summary", "actor__username"]

    def has_add_permission(self, request):
        return False

    def has_change_permission(self, request, obj=None):
        return False

    def has_delete_permission(self, request, obj=None):
        return False


class AuditedRuleBaseVersionAdmin(RuleBaseVersionAdmin):
    """Versions saved or activated in the Django admin reach the audit log too."""

    def save_model(self, request, obj, form, change):
        super().save_model(request, obj, form, change)
        audit.record(
            request.user,
            audit.Action.VERSION_SAVED,
            f"saved v{obj.pk} in the administration" + (f": {obj.note}" if obj.note else ""),
            version=obj,
        )

    @transaction.atomic
    def activate_version(self, request, version) -> None:
        versions.activate(version, request.user)


admin.site.unregister(RuleBaseVersion)
admin.site.register(RuleBaseVersion, AuditedRuleBaseVersionAdmin)
