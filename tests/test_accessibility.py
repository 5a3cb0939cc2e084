"""Every page people use passes axe-core with no serious or critical violation (Chromium).

axe-core is pinned in package.json and installed by ``make install`` / ``make test``; without
it the check skips on a laptop and fails in CI (RNA_REQUIRE_BROWSER=1). The Django admin is
Django's own and is not checked here.
"""

from django.core.files.base import ContentFile
from django.urls import reverse

from dashboard.models import Draft, ReplayRun, Survey
from robot.models import Visit
from robot.pipeline import decide
from tests.browser import axe_violations, expect
from tests.cognition import observe
from tests.pages import an_expert
from tests.robots import jpeg_of_a_face
from tests.test_pages_layout import PHONE, WALL, InChromium


class EveryPage(InChromium):
    def people(self):
        from tests.pages import a_nurse

        self.nurse = a_nurse(self.ward)
        self.expert = an_expert()
        calm = self.patients["calm"]
        Survey.objects.create(
            patient=calm,
            user_friendly=3,
            real_time=2,
            proper_results=3,
            comment="Friendly.",
            recorded_by=self.nurse,
        )
        self.recorded = Visit.objects.create(robot=calm.assigned_robot, patient=calm)
        for second in range(3):
            observation = observe(self.recorded, 100 + second)
            observation.frame.save(f"a11y-{second}.jpg", ContentFile(jpeg_of_a_face()))
            decide(observation.pk)

    def check(self, page, name: str) -> list[str]:
        return [
            f"{name}: {v['rule']} ({v['impact']}) {v['help']} at {v['where']}"
            for v in axe_violations(page)
        ]

    def test_no_page_has_a_serious_or_critical_violation(self):
        patient, calm = self.patients["alert"], self.patients["calm"]
        nurse_pages = {
            "sign-in": reverse("login"),
            "wards": reverse("dashboard-wards"),
            "ward board": reverse("dashboard-ward", args=[self.ward.pk]),
            "patient": patient.get_absolute_url(),
            "patients": reverse("dashboard-patients"),
            "new patient": reverse("dashboard-patient-new"),
            "edit patient": reverse("dashboard-patient-edit", args=[patient.pk]),
            "survey": reverse("dashboard-survey-new", args=[patient.pk]),
            "report": reverse("dashboard-patient-report", args=[calm.pk]),
            "recording": reverse("dashboard-recording", args=[calm.pk, self.recorded.pk]),
            "robots": reverse("dashboard-robots"),
            "robot": reverse("dashboard-robot", args=[patient.assigned_robot_id]),
            "surveys": reverse("dashboard-surveys"),
            "not found": "/patients/999999/",
            "not allowed": reverse("workbench-home"),
        }
        problems = []
        for viewport in (WALL, PHONE):
            page = None
            for name, path in nurse_pages.items():
                if page is None:
                    page = self.open(viewport, "nell", path)
                else:
                    page.goto(self.live_server_url + path)
                page.wait_for_load_state("networkidle")
                problems += self.check(page, f"{name} ({viewport['width']})")
        # A form with its errors, and the ward in wall-screen mode.
        page.goto(self.live_server_url + reverse("dashboard-patient-new"))
        page.get_by_role("button", name="Save").click()
        expect(page.locator(".field-error").first).to_be_visible()
        problems += self.check(page, "new patient with errors")
        page.goto(self.live_server_url + reverse("dashboard-ward", args=[self.ward.pk]))
        page.get_by_role("button", name="Wall screen").click()
        problems += self.check(page, "ward board, wall screen")

        page = self.open(WALL, "esme", reverse("workbench-home"))
        problems += self.check(page, "workbench")
        page.get_by_role("button", name="Start a draft").click()
        expect(page.locator("#surface-map .main-svg").first).to_be_visible(timeout=20_000)
        expect(page.locator("#sandbox-outputs tr")).to_have_count(3, timeout=20_000)
        problems += self.check(page, "draft")
        draft = Draft.objects.get()
        job = ReplayRun.objects.create(
            draft=draft,
            fcl="",
            patient=calm,
            start=self.recorded.started_at,
            end=self.recorded.started_at,
            created_by=self.expert,
        )
        expert_pages = {
            "weights": reverse("workbench-weights"),
            "global weights": reverse("workbench-weight-profile", args=[1]),
            "audit": reverse("workbench-audit"),
            "compare": reverse("workbench-diff"),
            "replay": reverse("workbench-replay", args=[job.pk]),
            "model quality": reverse("dashboard-models"),
        }
        from dashboard.workbench.weights import global_profile

        expert_pages["global weights"] = reverse(
            "workbench-weight-profile", args=[global_profile().pk]
        )
        for name, path in expert_pages.items():
            page.goto(self.live_server_url + path)
            page.wait_for_load_state("networkidle")
            problems += self.check(page, name)
        assert problems == [], "\n".join(problems)
