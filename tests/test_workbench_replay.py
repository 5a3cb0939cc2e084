"""Replay: recorded observations re-run through a draft give what the engine gives live."""

import datetime

import pytest
from django.urls import reverse

from dashboard.models import ReplayRun
from dashboard.workbench import drafts, replay
from dashboard.workbench import spec as specs
from robot.knowledge import rule_bases
from robot.knowledge.facts import facts_for
from robot.knowledge.rule_bases import BASELINE_FILE, activate_version, save_version
from robot.models import Patient, Visit, Ward
from tests.cognition import START, stream

pytestmark = pytest.mark.django_db

BASELINE = BASELINE_FILE.read_text()
# Rule 1 no longer calls: a distressed face alone does not page the nurses.
NO_CALL_FOR_A_SAD_FACE = BASELINE.replace(
    "RULE 1 : IF emotion IS negative THEN nurse_call IS yes, record IS yes",
    "RULE 1 : IF emotion IS negative THEN record IS yes",
)
WINDOW = (START - datetime.timedelta(minutes=1), START + datetime.timedelta(minutes=5))


@pytest.fixture
def in_process(settings):
    settings.TASKS_IN_PROCESS = True


def record(visit, then_looks_down=True):
    """A calm patient distressed for 10 s, then calm again, silent and looking down (or not),
    decided live."""
    after = {"head": 25.0, "sound": 40.0} if then_looks_down else {}
    return (
        stream(visit, 0, 4, face="calm")
        + stream(visit, 4, 14, face="distressed", sound=45.0)
        + stream(visit, 14, 30, face="calm", **after)
    )


def replayed(visit, fcl):
    observations = replay.observations_for(patient=visit.patient, start=WINDOW[0], end=WINDOW[1])
    return list(replay.replay(observations, rule_bases.compile_rule_base(fcl), facts_for))


def same(row, decision):
    return (row["appraisal"], row["actions"], row["expression"], row["call_raised"]) == (
        decision.appraisal,
        decision.actions,
        decision.expression,
        decision.call_raised,
    )


def test_replaying_with_the_rule_base_that_decided_gives_exactly_the_recorded_decisions(visit):
    decisions = record(visit)
    rows = replayed(visit, BASELINE)
    assert len(rows) == len(decisions) == 150
    assert sum(d.call_raised for d in decisions) == 1
    assert all(same(row, d) for row, d in zip(rows, decisions, strict=True))


def test_replaying_through_a_draft_equals_deciding_live_with_it_on_the_same_data(
    visit, expert, baseline
):
    record(visit)
    draft = drafts.start_draft(baseline, expert)
    rules = [dict(r) for r in draft.spec["rules"]]
    rules[0]["text"] = "IF emotion IS negative THEN record IS yes, expression IS neutral"
    drafts.set_rules(draft, rules, expert)
    fcl = specs.fcl_from_spec(draft.spec)
    # The same observations on a second visit, decided live by the draft's version.
    version = save_version(fcl, author=expert, note="draft")
    activate_version(version)
    twin = Visit.objects.create(robot=visit.robot, patient=visit.patient)
    live = record(twin)
    rows = [r for r in replayed(visit, fcl) if r["visit"] == visit.pk]
    assert len(rows) == len(live)
    assert all(same(row, d) for row, d in zip(rows, live, strict=True))


def compared(visit, fcl):
    observations = list(
        replay.observations_for(patient=visit.patient, start=WINDOW[0], end=WINDOW[1])
    )
    rows = list(replay.replay(observations, rule_bases.compile_rule_base(fcl), facts_for))
    recorded = [replay._recorded(o) for o in observations]
    return replay.compare(zip(recorded, rows, strict=True), *WINDOW)


def test_the_comparison_shows_a_removed_call_and_the_decisions_that_change(visit):
    decisions = record(visit, then_looks_down=False)
    result = compared(visit, NO_CALL_FOR_A_SAD_FACE)
    assert result["observations"] == 150
    call = next(d for d in decisions if d.call_raised)
    assert result["calls"]["recorded"] == 1 and result["calls"]["replayed"] == 0
    assert result["calls"]["removed"] == [{"at": call.ts.isoformat()}]
    assert result["calls"]["added"] == [] and result["calls"]["moved"] == []
    assert result["changed"] > 0
    assert result["in_force"]["call_nurses"]["replayed"] == 0
    first = result["rows"][0]
    assert "call_nurses" in first["recorded"]["actions"]
    assert "call_nurses" not in first["replayed"]["actions"]


def test_a_call_that_other_rules_make_later_is_shown_as_moved(visit):
    decisions = record(visit)
    result = compared(visit, NO_CALL_FOR_A_SAD_FACE)
    # Without rule 1's call, the call comes when the patient goes silent and looks down.
    call = next(d for d in decisions if d.call_raised)
    (moved,) = result["calls"]["moved"]
    assert moved["from"] == call.ts.isoformat()
    looks_down_at = START + datetime.timedelta(seconds=14)
    assert datetime.datetime.fromisoformat(moved["to"]) > looks_down_at
    assert 10 < moved["shift_s"] < replay.MOVED_WITHIN_S
    assert result["calls"]["added"] == result["calls"]["removed"] == []


def test_calls_that_come_later_are_moved_not_added_and_removed():
    t = START
    recorded = [{"visit": 1, "ts": t, "call_raised": True}]
    later = [{"visit": 1, "ts": t + datetime.timedelta(seconds=3), "call_raised": True}]
    other_visit = [{"visit": 2, "ts": t, "call_raised": True}]
    moved = replay._match_calls(recorded, later)
    assert moved["moved"] == [
        {"from": t.isoformat(), "to": (t + datetime.timedelta(seconds=3)).isoformat(), "shift_s": 3}
    ]
    assert moved["added"] == moved["removed"] == []
    apart = replay._match_calls(recorded, other_visit)
    assert len(apart["removed"]) == len(apart["added"]) == 1


