"""The browser robot client at /robot/client/: headless Chromium against a live daphne server.

Chromium's fake camera and microphone are the robot's senses; tasks run in-process inside
the server (the embedded default), so observations become decisions and commands.
"""

import asyncio
import multiprocessing
import os
import threading
import time
from concurrent.futures import Future
from functools import partial

from channels.db import database_sync_to_async
from django.conf import settings
from django.urls import reverse

from robot.link import commands
from robot.models import Decision, Observation, Robot, RobotCommand
from tests.browser import expect, start_chromium, stop_chromium
from tests.live import (
    ForkSafeDaphneProcess,
    LiveServerTestCase,
    a_ward_with_a_robot_and_its_patient,
)
from tests.workers import real_worker

# A folder to keep screenshots of the page in, for a person to look at.
SCREENSHOTS = os.environ.get("RNA_CLIENT_SCREENSHOTS")


def issue_command(robot_id: int, name: str, args: dict, hold_s: float | None = None) -> int:
    return commands.issue(Robot.objects.get(pk=robot_id), name, args, hold_s=hold_s).pk


def drop_robot_links() -> int:
    """Cut the robots' TCP connections as a failing Wi-Fi would: no closing handshake."""
    from twisted.internet import reactor

    server = multiprocessing.current_process().server
    robots = [
        protocol
        for protocol in list(server.connections)
        if getattr(protocol, "path", b"") == b"/ws/robot/"
        and protocol.transport is not None
        and protocol.state == protocol.STATE_OPEN
    ]
    for protocol in robots:
        reactor.callFromThread(protocol.transport.abortConnection)
    return len(robots)


def frame_start(observation_id: int) -> bytes:
    with Observation.objects.get(pk=observation_id).frame.open("rb") as frame:
        return frame.read(3)


def _start_on_loop(function, args: tuple, done: Future) -> None:
    # From the server's event loop, like a consumer: the command's group_send then reaches
    # the in-process channel layer that the robot's socket listens on.
    call = asyncio.ensure_future(database_sync_to_async(function)(*args))
    call.add_done_callback(done.set_result)


def _serve_calls(line) -> None:
    """In the server: run each function sent over ``line`` as the server's own code would."""
    from twisted.internet import reactor

    while True:
        try:
            function, args = line.recv()
        except EOFError:
            return
        done = Future()
        reactor.callFromThread(_start_on_loop, function, args, done)
        finished = done.result()
        error = finished.exception()
        line.send(("error", repr(error)) if error else ("ok", finished.result()))


def _set_up_server(fresh_child, line) -> None:
    fresh_child()
    threading.Thread(target=_serve_calls, args=(line,), daemon=True).start()


class CommandableDaphneProcess(ForkSafeDaphneProcess):
    """The live server, with a line over which a test runs a function inside it.

    In the embedded mode the channel layer lives in the server's process, so a command
    issued in the test's own process would be stored but never reach the robot's socket.
    """

    def __init__(self, host, get_application, **kwargs):
        super().__init__(host, get_application, **kwargs)
        self.line, server_end = multiprocessing.Pipe()
        self.setup = partial(_set_up_server, self.setup, server_end)

    def call(self, function, *args, timeout: float = 10.0):
        self.line.send((function, args))
        if not self.line.poll(timeout):
            raise TimeoutError(f"the server did not answer {function.__name__} in {timeout} s")
        status, value = self.line.recv()
        if status != "ok":
            raise AssertionError(f"{function.__name__} failed in the server: {value}")
        return value


def eventually(check, timeout: float = 10.0, every: float = 0.1):
    """The check's first truthy answer within ``timeout`` seconds, else its last one."""
    deadline = time.monotonic() + timeout
    while True:
        answer = check()
        if answer or time.monotonic() >= deadline:
            return answer
        time.sleep(every)


def test_the_client_page_needs_no_sign_in_and_shows_nothing_of_the_ward(client, robot, patient):
    response = client.get(reverse("robot-client"))
    assert response.status_code == 200
    page = response.content.decode()
    assert "robot/client.js" in page and "Connect" in page
    assert robot.serial not in page and patient.hospital_id not in page
    assert patient.full_name not in page
    assert client.post(reverse("robot-client")).status_code == 405


