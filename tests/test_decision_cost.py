"""The cost of a decision: a bounded number of questions to the database whatever the ward's
history, knowledge kept by the worker until an expert changes it, and the ward's pages sent what
they draw, not every frame."""

import uuid

import pytest
from django.db import connection, transaction
from django.test.utils import CaptureQueriesContext

from robot import claim, events, pipeline, revision
from robot.knowledge.facts import facts_for
from robot.models import Decision, KnowledgeFact, KnowledgeRevision, Observation, WeightProfile
from robot.tooling.bench_decision import reads_and_writes
from tests.cognition import observe, stream

# Each test commits (the worker's view of the knowledge base is what was committed).
pytestmark = [pytest.mark.django_db(transaction=True), pytest.mark.embedded]

# Read the round's turn and frame, the revision, the observation's own state; write the
# decision, the observation, the episode and the visit's memory (beside the transaction's own
# statements, which are not counted).
MOST_QUERIES_PER_DECISION = 9


def queries_to_decide(visit, seconds: float) -> list[str]:
    observation = observe(visit, seconds)
    with CaptureQueriesContext(connection) as asked:
        decision, waiting = pipeline.run(observation.pk)
    assert decision is not None and not waiting
    return reads_and_writes([query["sql"] for query in asked.captured_queries])


def test_a_decision_asks_the_same_few_questions_after_a_long_history(visit):
    stream(visit, 0, 2)
    queries_to_decide(visit, 2.0)  # the worker's first reading of its knowledge
    early = queries_to_decide(visit, 2.1)
    # Two more minutes of the visit at 5 frames a second: 600 decisions more to look through.
    stream(visit, 2.2, 122.2)
    late = queries_to_decide(visit, 122.2)

    assert len(late) == len(early) <= MOST_QUERIES_PER_DECISION
    # None of them asks for the facts, the weights, the rule base or the models again.
    kept = ("robot_knowledgefact", "robot_weightprofile", "robot_rulebaseversion")
    assert not [sql for sql in late if any(table in sql for table in kept)]
    assert Decision.objects.filter(visit=visit).count() == 10 + 2 + 600 + 1


def test_an_experts_change_reaches_the_next_decision_and_a_worker_keeps_what_it_read(visit):
    ward = visit.patient.ward_id
    assert facts_for(ward)["call.on"] == 0.40
    fact = KnowledgeFact.objects.create(key="call.on", value=0.2, ward_id=ward)
    assert facts_for(ward)["call.on"] == 0.2

    # A change that bypasses the models' signals is not seen: the worker kept what it read...
    KnowledgeFact.objects.filter(pk=fact.pk).update(value=0.3)
    assert facts_for(ward)["call.on"] == 0.2
    # ...until the knowledge base's revision changes, as every expert's change makes it do.
    KnowledgeRevision.objects.filter(pk=revision.REVISION_ROW).update(token=uuid.uuid4())
    assert facts_for(ward)["call.on"] == 0.3


def test_weights_learned_from_feedback_reach_the_next_decision(visit):
    first = pipeline.run(observe(visit, 0).pk)[0]
    profile = WeightProfile.objects.get(pk=first.weight_profile_id)
    profile.w_ea, profile.w_fkbs, profile.w_p = 0.1, 0.8, 0.1
    profile.revision += 1
    profile.save()

    after = pipeline.run(observe(visit, 0.2).pk)[0]
    assert after.weight_revision == profile.revision
    assert after.weights == {"ea": 0.1, "fkbs": 0.8, "p": 0.1}


class Undone(Exception):
    pass


def test_a_change_rolled_back_is_never_kept(visit):
    ward = visit.patient.ward_id
    with pytest.raises(Undone), transaction.atomic():
        KnowledgeFact.objects.create(key="call.on", value=0.1, ward_id=ward)
        # The changing transaction sees its own change...
        assert facts_for(ward)["call.on"] == 0.1
        raise Undone
    # ...and once it is rolled back no worker keeps it.
    assert facts_for(ward)["call.on"] == 0.40
    decision = pipeline.run(observe(visit, 0).pk)[0]
    assert decision.observation.status == Observation.Status.DECIDED


