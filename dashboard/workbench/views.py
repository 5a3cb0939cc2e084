"""The expert workbench's pages and JSON endpoints: thin views over the workbench's modules.

Every view checks the expert's permission first, so someone without it gets 403 from every
URL whatever the method; JSON endpoints take and give JSON and need the CSRF header.
"""

import json

from django.contrib import messages
from django.http import Http404, HttpResponse, JsonResponse
from django.shortcuts import get_object_or_404, redirect, render
from django.views.decorators.http import require_GET, require_POST

import fkbs
from dashboard.access import patients_of, requires, wards_of
from dashboard.models import Draft, ReplayRun
from dashboard.workbench import audit, drafts, replay, sandbox, versions
from dashboard.workbench import spec as specs
from dashboard.workbench import surface as surfaces
from dashboard.workbench import weights as weighting
from dashboard.workbench.forms import (
    ImportForm,
    NewProfileForm,
    ReplayForm,
    SaveVersionForm,
    StartDraftForm,
    WeightsForm,
)
from robot.cognition.cognitive_appraisal import WeightsError
from robot.knowledge.facts import facts_for
from robot.models import RuleBaseVersion, WeightChange, WeightProfile

EDIT = "robot.add_rulebaseversion"
ACTIVATE = "robot.activate_rulebaseversion"
WEIGHTS = "robot.change_weightprofile"
AUDIT = "dashboard.view_auditentry"
EXPORT_TYPES = {"fcl": "text/plain; charset=utf-8", "fis": "text/plain; charset=utf-8"}


def _body(request) -> dict:
    try:
        data = json.loads(request.body or b"{}")
    except (ValueError, UnicodeDecodeError):
        return {}
    return data if isinstance(data, dict) else {}


def _refused(error: drafts.DraftError) -> JsonResponse:
    return JsonResponse({"error": str(error), "errors": error.errors}, status=400)


def _draft_state(draft: Draft) -> dict:
    """Everything the draft page draws: variables with their terms' curves, rules, lint."""
    spec = draft.spec
    usage = drafts.term_usage(spec)
    variables = []
    for role in ("inputs", "outputs"):
        for v in spec[role]:
            terms = [
                {
                    **t,
                    "curve": specs.curve(t, v["min"], v["max"]),
                    "used_by": usage.get((v["name"], t["name"]), []),
                }
                for t in v["terms"]
            ]
            variables.append(
                {
                    "role": role[:-1],
                    "name": v["name"],
                    "min": v["min"],
                    "max": v["max"],
                    "terms": terms,
                }
            )
    return {
        "variables": variables,
        "rules": spec["rules"],
        "lint": drafts.lint(spec),
        "labels": spec.get("labels", {}),
        "label_defaults": drafts.label_defaults(spec),
    }


# ---------------------------------------------------------------------------------- pages


@requires(EDIT)
def home(request):
    versions_list = RuleBaseVersion.objects.select_related("author")
    active = versions_list.filter(is_active=True).first()
    return render(
        request,
        "dashboard/workbench/home.html",
        {
            "versions": versions_list,
            "drafts": Draft.objects.select_related("author", "base_version", "saved_as"),
            "active": active,
            "start_form": StartDraftForm(initial={"version": active}),
            "import_form": ImportForm(),
        },
    )


@requires(EDIT)
@require_POST
def draft_new(request):
    form = StartDraftForm(request.POST)
    if not form.is_valid():
        messages.error(request, "Choose the version to start from.")
        return redirect("workbench-home")
    draft = drafts.start_draft(
        form.cleaned_data["version"], request.user, form.cleaned_data["title"]
    )
    return redirect("workbench-draft", pk=draft.pk)


def _draft_page(request, draft, replay_form):
    return render(
        request,
        "dashboard/workbench/draft.html",
        {
            "draft": draft,
            "save_form": SaveVersionForm(),
            "replay_form": replay_form,
            "patients": patients_of(request.user),
            "wards": wards_of(request.user),
            "term_kinds": list(drafts.NEW_TERM_SHAPES),
        },
    )


@requires(EDIT)
@require_GET
def draft_page(request, pk):
    draft = get_object_or_404(Draft.objects.select_related("base_version", "saved_as"), pk=pk)
    return _draft_page(request, draft, ReplayForm.last_day())


