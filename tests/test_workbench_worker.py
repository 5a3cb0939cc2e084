"""A running Celery worker follows an activation made in the workbench, and runs replays."""

import datetime

import pytest
from django.urls import reverse

from dashboard.models import ReplayRun
from dashboard.workbench import drafts
from dashboard.workbench.tasks import replay_draft
from robot.models import Decision
from robot.pipeline import decide
from tests.cognition import START, observe
from tests.workers import real_worker

pytestmark = [pytest.mark.services, pytest.mark.django_db(transaction=True)]


def test_a_running_worker_uses_a_version_activated_in_the_workbench(
    client, redis_url, expert, visit, baseline
):
    draft = drafts.start_draft(baseline, expert)
    drafts.set_rules(draft, draft.spec["rules"][:6], expert)
    version = drafts.save_as_version(draft, expert, "six rules")
    client.force_login(expert)
    with real_worker(redis_url, ["perception"]) as app:
        task = app.tasks["robot.perception.process_observation"]
        first = task.apply_async(args=[observe(visit, 0).pk]).get(timeout=30)
        client.post(reverse("workbench-version-activate", args=[version.pk]))
        second = task.apply_async(args=[observe(visit, 1).pk]).get(timeout=30)
    assert Decision.objects.get(pk=first).rule_base == baseline
    assert Decision.objects.get(pk=second).rule_base == version
    assert len(Decision.objects.get(pk=second).rule_strengths) == 6


def test_a_replay_runs_on_a_worker_and_keeps_its_progress(redis_url, expert, visit, baseline):
    for frame in range(20):
        decide(observe(visit, frame / 5, face="distressed").pk)
    draft = drafts.start_draft(baseline, expert)
    job = ReplayRun.objects.create(
        draft=draft,
        fcl=baseline.fcl,
        patient=visit.patient,
        start=START,
        end=START + datetime.timedelta(minutes=1),
        created_by=expert,
    )
    with real_worker(redis_url, ["default"]) as app:
        task = app.tasks[replay_draft.name]
        task.apply_async(args=[job.pk]).get(timeout=30)
    job.refresh_from_db()
    assert (job.status, job.done, job.total) == ("done", 20, 20)
    assert job.result["changed"] == 0
