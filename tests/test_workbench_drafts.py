"""Drafts of the rule base: start from a version, edit rules and terms, import and export."""

import json

import pytest
from django.urls import reverse

import fkbs
from dashboard.models import AuditEntry, Draft
from dashboard.workbench import drafts
from dashboard.workbench import spec as specs
from robot.knowledge.rule_bases import BASELINE_FILE
from robot.models import RuleBaseVersion

pytestmark = pytest.mark.django_db

BASELINE = BASELINE_FILE.read_text()


def post_json(client, url, body):
    return client.post(url, json.dumps(body), content_type="application/json")


@pytest.fixture
def draft(baseline, expert):
    return drafts.start_draft(baseline, expert)


@pytest.fixture
def signed_in(client, expert):
    client.force_login(expert)
    return client


def test_a_spec_round_trips_through_fcl_with_disabled_rules_and_weights_in_place():
    spec = specs.spec_from_fcl(BASELINE)
    spec["rules"][4]["enabled"] = False
    spec["rules"][1]["weight"] = 0.5
    text = specs.fcl_from_spec(spec)
    assert "// disabled rule 5: IF sound IS normal THEN record IS yes;" in text
    assert specs.spec_from_fcl(text) == spec
    # The engine only sees the enabled rules, with their weights.
    engine = specs.engine_from_spec(spec)
    assert len(engine.rules) == 8
    assert engine.rules[1].weight == 0.5


def test_an_expert_starts_a_draft_from_the_active_version(signed_in, baseline):
    response = signed_in.post(reverse("workbench-draft-new"), {"version": baseline.pk})
    draft = Draft.objects.get()
    assert response["Location"] == reverse("workbench-draft", args=[draft.pk])
    assert draft.base_version == baseline
    assert [r["text"] for r in draft.spec["rules"]][0] == (
        "IF emotion IS negative THEN nurse_call IS yes, record IS yes, expression IS neutral"
    )
    page = signed_in.get(response["Location"])
    assert page.status_code == 200
    assert b"vendor/plotly.min.js" in page.content


def test_validation_names_the_line_and_column_and_suggests_the_valid_names(signed_in, draft):
    rules = [dict(r) for r in draft.spec["rules"]]
    rules[6]["text"] = "IF head IS lwo THEN nurse_call IS yes"
    rules[2]["text"] = "IF emotoin IS positive THEN expression IS smile"
    url = reverse("workbench-draft-validate", args=[draft.pk])
    data = post_json(signed_in, url, {"rules": rules}).json()
    assert data["valid"] is False
    first, second = data["errors"]
    assert (first["line"], first["column"]) == (3, 4)
    assert first["message"] == "unknown input variable 'emotoin'"
    assert first["valid"][0] == "emotion"
    assert (second["line"], second["column"]) == (7, 12)
    assert second["valid"][:1] == ["low"] and "normal" in second["valid"]


def test_a_draft_with_a_bad_rule_is_not_changed(signed_in, draft):
    rules = draft.spec["rules"] + [{"text": "IF sound IS loud THEN record IS yes", "weight": 1}]
    response = post_json(
        signed_in, reverse("workbench-draft-rules", args=[draft.pk]), {"rules": rules}
    )
    assert response.status_code == 400
    assert response.json()["errors"][0]["line"] == 10
    draft.refresh_from_db()
    assert len(draft.spec["rules"]) == 9
    assert not AuditEntry.objects.filter(action="rules.changed").exists()


def test_rules_are_added_removed_reordered_disabled_and_weighted(signed_in, draft, expert):
    rules = [dict(r) for r in draft.spec["rules"]]
    rules.pop(6)  # rule 7 removed
    rules[0], rules[1] = rules[1], rules[0]
    rules[2]["enabled"] = False
    rules[3]["weight"] = 0.6
    rules.append(
        {
            "text": "if sound is very low and not (head is normal) then nurse_call is yes",
            "weight": 1,
            "enabled": True,
        }
    )
    rules.append(
        {"text": "IF head IS high OR emotion IS somewhat negative THEN record IS yes WITH 0.3"}
    )
    state = post_json(
        signed_in, reverse("workbench-draft-rules", args=[draft.pk]), {"rules": rules}
    ).json()
    texts = [r["text"] for r in state["rules"]]
    assert len(texts) == 10
    assert texts[0].startswith("IF emotion IS neutral")
    assert texts[8] == "IF sound IS very low AND NOT (head IS normal) THEN nurse_call IS yes"
    assert state["rules"][9]["weight"] == 0.3
    assert not texts[9].endswith("0.3")
    assert state["rules"][2]["enabled"] is False
    engine = specs.engine_from_spec(Draft.objects.get().spec)
    assert len(engine.rules) == 9
    assert engine.rules[2].weight == 0.6
    entry = AuditEntry.objects.get(action="rules.changed")
    assert entry.actor == expert and len(entry.before) == 9 and len(entry.after) == 10


