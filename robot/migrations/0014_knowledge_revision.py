import uuid

from django.db import migrations, models


def first_revision(apps, schema_editor):
    apps.get_model("robot", "KnowledgeRevision").objects.get_or_create(pk=1)


class Migration(migrations.Migration):
    dependencies = [
        ("robot", "0013_timeline_columns"),
    ]

    operations = [
        migrations.CreateModel(
            name="KnowledgeRevision",
            fields=[
                (
                    "id",
                    models.BigAutoField(
                        auto_created=True, primary_key=True, serialize=False, verbose_name="ID"
                    ),
                ),
                ("token", models.UUIDField(default=uuid.uuid4)),
                ("changed_at", models.DateTimeField(auto_now=True)),
            ],
        ),
        migrations.RunPython(first_revision, migrations.RunPython.noop),
    ]
