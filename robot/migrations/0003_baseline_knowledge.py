"""The knowledge base starts from the research's rule base and the default weights."""

from pathlib import Path

from django.db import migrations

BASELINE = Path(__file__).resolve().parent.parent.parent / "rules" / "rna_baseline.fcl"


def seed(apps, schema_editor):
    RuleBaseVersion = apps.get_model("robot", "RuleBaseVersion")
    WeightProfile = apps.get_model("robot", "WeightProfile")
    if not RuleBaseVersion.objects.exists():
        RuleBaseVersion.objects.create(
            fcl=BASELINE.read_text(), note="Baseline: the research's nine rules", is_active=True
        )
    if not WeightProfile.objects.filter(ward__isnull=True, patient__isnull=True).exists():
        WeightProfile.objects.create(w_ea=0.25, w_fkbs=0.5, w_p=0.25)


class Migration(migrations.Migration):
    dependencies = [("robot", "0002_cognition_and_robot_link")]

    operations = [migrations.RunPython(seed, migrations.RunPython.noop)]
