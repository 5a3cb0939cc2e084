"""The page a Double 2's iPad opens to become the robot (camera, microphone and face)."""

from django.shortcuts import render
from django.views.decorators.http import require_safe


@require_safe
def robot_client(request):
    # No sign-in: the robot proves itself with its token over the WebSocket, and the page
    # carries nothing of the ward's; its settings live only in the iPad's own storage.
    return render(request, "robot/client.html")