def test_a_term_is_moved_and_an_invalid_one_refused(signed_in, draft):
    url = reverse("workbench-draft-terms", args=[draft.pk])
    body = {"op": "update", "variable": "head", "term": "low", "kind": "triangle"}
    state = post_json(signed_in, url, {**body, "params": [5, 20, 45]}).json()
    head = next(v for v in state["variables"] if v["name"] == "head")
    low = next(t for t in head["terms"] if t["name"] == "low")
    assert low["params"] == [5, 20, 45]
    assert max(low["curve"]["y"]) == 1.0 and low["curve"]["y"][0] == 0.0
    refused = post_json(signed_in, url, {**body, "params": [30, 20, 45]})
    assert refused.status_code == 400
    assert "a <= b <= c" in refused.json()["error"]
    draft.refresh_from_db()
    assert specs.variable(draft.spec, "head")[1]["terms"][1]["params"] == [5, 20, 45]
    entry = AuditEntry.objects.get(action="term.changed")
    assert entry.before["params"] == [5, 25, 45] and entry.after["params"] == [5, 20, 45]


def test_deleting_a_term_a_rule_uses_is_refused_naming_the_rule(signed_in, draft):
    url = reverse("workbench-draft-terms", args=[draft.pk])
    response = post_json(signed_in, url, {"op": "delete", "variable": "head", "term": "high"})
    assert response.status_code == 400
    assert response.json()["error"] == (
        "head.high is used by rule 9: IF head IS high AND sound IS low THEN nurse_call IS yes, "
        "record IS yes"
    )
    post_json(signed_in, url, {"op": "add", "variable": "sound", "term": "very_high"})
    assert (
        post_json(
            signed_in, url, {"op": "delete", "variable": "sound", "term": "very_high"}
        ).status_code
        == 200
    )
    assert AuditEntry.objects.filter(action="term.deleted").count() == 1


def test_renaming_a_term_renames_it_in_the_rules_that_use_it(signed_in, draft):
    url = reverse("workbench-draft-terms", args=[draft.pk])
    body = {"op": "rename", "variable": "head", "term": "low", "new_name": "down"}
    state = post_json(signed_in, url, body).json()
    texts = [r["text"] for r in state["rules"]]
    assert texts[3] == "IF sound IS low AND head IS down THEN nurse_call IS yes, record IS yes"
    assert texts[6] == "IF head IS down THEN nurse_call IS yes, record IS yes"
    assert "sound IS low" in texts[8]


def test_new_inputs_and_terms_can_be_added_and_used_in_rules(signed_in, draft):
    response = post_json(
        signed_in,
        reverse("workbench-draft-variables", args=[draft.pk]),
        {"role": "inputs", "name": "action_press_button", "min": 0, "max": 1},
    )
    assert response.status_code == 200
    terms_url = reverse("workbench-draft-terms", args=[draft.pk])
    assert (
        post_json(
            signed_in,
            terms_url,
            {
                "op": "add",
                "variable": "emotion",
                "term": "very_negative",
                "kind": "trapezoid",
                "params": [-1, -1, -0.9, -0.7],
            },
        ).status_code
        == 200
    )
    rules = Draft.objects.get().spec["rules"] + [
        {
            "text": "IF action_press_button IS high OR emotion IS very_negative "
            "THEN nurse_call IS yes"
        }
    ]
    assert (
        post_json(
            signed_in, reverse("workbench-draft-rules", args=[draft.pk]), {"rules": rules}
        ).status_code
        == 200
    )
    engine = specs.engine_from_spec(Draft.objects.get().spec)
    result = engine.evaluate(
        {"emotion": 0.5, "sound": 60, "head": 0, "action_press_button": 1}, trace=True
    )
    assert result.strengths[-1] == 1.0
    bad = post_json(
        signed_in,
        reverse("workbench-draft-variables", args=[draft.pk]),
        {"role": "inputs", "name": "emotion", "min": 0, "max": 1},
    )
    assert bad.json()["error"] == "there is already a variable 'emotion'"


def test_the_editor_shows_the_linters_coverage_and_never_firing_rules(signed_in, draft):
    rules = draft.spec["rules"] + [
        {"text": "IF emotion IS negative AND emotion IS positive THEN nurse_call IS yes"}
    ]
    state = post_json(
        signed_in, reverse("workbench-draft-rules", args=[draft.pk]), {"rules": rules}
    ).json()
    never = [f["message"] for f in state["lint"] if f["code"] == "never-fires"]
    assert len(never) == 1 and never[0].startswith("rule 10 fires nowhere on")
    only_head = [r for r in draft.spec["rules"] if r["text"].startswith("IF head")]
    state = post_json(
        signed_in, reverse("workbench-draft-rules", args=[draft.pk]), {"rules": only_head}
    ).json()
    assert any(f["code"] == "unused-input" and "'emotion'" in f["message"] for f in state["lint"])


