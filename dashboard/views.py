from django.contrib import messages
from django.contrib.auth.decorators import login_required, permission_required
from django.db.models import Count, Q
from django.shortcuts import get_object_or_404, redirect, render
from django.views.decorators.cache import never_cache
from django.views.decorators.http import require_POST

from dashboard.forms import PatientForm
from robot.models import Patient, Robot, Ward


def _can(perm: str):
    """Signed-in users only (others go to sign-in); a signed-in user without ``perm`` gets 403."""

    def decorate(view):
        return login_required(permission_required(perm, raise_exception=True)(view))

    return decorate


@_can("robot.view_ward")
def ward_list(request):
    wards = Ward.objects.annotate(
        patient_count=Count("patients", distinct=True), robot_count=Count("robots", distinct=True)
    )
    return render(request, "dashboard/ward_list.html", {"wards": wards})


@_can("robot.view_ward")
def ward_detail(request, pk):
    ward = get_object_or_404(Ward, pk=pk)
    patients = ward.patients.select_related("assigned_robot")
    return render(
        request,
        "dashboard/ward_detail.html",
        {"ward": ward, "patients": patients, "robots": ward.robots.all()},
    )


@_can("robot.view_patient")
def patient_list(request):
    query = request.GET.get("q", "").strip()
    patients = Patient.objects.select_related("ward", "assigned_robot")
    if query:
        patients = patients.filter(
            Q(full_name__icontains=query) | Q(hospital_id__icontains=query) | Q(room__iexact=query)
        )
    ward_id = request.GET.get("ward", "")
    if ward_id.isdigit():
        patients = patients.filter(ward_id=int(ward_id))
    return render(
        request,
        "dashboard/patient_list.html",
        {"patients": patients, "query": query, "wards": Ward.objects.all(), "ward_id": ward_id},
    )


@_can("robot.view_patient")
def patient_detail(request, pk):
    patient = get_object_or_404(Patient.objects.select_related("ward", "assigned_robot"), pk=pk)
    return render(request, "dashboard/patient_detail.html", {"patient": patient})


@_can("robot.add_patient")
def patient_create(request):
    form = PatientForm(request.POST or None, initial={"ward": request.GET.get("ward")})
    if request.method == "POST" and form.is_valid():
        patient = form.save()
        messages.success(request, f"Added {patient}.")
        return redirect(patient)
    return render(request, "dashboard/patient_form.html", {"form": form, "patient": None})


@_can("robot.change_patient")
def patient_edit(request, pk):
    patient = get_object_or_404(Patient, pk=pk)
    form = PatientForm(request.POST or None, instance=patient)
    if request.method == "POST" and form.is_valid():
        form.save()
        messages.success(request, f"Saved {patient}.")
        return redirect(patient)
    return render(request, "dashboard/patient_form.html", {"form": form, "patient": patient})


@_can("robot.view_robot")
def robot_list(request):
    robots = Robot.objects.select_related("ward")
    return render(request, "dashboard/robot_list.html", {"robots": robots})


@require_POST
@never_cache
@_can("robot.change_robot")
def robot_token_new(request, pk):
    robot = get_object_or_404(Robot, pk=pk)
    token = robot.issue_token()
    return render(request, "dashboard/robot_token.html", {"robot": robot, "token": token})


@require_POST
@_can("robot.change_robot")
def robot_token_revoke(request, pk):
    robot = get_object_or_404(Robot, pk=pk)
    robot.revoke_token()
    messages.success(request, f"Revoked the token of {robot}: it can no longer connect.")
    return redirect("dashboard-robots")