@requires(EDIT)
@require_GET
def draft_state(request, pk):
    return JsonResponse(_draft_state(get_object_or_404(Draft, pk=pk)))


@requires(EDIT)
@require_POST
def draft_validate(request, pk):
    draft = get_object_or_404(Draft, pk=pk)
    rules = _body(request).get("rules")
    if not isinstance(rules, list):
        return JsonResponse({"error": "send the rules as a list"}, status=400)
    _, errors = drafts.validate_rules(draft.spec, [r for r in rules if isinstance(r, dict)])
    return JsonResponse({"errors": errors, "valid": not errors})


@requires(EDIT)
@require_POST
def draft_rules(request, pk):
    draft = get_object_or_404(Draft, pk=pk)
    rules = _body(request).get("rules")
    if not isinstance(rules, list) or not all(isinstance(r, dict) for r in rules):
        return JsonResponse({"error": "send the rules as a list"}, status=400)
    try:
        draft = drafts.set_rules(draft, rules, request.user)
    except drafts.DraftError as error:
        return _refused(error)
    return JsonResponse(_draft_state(draft))


TERM_OPERATIONS = {
    "update": lambda d, data, by: drafts.update_term(
        d, data.get("variable"), data.get("term"), data.get("kind"), data.get("params") or [], by
    ),
    "add": lambda d, data, by: drafts.add_term(
        d,
        data.get("variable"),
        data.get("term"),
        by,
        data.get("kind") or "triangle",
        data.get("params"),
    ),
    "rename": lambda d, data, by: drafts.rename_term(
        d, data.get("variable"), data.get("term"), data.get("new_name"), by
    ),
    "delete": lambda d, data, by: drafts.delete_term(d, data.get("variable"), data.get("term"), by),
}


@requires(EDIT)
@require_POST
def draft_terms(request, pk):
    draft = get_object_or_404(Draft, pk=pk)
    data = _body(request)
    operation = TERM_OPERATIONS.get(data.get("op"))
    if operation is None:
        return JsonResponse(
            {"error": f"op must be one of {', '.join(TERM_OPERATIONS)}"}, status=400
        )
    try:
        draft = operation(draft, data, request.user)
    except drafts.DraftError as error:
        return _refused(error)
    return JsonResponse(_draft_state(draft))


@requires(EDIT)
@require_POST
def draft_variables(request, pk):
    draft = get_object_or_404(Draft, pk=pk)
    data = _body(request)
    try:
        draft = drafts.add_variable(
            draft,
            data.get("role"),
            data.get("name"),
            float(data.get("min")),
            float(data.get("max")),
            request.user,
        )
    except drafts.DraftError as error:
        return _refused(error)
    except (TypeError, ValueError):
        return JsonResponse({"error": "the range must be two numbers"}, status=400)
    return JsonResponse(_draft_state(draft))


@requires(EDIT)
@require_POST
def draft_labels(request, pk):
    """The words nurses read for the inputs and terms: ``{"labels": {input: {...}}}``."""
    draft = get_object_or_404(Draft, pk=pk)
    try:
        draft = drafts.set_labels(draft, _body(request).get("labels"), request.user)
    except drafts.DraftError as error:
        return _refused(error)
    return JsonResponse(_draft_state(draft))


@requires(EDIT)
@require_POST
def draft_sandbox(request, pk):
    draft = get_object_or_404(Draft, pk=pk)
    data = _body(request)
    inputs = data.get("inputs") if isinstance(data.get("inputs"), dict) else {}
    try:
        values = {str(k): float(v) for k, v in inputs.items()}
        confidence = min(1.0, max(0.0, float(data.get("confidence", 0.9))))
        result = sandbox.evaluate(
            draft.spec,
            values,
            confidence,
            weights=weighting.global_profile().weights,
            facts=facts_for(None),
        )
    except drafts.DraftError as error:
        return _refused(error)
    except (TypeError, ValueError):
        return JsonResponse({"error": "inputs must be numbers"}, status=400)
    except fkbs.FKBSError as error:
        return JsonResponse({"error": str(error)}, status=400)
    return JsonResponse(result)