class BrowserRobotClient(LiveServerTestCase):
    ProtocolServerProcess = CommandableDaphneProcess

    def setUp(self):
        # Playwright's sync API runs an event loop in this thread; the ORM calls of these
        # tests are still plain synchronous ones, between browser steps.
        os.environ["DJANGO_ALLOW_ASYNC_UNSAFE"] = "true"
        self.addCleanup(os.environ.pop, "DJANGO_ALLOW_ASYNC_UNSAFE", None)
        self.robot, self.token, self.patient = a_ward_with_a_robot_and_its_patient(
            9, full_name="Iris Doyle", consent_to_recording=True
        )
        if not settings.TASKS_IN_PROCESS:
            # With REDIS_URL the server queues observations for workers: give it a real one.
            self.enterContext(real_worker(settings.CELERY_BROKER_URL, ["perception"]))
        self.playwright, self.browser = start_chromium()
        self.addCleanup(stop_chromium, self.playwright, self.browser)
        self.page = self.browser.new_page(viewport={"width": 1024, "height": 768})
        self.page_errors = []
        self.page.on("pageerror", lambda error: self.page_errors.append(str(error)))
        self.sockets = []
        self.page.on("websocket", lambda socket: self.sockets.append(socket.url))

    def open_the_robot(self, token: str | None = None, fps: str = "2"):
        self.page.goto(self.live_server_url + reverse("robot-client"))
        self.page.get_by_label("Robot serial").fill(self.robot.serial)
        self.page.get_by_label("Robot token").fill(token or self.token)
        self.page.get_by_label("Patient's hospital identifier").fill(self.patient.hospital_id)
        self.page.get_by_label("Frames per second").fill(fps)
        self.screenshot("setup")
        self.page.get_by_role("button", name="Connect").click()

    def issue(self, name: str, args: dict, hold_s: float | None = None) -> RobotCommand:
        """``robot.link.commands.issue`` run inside the live server, as an operator's view would."""
        pk = self._server_process.call(issue_command, self.robot.pk, name, args, hold_s)
        return RobotCommand.objects.get(pk=pk)

    def screenshot(self, name: str) -> None:
        if SCREENSHOTS:
            self.page.screenshot(path=os.path.join(SCREENSHOTS, f"{name}.png"))

    def connected(self):
        expect(self.page.locator("body")).to_have_attribute(
            "data-connection", "connected", timeout=10_000
        )
        expect(self.page.locator("#connection")).to_have_text("Connected")

    def test_the_page_connects_with_the_robots_token_and_streams_camera_frames(self):
        self.open_the_robot(fps="4")
        self.connected()
        assert eventually(lambda: Observation.objects.exists())
        # Recorded frames are kept (the patient consented), so the JPEG itself can be read.
        self.issue("record", {"action": "start"})
        expect(self.page.get_by_text("Recording")).to_be_visible()
        assert eventually(lambda: Observation.objects.exclude(frame="").count() >= 3)
        assert eventually(lambda: Decision.objects.count() >= 3)
        observations = list(Observation.objects.all())
        assert all(o.frame_kind == "frame" and o.sound_db is not None for o in observations)
        assert all(0 <= o.sound_db <= 140 for o in observations)
        # The frame files are the server's (its MEDIA_ROOT), so it reads one back.
        kept = Observation.objects.exclude(frame="").first()
        assert self._server_process.call(frame_start, kept.pk) == b"\xff\xd8\xff"
        session = self.robot.sessions.get()
        assert session.capabilities["client"] == "rna-ipad"
        assert session.capabilities["frame_width"] >= 16
        expect(self.page.locator("#problem")).to_be_hidden()  # no error from the server
        assert self.page_errors == []
        self.screenshot("streaming")

    def test_an_express_smile_command_turns_the_face_to_a_smile_and_is_acknowledged(self):
        self.open_the_robot()
        self.connected()
        expect(self.page.locator("body")).to_have_attribute("data-expression", "neutral")
        command = self.issue("express", {"expression": "smile"})
        expect(self.page.locator("body")).to_have_attribute("data-expression", "smile")
        expect(self.page.locator("#expression")).to_have_text("The robot is smiling.")
        assert eventually(lambda: RobotCommand.objects.get(pk=command.pk).acked_at is not None)

    def test_a_speak_command_is_spoken_and_shown_in_words(self):
        self.open_the_robot()
        self.connected()
        command = self.issue("speak", {"text": "I have asked a nurse to come and see you."})
        caption = self.page.locator("#caption")
        expect(caption).to_have_text("I have asked a nurse to come and see you.")
        assert eventually(lambda: RobotCommand.objects.get(pk=command.pk).acked_at is not None)
        self.issue("express", {"expression": "smile"})
        expect(self.page.locator("body")).to_have_attribute("data-expression", "smile")
        self.screenshot("smiling")

    def test_a_wrong_token_shows_a_refusal_in_words_and_the_page_stops_reconnecting(self):
        self.open_the_robot(token="not-the-robots-token")
        body = self.page.locator("body")
        expect(body).to_have_attribute("data-connection", "refused", timeout=10_000)
        expect(self.page.locator("#connection")).to_contain_text("Refused")
        self.page.wait_for_timeout(2000)  # three backoffs' worth: no new attempt
        expect(body).to_have_attribute("data-connection", "refused")
        assert len(self.sockets) == 1
        self.screenshot("refused")
        assert not self.robot.sessions.exists()

    def test_a_drive_command_moves_the_simulated_base_which_stops_by_its_deadman(self):
        self.open_the_robot()
        self.connected()
        body = self.page.locator("body")
        command = self.issue("drive", {"throttle": 0.5, "turn": 0}, hold_s=1.0)
        expect(body).to_have_attribute("data-moving", "true", timeout=3_000)
        expect(body).to_have_attribute("data-moving", "false", timeout=3_000)
        stopped_at = float(body.get_attribute("data-x"))
        # About 1 s of resends plus the last one's 0.5 s at 25 cm/s; then no further movement.
        assert 20 <= stopped_at <= 50, stopped_at
        self.page.wait_for_timeout(500)
        assert float(body.get_attribute("data-x")) == stopped_at
        expect(self.page.locator("#drive")).to_contain_text("stopped")
        assert RobotCommand.objects.get(pk=command.pk).acked_at is not None
        # The heartbeat (every 5 s) is answered, and the page reports the round trip and base.
        robot = eventually(
            lambda: Robot.objects.filter(pk=self.robot.pk, rtt_ms__isnull=False).first()
        )
        assert robot is not None and robot.kickstand == "retracted"
        expect(self.page.locator("#problem")).to_be_hidden()

    def test_a_dropped_link_reconnects_with_backoff_and_resumes_its_session(self):
        self.open_the_robot()
        self.connected()
        first = self.robot.sessions.get()
        assert self._server_process.call(drop_robot_links) == 1
        expect(self.page.locator("#connection")).to_contain_text("reconnecting in")
        self.connected()
        assert len(self.sockets) == 2
        resumed = self.robot.sessions.get()
        assert resumed.key == first.key
        before = Observation.objects.filter(session=resumed).count()
        assert eventually(lambda: Observation.objects.filter(session=resumed).count() > before)
