"""A live daphne server for tests, forked safely from a test process that has used threads."""

from concurrent.futures import ThreadPoolExecutor

from asgiref.sync import SyncToAsync
from channels.testing import ChannelsLiveServerTestCase
from channels.testing.live import set_database_connection
from daphne.testing import DaphneProcess
from django.conf import settings


def _fresh_child():
    # The forked server inherits asgiref's one-thread executor without its thread; a sync
    # call queued there would wait for ever and time the WebSocket handshake out.
    SyncToAsync.single_thread_executor = ThreadPoolExecutor(max_workers=1)
    set_database_connection()


class ForkSafeDaphneProcess(DaphneProcess):
    def __init__(self, host, get_application, **kwargs):
        kwargs["setup"] = _fresh_child
        # Daphne's WebSocket size limits as production sets them (robot.link.limits).
        size = settings.ROBOT_SOCKET_MAX_BYTES
        kwargs["kwargs"] = {"websocket_max_message_size": size, "websocket_max_frame_size": size}
        super().__init__(host, get_application, **kwargs)


class LiveServerTestCase(ChannelsLiveServerTestCase):
    ProtocolServerProcess = ForkSafeDaphneProcess
    # Pages' JS and CSS from the source folders (a fresh clone has no collected static files).
    serve_static = True


def a_ward_with_a_robot_and_its_patient(number: int, **patient_fields):
    """Roles, the baseline rule base, and Ward N with robot RN serving patient MRN-N00N.

    Returns (robot, its token, the patient).
    """
    from dashboard.roles import sync_roles
    from robot.knowledge.rule_bases import ensure_baseline
    from robot.models import Patient, Robot, Ward

    sync_roles()
    ensure_baseline()
    ward = Ward.objects.create(name=f"Ward {number}")
    robot = Robot.objects.create(name=f"R{number}", serial=f"D2-000{number}", ward=ward)
    patient = Patient.objects.create(
        hospital_id=f"MRN-{number}00{number}",
        full_name=patient_fields.pop("full_name", "Ada Byrne"),
        date_of_birth="1950-01-01",
        ward=ward,
        room=str(number),
        assigned_robot=robot,
        **patient_fields,
    )
    return robot, robot.issue_token(), patient
