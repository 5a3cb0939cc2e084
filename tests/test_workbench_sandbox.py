"""The what-if sandbox: the engine's own numbers, rule by rule, and the appraisal they lead to."""

import json

import pytest
from django.urls import reverse

import fkbs
from dashboard.workbench import drafts, sandbox
from robot.cognition.cognitive_appraisal import Weights
from robot.knowledge.rule_bases import BASELINE_FILE

pytestmark = pytest.mark.django_db


@pytest.fixture
def draft(baseline, expert):
    return drafts.start_draft(baseline, expert)


def ask(client, draft, **inputs):
    url = reverse("workbench-draft-sandbox", args=[draft.pk])
    body = {"inputs": inputs, "confidence": 0.9}
    return client.post(url, json.dumps(body), content_type="application/json")


def test_the_sandbox_gives_the_engines_outputs_strengths_and_aggregated_sets(client, expert, draft):
    client.force_login(expert)
    data = ask(client, draft, emotion=-0.7, sound=40, head=25).json()
    engine = fkbs.load(BASELINE_FILE)
    assert engine.rules[0].text.startswith("IF emotion IS negative THEN nurse_call IS yes")
    expected = engine.evaluate({"emotion": -0.7, "sound": 40, "head": 25}, trace=True)
    assert data["outputs"] == expected.outputs
    assert [r["strength"] for r in data["rules"]] == expected.strengths
    assert data["rules"][0] == {
        "rule": 1,
        "text": engine.rules[0].text,
        "strength": expected.strengths[0],
    }
    x, y = expected.aggregated["nurse_call"]
    assert data["aggregated"]["nurse_call"] == {"x": x.tolist(), "y": y.tolist()}
    assert data["memberships"]["head"]["low"] == 1.0


def test_a_neutral_face_looking_down_quietly_gives_the_papers_one_half(client, expert, draft):
    client.force_login(expert)
    data = ask(client, draft, emotion=0, sound=40, head=25).json()
    assert data["outputs"]["nurse_call"] == pytest.approx(0.5)


def test_the_appraisal_combines_the_three_units_with_the_weights(draft):
    result = sandbox.evaluate(draft.spec, {"emotion": -0.8, "sound": 60, "head": 0}, 0.5)
    a = result["appraisal"]
    w = Weights()
    for behaviour in ("call", "record", "smile"):
        p = a["proposals"]
        assert a["c"][behaviour] == pytest.approx(
            w.ea * p["ea"][behaviour] + w.fkbs * p["fkbs"][behaviour] + w.p * p["p"][behaviour]
        )
    # Perception reads the emotion input: a negative share of 0.8 at confidence 0.5.
    assert a["proposals"]["p"]["call"] == pytest.approx(0.4)
    assert a["proposals"]["fkbs"]["call"] == result["outputs"]["nurse_call"]
    assert a["proposals"]["ea"]["call"] == 1.0  # rule 1 fires fully, and the state persists
    assert a["acts"]["call"] is True


def test_disabled_rules_keep_their_row_numbers_in_the_sandbox(client, expert, draft):
    rules = [dict(r) for r in draft.spec["rules"]]
    rules[0]["enabled"] = False
    drafts.set_rules(draft, rules, expert)
    client.force_login(expert)
    data = ask(client, draft, emotion=-0.7, sound=40, head=25).json()
    assert [r["rule"] for r in data["rules"]] == [2, 3, 4, 5, 6, 7, 8, 9]


def test_bad_inputs_are_a_clear_400(client, expert, draft):
    client.force_login(expert)
    assert ask(client, draft, emotion="very").status_code == 400