@requires(EDIT)
@require_GET
def draft_surface(request, pk):
    """``?output=&x=&y=`` with ``held.<input>=`` values; ``minus=active`` or a version id
    draws the draft minus that version."""
    draft = get_object_or_404(Draft, pk=pk)
    params = request.GET
    minus = params.get("minus", "")
    try:
        held = {key[5:]: float(value) for key, value in params.items() if key.startswith("held.")}
        grid = surfaces.Grid(
            output=params.get("output", ""),
            x=params.get("x", ""),
            y=params.get("y", ""),
            held=held,
            steps=int(params.get("steps", 101)),
        )
        other = None
        if minus:
            version = (
                RuleBaseVersion.objects.filter(is_active=True).first()
                if minus == "active"
                else RuleBaseVersion.objects.filter(pk=int(minus)).first()
            )
            if version is None:
                raise surfaces.SurfaceError(f"no rule-base version {minus!r} to subtract")
            other = specs.spec_from_fcl(version.fcl)
        result = surfaces.surface(draft.spec, grid, facts_for(None), minus=other)
    except (surfaces.SurfaceError, drafts.DraftError) as error:
        return JsonResponse({"error": str(error)}, status=400)
    except ValueError:
        return JsonResponse({"error": "held values and steps must be numbers"}, status=400)
    return JsonResponse(result)


@requires(EDIT)
@require_POST
def draft_save(request, pk):
    draft = get_object_or_404(Draft, pk=pk)
    form = SaveVersionForm(request.POST)
    if not form.is_valid():
        messages.error(request, "Say in a note what this version changes.")
        return redirect("workbench-draft", pk=draft.pk)
    activate = form.cleaned_data["activate"]
    if activate and not request.user.has_perm(ACTIVATE):
        messages.error(request, "You may save versions but not activate them.")
        return redirect("workbench-draft", pk=draft.pk)
    try:
        version = drafts.save_as_version(draft, request.user, form.cleaned_data["note"], activate)
    except drafts.DraftError as error:
        messages.error(request, f"Not saved: {error}")
        return redirect("workbench-draft", pk=draft.pk)
    words = " and activated it: the robots use it from their next decision" if activate else ""
    messages.success(request, f"Saved v{version.pk}{words}.")
    return redirect("workbench-home")


def _export_format(fmt: str) -> str:
    if fmt not in EXPORT_TYPES:
        raise Http404("export as fcl or fis")
    return fmt


def _download(text: str, name: str, fmt: str) -> HttpResponse:
    response = HttpResponse(text, content_type=EXPORT_TYPES[fmt])
    response["Content-Disposition"] = f'attachment; filename="{name}.{fmt}"'
    return response


@requires(EDIT)
@require_GET
def draft_export(request, pk, fmt):
    draft = get_object_or_404(Draft, pk=pk)
    try:
        text = drafts.export(draft.spec, _export_format(fmt))
    except drafts.DraftError as error:
        messages.error(request, str(error))
        return redirect("workbench-draft", pk=draft.pk)
    return _download(text, f"draft-{draft.pk}", fmt)


@requires(EDIT)
@require_GET
def version_export(request, pk, fmt):
    version = get_object_or_404(RuleBaseVersion, pk=pk)
    try:
        text = drafts.export(specs.spec_from_fcl(version.fcl), _export_format(fmt))
    except drafts.DraftError as error:
        messages.error(request, str(error))
        return redirect("workbench-home")
    return _download(text, f"rule-base-v{version.pk}", fmt)


@requires(EDIT)
@require_POST
def import_file(request):
    form = ImportForm(request.POST, request.FILES)
    if not form.is_valid():
        messages.error(request, "Choose a file to import.")
        return redirect("workbench-home")
    upload = form.cleaned_data["file"]
    try:
        content = upload.read(drafts.MAX_IMPORT_BYTES + 1)
        draft = drafts.import_rule_base(upload.name, content, request.user)
    except drafts.DraftError as error:
        messages.error(request, str(error))
        return redirect("workbench-home")
    messages.success(request, f"Imported {upload.name} as a draft; save it to make a version.")
    return redirect("workbench-draft", pk=draft.pk)


