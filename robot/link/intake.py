"""What the robot link does with the database: plain functions the consumer calls in a thread."""

import datetime
import time
import uuid

from django.conf import settings
from django.core.files.base import ContentFile
from django.db import IntegrityError, transaction
from django.utils import timezone

from robot.link import commands
from robot.link.clock import observation_time
from robot.link.protocol import ObservationMessage, ProtocolError
from robot.models import Observation, Patient, Robot, RobotCommand, RobotSession, Visit
from robot.perception.voice import PcmError, pcm_wav
from robot.task_queue import enqueue
from robot.tasks import process_observation


def start_session(robot: Robot, resume_key: str | None, address: str, capabilities: dict):
    """The robot's session: resumed when it reconnects in time with its key, else a new one."""
    now = timezone.now()
    horizon = now - datetime.timedelta(seconds=settings.ROBOT_SESSION_RESUME_S)
    session = None
    if resume_key:
        session = (
            RobotSession.objects.filter(robot=robot, key=resume_key)
            .exclude(ended_at__lt=horizon)
            .first()
        )
    if session is None:
        session = RobotSession(robot=robot, key=uuid.uuid4().hex)
    session.ended_at = None
    session.last_seen = now
    session.address = address
    session.capabilities = capabilities
    session.save()
    Robot.objects.filter(pk=robot.pk).update(last_seen=now)
    return session


def end_session(session_id: int) -> None:
    RobotSession.objects.filter(pk=session_id).update(ended_at=timezone.now())


def seen(robot_id: int, session_id: int, token_hash: str | None) -> bool:
    """Keep the robot's ``last_seen`` fresh; False when its token is no longer the one it
    signed in with (revoked, or a new one issued)."""
    now = timezone.now()
    current = Robot.objects.filter(pk=robot_id, token_hash=token_hash).update(last_seen=now)
    RobotSession.objects.filter(pk=session_id).update(last_seen=now)
    return bool(current)


def token_is_current(robot_id: int, token_hash: str | None) -> bool:
    return Robot.objects.filter(pk=robot_id, token_hash=token_hash).exists()


def notice_ref(robot_id: int, observation_id: int) -> str | None:
    """The id of the robot's message that brought this observation, for its notices."""
    found = Observation.objects.filter(pk=observation_id, robot_id=robot_id)
    return found.values_list("message_id", flat=True).first()


def open_visit(robot: Robot) -> Visit | None:
    return Visit.objects.filter(robot=robot, ended_at__isnull=True).order_by("-started_at").first()


@transaction.atomic
def start_visit(robot: Robot, hospital_id: str | None) -> Visit:
    if not hospital_id:
        raise ProtocolError("bad_message", "patient: a visit starts with the patient's identifier")
    patient = Patient.objects.filter(
        hospital_id=hospital_id.strip().upper(), ward_id=robot.ward_id
    ).first()
    if patient is None:
        raise ProtocolError(
            "unknown_patient", f"no patient {hospital_id!r} on this robot's ward", "patient"
        )
    Visit.objects.filter(robot=robot, ended_at__isnull=True).update(ended_at=timezone.now())
    return Visit.objects.create(robot=robot, patient=patient)


def last_ts(visit: Visit | None) -> float | None:
    """The time of the visit's latest observation: later ones are never stored earlier."""
    if visit is None:
        return None
    latest = visit.observations.order_by("-ts").values_list("ts", flat=True).first()
    return latest.timestamp() if latest else None


def end_visit(robot: Robot) -> int:
    return Visit.objects.filter(robot=robot, ended_at__isnull=True).update(ended_at=timezone.now())


def store_observation(
    robot: Robot,
    session: RobotSession,
    visit: Visit,
    message: ObservationMessage,
    jpeg: bytes | None,
    received: float | None = None,
    last_ts: float | None = None,
) -> Observation:
    """Store one observation as the robot sent it and queue it for the workers once committed.

    The link reads nothing itself: a frame and a PCM chunk are kept as they came until
    perception has read them (robot.pipeline). Its time is the robot's within the clock's
    tolerance of ``received`` (the server's clock when the message came, now by default), else
    the server's, and never earlier than ``last_ts``, the visit's latest observation
    (robot.link.clock).
    """
    timing = observation_time(
        message.ts,
        time.time() if received is None else received,
        last_ts,
        settings.ROBOT_CLOCK_AHEAD_S,
        settings.ROBOT_CLOCK_BEHIND_S,
    )
    audio = None
    if message.pcm is not None:
        try:
            audio = pcm_wav(message.pcm)
        except PcmError as error:
            raise ProtocolError("bad_message", str(error), "pcm.samples", message.id) from None
    emotions = {
        modality: {**estimate.model_dump(), "source": "client"}
        for modality, estimate in message.emotions.items()
    }
    observation = Observation(
        robot=robot,
        visit=visit,
        session=session,
        seq=message.seq,
        message_id=message.id,
        ts=datetime.datetime.fromtimestamp(timing.ts, tz=datetime.UTC),
        robot_ts=datetime.datetime.fromtimestamp(message.ts, tz=datetime.UTC),
        clock=timing.note,
        sound_db=message.sound_db,
        head_pitch=message.head_pitch,
        distance_cm=message.distance_cm,
        user_action=message.action or "",
        emotions=emotions,
        environment=dict(message.environment),
        frame_kind=message.frame if jpeg else "",
    )
    try:
        with transaction.atomic():
            if jpeg:
                observation.frame.save(
                    f"{robot.serial}-{message.seq}.jpg", ContentFile(jpeg), save=False
                )
            if audio:
                observation.audio.save(
                    f"{robot.serial}-{message.seq}.wav", ContentFile(audio), save=False
                )
            observation.save()
            enqueue(process_observation, observation.pk)
    except IntegrityError:
        for stored in (observation.frame, observation.audio):
            if stored:
                stored.delete(save=False)
        raise ProtocolError(
            "duplicate", f"observation seq {message.seq} was already received", "seq", message.id
        ) from None
    return observation


def command_payload(robot_id: int, key: str) -> dict | None:
    """The command as sent to the robot, or None when it is not the robot's or has expired."""
    command = RobotCommand.objects.filter(robot_id=robot_id, key=key).first()
    return _sent(command) if command is not None else None


def pending_payloads(robot: Robot) -> list[dict]:
    return [payload for command in commands.pending_for(robot) if (payload := _sent(command))]


def _sent(command: RobotCommand) -> dict | None:
    if command.expires_at <= timezone.now():
        return None
    RobotCommand.objects.filter(pk=command.pk, sent_at__isnull=True).update(sent_at=timezone.now())
    return {
        "id": command.key,
        "name": command.name,
        "args": command.args,
        "expires_at": command.expires_at.timestamp(),
        "hold_until": command.hold_until.timestamp() if command.hold_until else None,
    }


def update_telemetry(robot_id: int, fields: dict) -> None:
    Robot.objects.filter(pk=robot_id).update(last_seen=timezone.now(), **fields)