def test_saving_a_draft_makes_a_version_with_the_note_and_its_author(signed_in, draft, expert):
    rules = [dict(r) for r in draft.spec["rules"]]
    rules[4]["enabled"] = False
    post_json(signed_in, reverse("workbench-draft-rules", args=[draft.pk]), {"rules": rules})
    response = signed_in.post(
        reverse("workbench-draft-save", args=[draft.pk]), {"note": "no rule 5"}
    )
    assert response.status_code == 302
    version = RuleBaseVersion.objects.latest("pk")
    assert (version.note, version.author, version.is_active) == ("no rule 5", expert, False)
    assert "// disabled rule 5:" in version.fcl
    again = drafts.start_draft(version, expert)
    assert again.spec["rules"][4] == {
        "text": "IF sound IS normal THEN record IS yes",
        "weight": 1.0,
        "enabled": False,
    }
    home = signed_in.get(reverse("workbench-home")).content.decode()
    assert "no rule 5" in home and "ezra" in home
    assert AuditEntry.objects.filter(action="version.saved", version=version).exists()


def test_a_note_is_escaped_on_the_page(signed_in, draft):
    signed_in.post(
        reverse("workbench-draft-save", args=[draft.pk]), {"note": "<script>x()</script>"}
    )
    page = signed_in.get(reverse("workbench-home")).content.decode()
    assert "<script>x()</script>" not in page
    assert "&lt;script&gt;x()&lt;/script&gt;" in page


def test_export_gives_fcl_and_fis_that_load_back_to_the_same_engine(signed_in, baseline, draft):
    for name, url in {
        "version": reverse("workbench-version-export", args=[baseline.pk, "fcl"]),
        "draft": reverse("workbench-draft-export", args=[draft.pk, "fis"]),
    }.items():
        response = signed_in.get(url)
        assert response.status_code == 200, name
        assert "attachment" in response["Content-Disposition"]
        text = response.content.decode()
        engine = fkbs.loads_fcl(text) if url.endswith("fcl") else fkbs.loads_fis(text)
        result = engine.evaluate({"emotion": -0.7, "sound": 40, "head": 25})
        assert result.outputs["nurse_call"] == pytest.approx(
            fkbs.loads_fcl(BASELINE)
            .evaluate({"emotion": -0.7, "sound": 40, "head": 25})
            .outputs["nurse_call"],
            abs=1e-3,
        )
    assert (
        signed_in.get(reverse("workbench-draft-export", args=[draft.pk, "exe"])).status_code == 404
    )


def test_an_import_with_an_error_shows_it_and_imports_nothing(signed_in, baseline):
    from django.core.files.uploadedfile import SimpleUploadedFile

    broken = BASELINE.replace("RULE 8 : IF head IS normal", "RULE 8 : IF head IS nromal")
    upload = SimpleUploadedFile("mine.fcl", broken.encode())
    response = signed_in.post(reverse("workbench-import"), {"file": upload}, follow=True)
    page = response.content.decode()
    assert "nothing was imported" in page
    assert "mine.fcl:line 77, column 25" in page and "nromal" in page
    assert not Draft.objects.exists()

    good = SimpleUploadedFile("tipper.fcl", BASELINE.encode())
    response = signed_in.post(reverse("workbench-import"), {"file": good})
    draft = Draft.objects.get()
    assert response["Location"] == reverse("workbench-draft", args=[draft.pk])
    assert len(draft.spec["rules"]) == 9
    assert AuditEntry.objects.filter(action="version.imported").exists()


def test_an_import_the_robot_cannot_use_is_refused(signed_in):
    from django.core.files.uploadedfile import SimpleUploadedFile

    tipper = (BASELINE_FILE.parent / "tipper.fis").read_bytes()
    response = signed_in.post(
        reverse("workbench-import"), {"file": SimpleUploadedFile("tipper.fis", tipper)}, follow=True
    )
    assert "nothing was imported: The robot needs the output &#x27;nurse_call&#x27;" in (
        response.content.decode()
    )
    assert not Draft.objects.exists()


@pytest.mark.parametrize("kind", list(drafts.NEW_TERM_SHAPES))
def test_a_new_term_of_each_offered_shape_is_valid_and_drawn(draft, expert, kind):
    drafts.add_term(draft, "sound", "fresh", expert, kind)
    draft.refresh_from_db()
    term = specs.variable(draft.spec, "sound")[1]["terms"][-1]
    assert (term["name"], term["kind"]) == ("fresh", kind)
    drawn = specs.curve(term, 30, 90)
    assert max(drawn["y"]) > 0.5