def keeps_what_it_read(ward) -> bool:
    """Whether decisions, each in a transaction of its own, keep the facts they read: a change
    that bypasses the models' signals stays unseen."""
    with transaction.atomic():
        read = facts_for(ward)["call.on"]
    KnowledgeFact.objects.filter(key="call.on", ward_id=ward).update(value=read + 0.05)
    with transaction.atomic():
        again = facts_for(ward)["call.on"]
    KnowledgeFact.objects.filter(key="call.on", ward_id=ward).update(value=read)
    return again == read


def test_a_worker_that_changed_the_knowledge_keeps_it_again_once_that_change_ends(visit):
    ward = visit.patient.ward_id
    with transaction.atomic():
        KnowledgeFact.objects.create(key="call.on", value=0.3, ward_id=ward)
        # While its own change is open, nothing is kept...
        assert facts_for(ward)["call.on"] == 0.3
        KnowledgeFact.objects.filter(key="call.on", ward_id=ward).update(value=0.32)
        assert facts_for(ward)["call.on"] == 0.32
    # ...and once it is committed, the worker keeps what it reads as any other does.
    assert keeps_what_it_read(ward)

    with pytest.raises(Undone), transaction.atomic():
        KnowledgeFact.objects.create(key="call.off", value=0.1, ward_id=ward)
        raise Undone
    assert keeps_what_it_read(ward)


def test_without_the_revision_row_nothing_is_kept(visit):
    KnowledgeRevision.objects.all().delete()
    assert facts_for(None)["call.on"] == 0.40
    KnowledgeFact.objects.filter(key="call.on").delete()
    KnowledgeFact.objects.bulk_create([KnowledgeFact(key="call.on", value=0.25)])
    KnowledgeRevision.objects.all().delete()
    assert facts_for(None)["call.on"] == 0.25


def test_a_turn_whose_visit_moved_on_meanwhile_keeps_nothing_and_its_frame_waits(visit):
    pipeline.run(observe(visit, 0).pk)
    older, newer = observe(visit, 0.2), observe(visit, 0.4)
    with transaction.atomic():
        [turn] = claim.take_turns(1)
    assert turn.observation == older
    # Another worker applies the newer frame meanwhile (on SQLite a turn takes no lock; on
    # PostgreSQL its lock lasts as long as the round's transaction, which ended here).
    pipeline.decide(newer.pk)

    assert pipeline._decide_in_turn(turn, None) is None
    older.refresh_from_db()
    assert older.status == Observation.Status.PENDING
    assert not Decision.objects.filter(observation=older).exists()
    # Its next turn refuses it for what it is: older than a frame already applied.
    pipeline.serve_round(1)
    older.refresh_from_db()
    assert older.status == Observation.Status.REFUSED
    assert older.refusal.startswith("older than an observation already applied")


def test_the_ward_hears_two_points_a_second_of_a_steady_visit_and_every_change(visit, monkeypatch):
    heard = []
    monkeypatch.setattr(
        events, "notify_ward", lambda ward, kind, data: heard.append((kind, data.get("ts")))
    )
    steady = stream(visit, 0, 10, face="calm", sound=50.0)
    points = [ts for kind, ts in heard if kind == "decision"]
    # Ten seconds at 5 frames a second: 50 decisions, about 20 points (and the first).
    assert len(steady) == 50
    assert 19 <= len(points) <= 22

    heard.clear()
    distress = stream(visit, 10, 20, face="distressed", sound=40.0, head=25.0)
    call = next(d for d in distress if d.changes.get("call") == "started")
    assert call.ts.isoformat() in [ts for _, ts in heard]
