from django.conf import settings
from django.core.management.base import BaseCommand

from robot.behaviour.recording import purge_expired


class Command(BaseCommand):
    help = "Delete recorded frames older than RNA_RECORDING_RETENTION_DAYS."

    def handle(self, *args, **options):
        count = purge_expired()
        days = settings.RECORDING_RETENTION_DAYS
        self.stdout.write(f"Deleted {count} recorded frame(s) older than {days} days.")
