"""A worker knows every task the code base defines: a task it does not know would wait in the
queue for ever (a replay never finishing, an escalation never firing)."""

import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
WORKER_TASKS = """
import os
os.environ.setdefault("DJANGO_SETTINGS_MODULE", "rna_site.settings")
import django
django.setup()
from rna_site.celery import app
app.loader.import_default_modules()
print("\\n".join(sorted(app.tasks)))
"""


def _defined_tasks() -> set[str]:
    names = set()
    for package in ("robot", "dashboard", "rna_site"):
        for source in (ROOT / package).rglob("*.py"):
            names |= set(re.findall(r'@shared_task\(\s*name="([^"]+)"', source.read_text()))
    return names


def test_a_worker_registers_every_task_the_code_defines():
    defined = _defined_tasks()
    assert {"robot.perception.process_observation", "dashboard.workbench.replay"} <= defined
    # A fresh process, as a worker starts: only autodiscovery imports the task modules.
    result = subprocess.run(
        [sys.executable, "-c", WORKER_TASKS], cwd=ROOT, capture_output=True, text=True, timeout=120
    )
    assert result.returncode == 0, result.stderr
    assert defined <= set(result.stdout.split())
