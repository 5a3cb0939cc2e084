"""A busy ward: the frames waiting from several robots are read together, one network pass.

What a nurse relies on: a frame read in a batch is read exactly as it would be alone, each
visit's frames are still decided in the robot's order, and one frame that fails does not
take the others' decisions with it.
"""

import threading

import pytest
from django.core.files.base import ContentFile
from django.db import close_old_connections, connection, transaction

from robot import events, pipeline
from robot.models import Decision, Observation, Patient, Robot, Visit, VisitState
from robot.perception.reader import Frame, perceive_frame, perceive_frames
from robot.perception.registry import active_expression_model
from robot.tasks import process_observation
from robot.tooling.simulator import FaceCamera
from tests.cognition import observe

pytestmark = pytest.mark.django_db

CAMERA = FaceCamera()


@pytest.fixture(autouse=True)
def batches_of_eight(settings):
    # The default where one reader serves the ward (in process); Celery workers default to 1.
    settings.PERCEPTION_BATCH = 8


def visit_of_another_robot(ward, number: int) -> Visit:
    robot = Robot.objects.create(name=f"R{number}", serial=f"D2-{number:04d}", ward=ward)
    patient = Patient.objects.create(
        hospital_id=f"MRN-{2000 + number}",
        full_name=f"Patient {number}",
        date_of_birth="1940-01-01",
        ward=ward,
    )
    return Visit.objects.create(robot=robot, patient=patient)


def waiting_frame(visit, seconds: float, jpeg: bytes | None = None) -> Observation:
    """A stored frame of the visit's robot that no worker has read yet."""
    observation = observe(visit, seconds, face=None, head=None)
    if jpeg is not None:
        observation.frame.save(f"frame-{observation.pk}.jpg", ContentFile(jpeg), save=False)
        observation.frame_kind = "frame"
        observation.save(update_fields=["frame", "frame_kind"])
    return observation


def status(observation) -> str:
    return Observation.objects.get(pk=observation.pk).status


@pytest.fixture
def network_passes():
    """The size of each batch the expression network reads, in order."""
    sizes = []
    hook = active_expression_model().network.register_forward_hook(
        lambda module, inputs, output: sizes.append(inputs[0].shape[0])
    )
    yield sizes
    hook.remove()


@pytest.fixture
def ward_of_three(visit, ward):
    """Three robots, each with a face frame waiting; the first robot's was stored first."""
    visits = [visit, visit_of_another_robot(ward, 2), visit_of_another_robot(ward, 3)]
    frames = [
        waiting_frame(visits[0], 0.0, CAMERA.jpeg(60)),
        waiting_frame(visits[1], 0.05, CAMERA.jpeg(60, "distressed")),
        waiting_frame(visits[2], 0.1, CAMERA.jpeg(80)),
    ]
    return visits, frames


def test_each_robots_waiting_face_goes_through_the_network_in_one_pass(
    ward_of_three, network_passes
):
    _, frames = ward_of_three
    first_decision = process_observation.apply(args=[frames[0].pk]).get()

    assert network_passes == [3]
    assert [status(o) for o in frames] == ["decided"] * 3
    decisions = [Decision.objects.get(observation=o) for o in frames]
    assert first_decision == decisions[0].pk
    for decision in decisions:
        assert decision.perception["frame"]["status"] == "face"
        assert decision.perception["frame"]["batch"] == 3
        assert "expression" in decision.timings_ms
    # The smiling patients read as happy, the distressed one (mouth hidden) does not.
    assert decisions[0].perception["distribution"]["happiness"] > 0.9
    assert decisions[1].perception["distribution"]["happiness"] < 0.5
    # The others' own tasks, when a worker takes them, find their decisions made.
    for observation, decision in zip(frames[1:], decisions[1:], strict=True):
        assert process_observation.apply(args=[observation.pk]).get() == decision.pk
    assert Decision.objects.count() == 3
    assert network_passes == [3]


def test_the_task_of_a_shed_frame_ends_at_once_and_reads_no_other(ward_of_three, network_passes):
    _, frames = ward_of_three
    Observation.objects.filter(pk=frames[0].pk).update(status="shed")
    assert process_observation.apply(args=[frames[0].pk]).get() is None
    assert [status(o) for o in frames] == ["shed", "pending", "pending"]
    assert network_passes == []