@requires(ACTIVATE)
@require_POST
def version_activate(request, pk):
    version = get_object_or_404(RuleBaseVersion, pk=pk)
    previous = versions.activate(version, request.user)
    if previous is not None and previous.pk != version.pk:
        messages.success(
            request, f"v{version.pk} is active (was v{previous.pk}); the robots use it now."
        )
    return redirect("workbench-home")


@requires(EDIT)
@require_GET
def version_diff(request):
    chosen = [request.GET.get("a", ""), request.GET.get("b", "")]
    if not all(c.isdigit() for c in chosen):
        return render(
            request,
            "dashboard/workbench/diff.html",
            {"versions": RuleBaseVersion.objects.all(), "diff": None},
            status=200,
        )
    old = get_object_or_404(RuleBaseVersion, pk=int(chosen[0]))
    new = get_object_or_404(RuleBaseVersion, pk=int(chosen[1]))
    return render(
        request,
        "dashboard/workbench/diff.html",
        {
            "versions": RuleBaseVersion.objects.all(),
            "old": old,
            "new": new,
            "diff": versions.diff(old, new),
        },
    )


@requires(EDIT)
@require_POST
def replay_new(request, pk):
    draft = get_object_or_404(Draft, pk=pk)
    form = ReplayForm(request.POST)
    form.fields["patient"].queryset = patients_of(request.user)
    form.fields["ward"].queryset = wards_of(request.user)
    if not form.is_valid():
        # The same page, the errors beside the replay's own fields.
        return _draft_page(request, draft, form)
    data = form.cleaned_data
    try:
        job = replay.start(
            draft,
            request.user,
            data["start"],
            data["end"],
            patient=data["patient"],
            ward=data["ward"],
        )
    except drafts.DraftError as error:
        messages.error(request, f"Not replayed: {error}")
        return redirect("workbench-draft", pk=draft.pk)
    return redirect("workbench-replay", pk=job.pk)


@requires(EDIT)
@require_GET
def replay_page(request, pk):
    job = get_object_or_404(ReplayRun.objects.select_related("draft", "patient", "ward"), pk=pk)
    return render(request, "dashboard/workbench/replay.html", {"job": job})


@requires(EDIT)
@require_GET
def replay_status(request, pk):
    job = get_object_or_404(ReplayRun, pk=pk)
    return JsonResponse(
        {
            "status": job.status,
            "done": job.done,
            "total": job.total,
            "error": job.error,
            "result": job.result,
        }
    )


@requires(WEIGHTS)
def weights_page(request):
    form = NewProfileForm(request.POST or None)
    if request.method == "POST" and form.is_valid():
        profile = weighting.profile_for(
            request.user, ward=form.cleaned_data["ward"], patient=form.cleaned_data["patient"]
        )
        return redirect("workbench-weight-profile", pk=profile.pk)
    return render(
        request,
        "dashboard/workbench/weights.html",
        {"profiles": weighting.profiles(), "form": form},
    )


@requires(WEIGHTS)
def weight_profile(request, pk):
    profile = get_object_or_404(WeightProfile.objects.select_related("ward", "patient"), pk=pk)
    form = WeightsForm(request.POST or None, initial=weighting.shown(profile.weights))
    if request.method == "POST" and form.is_valid():
        data = form.cleaned_data
        try:
            weighting.set_weights(
                profile, data["ea"], data["fkbs"], data["p"], request.user, data["reason"]
            )
        except WeightsError as error:
            form.add_error(None, str(error))
        else:
            messages.success(request, f"Saved the weights of {profile.scope}.")
            return redirect("workbench-weight-profile", pk=profile.pk)
    changes = profile.changes.select_related("changed_by", "reverts")
    return render(
        request,
        "dashboard/workbench/weight_profile.html",
        {"profile": profile, "form": form, "changes": changes},
    )


@requires(WEIGHTS)
@require_POST
def weight_revert(request, pk):
    change = get_object_or_404(WeightChange.objects.select_related("profile"), pk=pk)
    undo = weighting.revert(change, request.user)
    messages.success(request, f"Reverted: the weights of {undo.profile.scope} are back.")
    return redirect("workbench-weight-profile", pk=change.profile_id)


@requires(AUDIT)
@require_GET
def audit_log(request):
    return render(request, "dashboard/workbench/audit.html", {"entries": audit.log()})
