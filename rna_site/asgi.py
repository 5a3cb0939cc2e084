"""ASGI entry point: HTTP pages and the WebSockets of browsers (and, later, robots)."""

import os

from django.core.asgi import get_asgi_application

os.environ.setdefault("DJANGO_SETTINGS_MODULE", "rna_site.settings")
django_asgi_app = get_asgi_application()

# Imported after Django is set up: the consumers reach the models.
from channels.auth import AuthMiddlewareStack  # noqa: E402
from channels.routing import ProtocolTypeRouter, URLRouter  # noqa: E402
from channels.security.websocket import AllowedHostsOriginValidator  # noqa: E402

from dashboard.routing import websocket_urlpatterns as browser_sockets  # noqa: E402
from robot.queue import ServerLoopMiddleware  # noqa: E402

application = ServerLoopMiddleware(
    ProtocolTypeRouter(
        {
            "http": django_asgi_app,
            "websocket": AllowedHostsOriginValidator(
                AuthMiddlewareStack(URLRouter(browser_sockets))
            ),
        }
    )
)