def test_a_face_read_in_a_batch_is_read_exactly_as_it_would_be_alone():
    jpegs = [CAMERA.jpeg(60), CAMERA.jpeg(60, "distressed"), CAMERA.jpeg(120)]
    together = perceive_frames([Frame(jpeg) for jpeg in jpegs])
    for jpeg, in_batch in zip(jpegs, together, strict=True):
        alone = perceive_frame(jpeg)
        assert in_batch.frame["box"] == alone.frame["box"]
        for emotion, p in alone.face["probabilities"].items():
            assert in_batch.face["probabilities"][emotion] == pytest.approx(p, abs=1e-5)
        assert in_batch.head_pitch == pytest.approx(alone.head_pitch)
    assert "batch" not in alone.frame


def test_frames_without_a_face_or_unreadable_keep_their_place_in_the_batch():
    jpegs = [CAMERA.jpeg(60), b"\xff\xd8 not a jpeg", CAMERA.jpeg(1000), CAMERA.jpeg(60)]
    read = perceive_frames([Frame(jpeg) for jpeg in jpegs])
    assert [p.frame["status"] for p in read] == ["face", "bad_jpeg", "no_face", "face"]
    assert read[0].frame["batch"] == read[3].frame["batch"] == 2
    assert read[1].face is None and "not a decodable JPEG" in read[1].frame["message"]


def read_and_decide(observation_id: int):
    return pipeline.run(observation_id)[0]


def test_only_each_other_robots_next_frame_joins_and_visits_stay_in_order(visit, ward):
    second = visit_of_another_robot(ward, 2)
    mine_first = waiting_frame(visit, 0.0, CAMERA.jpeg(60))
    mine_next = waiting_frame(visit, 0.2, CAMERA.jpeg(60))
    theirs_first = waiting_frame(second, 0.05, CAMERA.jpeg(60))
    theirs_next = waiting_frame(second, 0.25, CAMERA.jpeg(60))

    read_and_decide(mine_first.pk)
    assert [status(o) for o in (mine_first, mine_next, theirs_first, theirs_next)] == [
        "decided",
        "pending",
        "decided",
        "pending",
    ]
    # The robots' next frames are decided after, in order: none refused as out of order.
    read_and_decide(theirs_next.pk)
    read_and_decide(mine_next.pk)
    assert Observation.objects.filter(status="decided").count() == 4
    assert not Observation.objects.filter(status="refused").exists()


def test_a_visit_waiting_without_a_frame_is_served_in_the_round_without_a_network_pass(
    visit, ward, network_passes
):
    mine = waiting_frame(visit, 0.0, CAMERA.jpeg(60))
    sound_only = waiting_frame(visit_of_another_robot(ward, 2), 0.05)
    read_and_decide(mine.pk)
    assert (status(mine), status(sound_only)) == ("decided", "decided")
    assert network_passes == [1]


def test_the_batch_holds_at_most_the_configured_frames(ward_of_three, settings, network_passes):
    _, frames = ward_of_three
    settings.PERCEPTION_BATCH = 2
    read_and_decide(frames[0].pk)
    # The visits served longest ago (here: never, in the order they began) join first.
    assert [status(o) for o in frames] == ["decided", "decided", "pending"]
    settings.PERCEPTION_BATCH = 1
    read_and_decide(frames[2].pk)
    assert network_passes == [2, 1]


def test_a_frame_that_fails_in_the_batch_is_refused_alone_with_the_reason(ward_of_three):
    visits, frames = ward_of_three
    failing_visit = visits[1].pk

    def fail_for_one_visit(sender, decision, **kwargs):
        if decision.visit_id == failing_visit:
            raise RuntimeError("a listener of this visit's decisions failed")

    events.decision_made.connect(fail_for_one_visit)
    try:
        decision = read_and_decide(frames[0].pk)
    finally:
        events.decision_made.disconnect(fail_for_one_visit)
    assert decision.observation_id == frames[0].pk
    assert [status(o) for o in frames] == ["decided", "refused", "decided"]
    assert not Decision.objects.filter(visit_id=failing_visit).exists()
    refused = Observation.objects.get(pk=frames[1].pk)
    assert refused.refusal.startswith("could not be decided: RuntimeError: a listener")
    # Its visit goes on: the robot's next frame is decided.
    later = waiting_frame(visits[1], 0.4, CAMERA.jpeg(60))
    assert process_observation.apply(args=[later.pk]).get() is not None


