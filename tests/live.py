"""A live daphne server for tests, forked safely from a test process that has used threads."""

from concurrent.futures import ThreadPoolExecutor

from asgiref.sync import SyncToAsync
from channels.testing import ChannelsLiveServerTestCase
from channels.testing.live import set_database_connection
from daphne.testing import DaphneProcess


def _fresh_child():
    # The forked server inherits asgiref's one-thread executor without its thread; a sync
    # call queued there would wait for ever and time the WebSocket handshake out.
    SyncToAsync.single_thread_executor = ThreadPoolExecutor(max_workers=1)
    set_database_connection()


class ForkSafeDaphneProcess(DaphneProcess):
    def __init__(self, host, get_application, **kwargs):
        kwargs["setup"] = _fresh_child
        super().__init__(host, get_application, **kwargs)


class LiveServerTestCase(ChannelsLiveServerTestCase):
    ProtocolServerProcess = ForkSafeDaphneProcess
    serve_static = False