def test_only_the_window_is_compared_but_the_visit_builds_up_from_its_start(visit):
    decisions = record(visit)
    start = START + datetime.timedelta(seconds=10)
    observations = list(replay.observations_for(patient=visit.patient, start=start, end=WINDOW[1]))
    assert len(observations) == 150  # the whole visit: its appraisal state builds up from there
    rows = list(replay.replay(observations, rule_bases.compile_rule_base(BASELINE), facts_for))
    recorded = [replay._recorded(o) for o in observations]
    result = replay.compare(zip(recorded, rows, strict=True), start, WINDOW[1])
    assert result["observations"] == sum(d.ts >= start for d in decisions) == 100
    assert result["changed"] == 0


def test_a_ward_replay_takes_every_patient_of_the_ward_and_no_other(visit, ward, robot):
    record(visit)
    neighbour = Patient.objects.create(
        hospital_id="MRN-2", full_name="Bo Lind", date_of_birth="1950-01-01", ward=ward, room="2"
    )
    stream(Visit.objects.create(robot=robot, patient=neighbour), 0, 2)
    elsewhere = Ward.objects.create(name="Ward 9")
    stranger = Patient.objects.create(
        hospital_id="MRN-9",
        full_name="Cy Dunn",
        date_of_birth="1950-01-01",
        ward=elsewhere,
        room="9",
    )
    stream(Visit.objects.create(robot=robot, patient=stranger), 0, 2)
    observations = replay.observations_for(ward=ward, start=WINDOW[0], end=WINDOW[1])
    assert {o.visit.patient for o in observations} == {visit.patient, neighbour}
    assert observations.count() == 160


def test_progress_is_reported_as_the_replay_goes(visit):
    record(visit)
    seen = []
    observations = replay.observations_for(patient=visit.patient, start=WINDOW[0], end=WINDOW[1])
    list(
        replay.replay(observations, rule_bases.compile_rule_base(BASELINE), facts_for, seen.append)
    )
    assert seen == [100]


def test_an_expert_starts_a_replay_that_runs_as_a_task_and_polls_its_result(
    client, expert, visit, baseline, in_process, django_capture_on_commit_callbacks
):
    record(visit)
    draft = drafts.start_draft(baseline, expert)
    draft.spec = specs.spec_from_fcl(NO_CALL_FOR_A_SAD_FACE)
    draft.save()
    client.force_login(expert)
    with django_capture_on_commit_callbacks(execute=True):
        response = client.post(
            reverse("workbench-replay-new", args=[draft.pk]),
            {
                "patient": visit.patient.pk,
                "start": WINDOW[0].strftime("%Y-%m-%dT%H:%M"),
                "end": WINDOW[1].strftime("%Y-%m-%dT%H:%M"),
            },
        )
    job = ReplayRun.objects.get()
    assert response["Location"] == reverse("workbench-replay", args=[job.pk])
    status = client.get(reverse("workbench-replay-status", args=[job.pk])).json()
    assert (status["status"], status["done"], status["total"]) == ("done", 150, 150)
    assert len(status["result"]["calls"]["moved"]) == 1
    assert client.get(response["Location"]).status_code == 200


def test_a_replay_needs_a_patient_or_a_ward_and_a_proper_window(client, expert, baseline):
    draft = drafts.start_draft(baseline, expert)
    client.force_login(expert)
    url = reverse("workbench-replay-new", args=[draft.pk])
    page = client.post(url, {"start": "2026-12-01T10:00", "end": "2026-12-01T09:00"}, follow=True)
    assert "Choose a patient or a ward." in page.content.decode()
    assert not ReplayRun.objects.exists()


def test_a_run_whose_row_is_gone_is_a_normal_outcome(db):
    assert replay.run(12345) is None


def test_the_replay_window_is_the_last_day_unless_the_expert_chooses_one(
    client, expert, baseline, settings
):
    from dashboard import timefmt

    draft = drafts.start_draft(baseline, expert)
    client.force_login(expert)
    form = client.get(reverse("workbench-draft", args=[draft.pk])).context["replay_form"]
    start, end = form["start"].value(), form["end"].value()
    assert end - start == datetime.timedelta(days=1)
    page = client.get(reverse("workbench-draft", args=[draft.pk])).content.decode()
    assert f'value="{timefmt.minute(end)}"' in page and 'type="datetime-local"' not in page


def test_an_empty_window_is_named_beside_its_fields_and_the_choice_is_kept(
    client, expert, baseline, patient
):
    draft = drafts.start_draft(baseline, expert)
    client.force_login(expert)
    url = reverse("workbench-replay-new", args=[draft.pk])
    response = client.post(url, {"patient": patient.pk, "start": "", "end": ""})
    assert response.status_code == 200
    page = response.content.decode()
    assert "Give the start of the window, a date and a time." in page
    assert "Give the end of the window, a date and a time." in page
    assert f'<option value="{patient.pk}" selected>' in page
    assert "novalidate" in page.split('id="replay-title"')[1]
    assert not ReplayRun.objects.exists()
    # Written as the pages write times, it is read.
    response = client.post(
        url, {"patient": patient.pk, "start": "1 Dec 2026 09:00", "end": "1 Dec 2026 10:00"}
    )
    assert response.status_code == 302
    job = ReplayRun.objects.get()
    assert job.end - job.start == datetime.timedelta(hours=1)
