from channels.db import database_sync_to_async
from channels.generic.websocket import AsyncJsonWebsocketConsumer

from dashboard.access import may_see_ward
from robot.events import person_group, ward_group

# Refused before the handshake completes; browsers see the connection fail.
CLOSE_FORBIDDEN = 4403


@database_sync_to_async
def _may_watch(user, ward_id: int) -> bool:
    return user.has_perm("robot.view_ward") and may_see_ward(user, ward_id)


class WardConsumer(AsyncJsonWebsocketConsumer):
    """A nurse's live view of one ward: every ``ward.update`` of ``ward-<id>`` reaches it."""

    groups_joined: tuple[str, ...] = ()

    async def connect(self):
        user = self.scope.get("user")
        ward_id = self.scope["url_route"]["kwargs"]["ward_id"]
        if user is None or not user.is_authenticated or not await _may_watch(user, ward_id):
            await self.close(code=CLOSE_FORBIDDEN)
            return
        # The person's own group: an alert escalated to them reaches whichever ward they watch.
        self.groups_joined = (ward_group(ward_id), person_group(user.pk))
        for group in self.groups_joined:
            await self.channel_layer.group_add(group, self.channel_name)
        await self.accept()

    async def disconnect(self, code):
        for group in self.groups_joined:
            await self.channel_layer.group_discard(group, self.channel_name)

    async def receive_json(self, content, **kwargs):
        # The ward view only listens; anything a browser sends is ignored.
        return

    async def ward_update(self, event):
        await self.send_json(event["payload"])
