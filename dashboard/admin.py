from django.contrib import admin

from dashboard.models import Alert, Survey, WardMembership


@admin.register(WardMembership)
class WardMembershipAdmin(admin.ModelAdmin):
    list_display = ["user", "ward", "is_charge_nurse"]
    list_filter = ["ward", "is_charge_nurse"]
    search_fields = ["user__username", "user__first_name", "user__last_name", "ward__name"]
    autocomplete_fields = ["user", "ward"]


@admin.register(Alert)
class AlertAdmin(admin.ModelAdmin):
    list_display = ["patient", "ward", "priority", "state", "raised_at", "outcome"]
    list_filter = ["ward", "state", "priority", "outcome"]
    readonly_fields = [field.name for field in Alert._meta.fields]

    def has_add_permission(self, request):
        return False


@admin.register(Survey)
class SurveyAdmin(admin.ModelAdmin):
    list_display = ["patient", "recorded_at", "recorded_by", *Survey.QUESTIONS]
    readonly_fields = ["recorded_by", "recorded_at"]
