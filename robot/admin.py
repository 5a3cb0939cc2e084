from django.contrib import admin, messages

from robot.models import Patient, Robot, Ward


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
