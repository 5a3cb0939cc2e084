"""ASGI entry point: HTTP pages, browsers' WebSockets and robots' WebSocket."""

import os

from django.core.asgi import get_asgi_application

os.environ.setdefault("DJANGO_SETTINGS_MODULE", "rna_site.settings")
django_asgi_app = get_asgi_application()

# Imported after Django is set up: the consumers reach the models.
from channels.auth import AuthMiddlewareStack  # noqa: E402
from channels.routing import ProtocolTypeRouter, URLRouter  # noqa: E402
from channels.security.websocket import AllowedHostsOriginValidator  # noqa: E402

from dashboard.routing import websocket_urlpatterns as browser_sockets  # noqa: E402
from robot.link.consumer import RobotConsumer  # noqa: E402
from robot.task_queue import ServerLoopMiddleware  # noqa: E402

ROBOT_SOCKET = "/ws/robot/"


class SocketRouter:
    """Robots sign in with a token in their first message, not a session cookie, and native
    clients send no Origin header; browsers' sockets get the origin check and the session."""

    def __init__(self, robots, browsers):
        self.robots = robots
        self.browsers = browsers

    async def __call__(self, scope, receive, send):
        app = self.robots if scope["path"] == ROBOT_SOCKET else self.browsers
        return await app(scope, receive, send)


application = ServerLoopMiddleware(
    ProtocolTypeRouter(
        {
            "http": django_asgi_app,
            "websocket": SocketRouter(
                robots=RobotConsumer.as_asgi(),
                browsers=AllowedHostsOriginValidator(
                    AuthMiddlewareStack(URLRouter(browser_sockets))
                ),
            ),
        }
    )
)
