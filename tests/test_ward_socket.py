"""The ward's live socket: only signed-in staff who may see the ward are let in."""

import pytest

from robot.events import notify_ward_async
from tests.sockets import browser_socket

pytestmark = pytest.mark.django_db(transaction=True)


async def test_an_anonymous_socket_is_refused(ward):
    socket = await browser_socket(f"/ws/wards/{ward.pk}/")
    connected, code = await socket.connect()
    assert not connected
    assert code == 4403
    await socket.disconnect()


async def test_a_signed_in_user_without_a_role_is_refused(ward, nobody):
    socket = await browser_socket(f"/ws/wards/{ward.pk}/", nobody)
    connected, _ = await socket.connect()
    assert not connected
    await socket.disconnect()


async def test_a_socket_for_a_ward_that_does_not_exist_is_refused(nurse):
    socket = await browser_socket("/ws/wards/999/", nurse)
    connected, _ = await socket.connect()
    assert not connected
    await socket.disconnect()


async def test_a_socket_from_a_foreign_origin_is_refused(ward, nurse):
    socket = await browser_socket(f"/ws/wards/{ward.pk}/", nurse, origin=b"http://evil.example")
    connected, _ = await socket.connect()
    assert not connected
    await socket.disconnect()


async def test_a_nurse_hears_what_is_announced_on_her_ward(ward, nurse):
    socket = await browser_socket(f"/ws/wards/{ward.pk}/", nurse)
    connected, _ = await socket.connect()
    assert connected
    await notify_ward_async(ward.pk, "robot.online", {"robot": 7})
    assert await socket.receive_json_from(timeout=2) == {
        "kind": "robot.online",
        "data": {"robot": 7},
    }
    await socket.disconnect()


async def test_a_nurse_does_not_hear_other_wards(ward, nurse):
    socket = await browser_socket(f"/ws/wards/{ward.pk}/", nurse)
    await socket.connect()
    await notify_ward_async(ward.pk + 1, "robot.online", {"robot": 7})
    assert await socket.receive_nothing(timeout=0.3)
    await socket.disconnect()
