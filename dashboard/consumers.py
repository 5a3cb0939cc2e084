from channels.db import database_sync_to_async
from channels.generic.websocket import AsyncJsonWebsocketConsumer

from robot.events import ward_group
from robot.models import Ward

# Refused before the handshake completes; browsers see the connection fail.
CLOSE_FORBIDDEN = 4403


@database_sync_to_async
def _may_watch(user, ward_id: int) -> bool:
    return user.has_perm("robot.view_ward") and Ward.objects.filter(pk=ward_id).exists()


class WardConsumer(AsyncJsonWebsocketConsumer):
    """A nurse's live view of one ward: every ``ward.update`` of ``ward-<id>`` reaches it."""

    group_name: str | None = None

    async def connect(self):
        user = self.scope.get("user")
        ward_id = self.scope["url_route"]["kwargs"]["ward_id"]
        if user is None or not user.is_authenticated or not await _may_watch(user, ward_id):
            await self.close(code=CLOSE_FORBIDDEN)
            return
        self.group_name = ward_group(ward_id)
        await self.channel_layer.group_add(self.group_name, self.channel_name)
        await self.accept()

    async def disconnect(self, code):
        if self.group_name:
            await self.channel_layer.group_discard(self.group_name, self.channel_name)

    async def receive_json(self, content, **kwargs):
        # The ward view only listens; anything a browser sends is ignored.
        return

    async def ward_update(self, event):
        await self.send_json(event["payload"])
