"""The appraisal's state becomes the visit's whole memory (perception's too, and its turn);
a PCM chunk is kept until perception reads it; the waiting frames are found by visit."""

import django.db.models.deletion
from django.db import migrations, models


def every_visit_has_its_memory(apps, schema_editor):
    Visit = apps.get_model("robot", "Visit")
    VisitState = apps.get_model("robot", "VisitState")
    missing = Visit.objects.filter(state__isnull=True).values_list("pk", flat=True)
    VisitState.objects.bulk_create(
        [VisitState(visit_id=pk) for pk in missing.iterator()], batch_size=1000
    )


class Migration(migrations.Migration):
    dependencies = [
        ("robot", "0008_decision_reasons"),
    ]

    operations = [
        migrations.RenameModel("AppraisalState", "VisitState"),
        migrations.AlterField(
            model_name="visitstate",
            name="visit",
            field=models.OneToOneField(
                on_delete=django.db.models.deletion.CASCADE,
                related_name="state",
                to="robot.visit",
            ),
        ),
        migrations.AlterField(
            model_name="visitstate",
            name="state",
            field=models.JSONField(default=dict, help_text="The decision step's memory of the visit."),
        ),
        migrations.AddField(
            model_name="visitstate",
            name="perception",
            field=models.JSONField(
                default=dict,
                help_text="Perception's memory: recent frames' readings and sound levels.",
            ),
        ),
        migrations.AddField(
            model_name="visitstate",
            name="served_at",
            field=models.DateTimeField(
                blank=True, help_text="When a worker last decided a frame of the visit.", null=True
            ),
        ),
        migrations.AddIndex(
            model_name="visitstate",
            index=models.Index(fields=["served_at"], name="robot_visit_served__4f83b9_idx"),
        ),
        migrations.RemoveIndex(model_name="observation", name="observation_pending_by_robot"),
        migrations.AddIndex(
            model_name="observation",
            index=models.Index(
                condition=models.Q(("status", "pending")),
                fields=["visit", "ts"],
                name="observation_pending_by_visit",
            ),
        ),
        migrations.AddField(
            model_name="observation",
            name="audio",
            field=models.FileField(blank=True, upload_to="audio/%Y/%m/%d/"),
        ),
        migrations.RunPython(every_visit_has_its_memory, migrations.RunPython.noop),
    ]