def _hold_in_another_worker(visits, inside, release, failing=False):
    """Hold the visits' turns open in a thread, as another worker reading them would."""

    def hold():
        try:
            with transaction.atomic():
                locked = list(
                    VisitState.objects.select_for_update().filter(visit__in=visits).order_by("pk")
                )
                inside.append([state.visit_id for state in locked])
                release.wait(timeout=30)
                if failing:
                    raise RuntimeError("the worker died")
        except RuntimeError:
            pass
        finally:
            close_old_connections()

    return threading.Thread(target=hold)


def _in_a_worker(observation):
    def work():
        try:
            read_and_decide(observation.pk)
        finally:
            close_old_connections()

    return threading.Thread(target=work)


@pytest.fixture
def waits_fail_fast():
    """On PostgreSQL, a wait for a lock fails after 5 s instead of hanging the test."""
    if connection.vendor != "postgresql":
        pytest.skip("row locks that others pass over are PostgreSQL's")
    with connection.cursor() as cursor:
        cursor.execute("SET lock_timeout = '5s'")
    yield
    with connection.cursor() as cursor:
        cursor.execute("RESET lock_timeout")


@pytest.mark.services
@pytest.mark.django_db(transaction=True)
def test_a_visit_another_worker_is_reading_is_passed_over(ward_of_three, waits_fail_fast):
    visits, frames = ward_of_three
    inside, release = [], threading.Event()
    worker = _hold_in_another_worker([visits[1]], inside, release)
    worker.start()
    try:
        while not inside and worker.is_alive():
            worker.join(timeout=0.05)
        assert inside[0] == [visits[1].pk]
        read_and_decide(frames[0].pk)
        statuses = [status(o) for o in frames]
    finally:
        release.set()
        worker.join(timeout=30)
    # Robot 2's visit is the other worker's; this one took robot 3's with its own.
    assert statuses == ["decided", "pending", "decided"]


@pytest.mark.services
@pytest.mark.django_db(transaction=True)
def test_a_frames_own_task_waits_for_the_worker_holding_its_visit_and_then_reads_it(
    ward_of_three, waits_fail_fast
):
    visits, frames = ward_of_three
    inside, release = [], threading.Event()
    worker = _hold_in_another_worker(visits, inside, release, failing=True)
    worker.start()
    waiting = _in_a_worker(frames[1])
    try:
        while not inside and worker.is_alive():
            worker.join(timeout=0.05)
        assert inside[0] == [v.pk for v in visits]
        waiting.start()
        waiting.join(timeout=1)
        # Nothing else to take: it waits for the visit rather than spinning.
        assert waiting.is_alive()
    finally:
        release.set()
        worker.join(timeout=30)
        waiting.join(timeout=30)
    # That worker died before deciding: the waiting task read the frame.
    assert status(frames[1]) == "decided"


@pytest.mark.services
@pytest.mark.django_db(transaction=True)
def test_a_robots_next_frame_waits_while_another_worker_reads_its_earlier_one(
    visit, ward, waits_fail_fast
):
    second = visit_of_another_robot(ward, 2)
    mine = waiting_frame(visit, 0.0, CAMERA.jpeg(60))
    theirs_first = waiting_frame(second, 0.05, CAMERA.jpeg(60))
    theirs_next = waiting_frame(second, 0.25, CAMERA.jpeg(60))
    inside, release = threading.Event(), threading.Event()

    def hold_the_first_decision_open(sender, decision, **kwargs):
        if decision.observation_id == mine.pk:
            inside.set()
            release.wait(timeout=30)

    events.decision_made.connect(hold_the_first_decision_open)
    batch, next_frame = _in_a_worker(mine), _in_a_worker(theirs_next)
    try:
        batch.start()
        assert inside.wait(timeout=30)
        # The other worker's round holds robot 2's visit, its first frame still undecided.
        next_frame.start()
        next_frame.join(timeout=1)
        waited = next_frame.is_alive()
    finally:
        release.set()
        batch.join(timeout=30)
        next_frame.join(timeout=30)
        events.decision_made.disconnect(hold_the_first_decision_open)
    assert waited
    assert [status(o) for o in (mine, theirs_first, theirs_next)] == ["decided"] * 3
    first, after = (Decision.objects.get(observation=o) for o in (theirs_first, theirs_next))
    assert first.decided_at < after.decided_at
