"""A guard against a fault of Celery 5.7.0 with kombu 5.7.0 that kills a worker when its broker
restarts.

When the connection to Redis drops, the worker's consumer calls ``connection.collect()``, which
detaches the transport, then ``connection.close()``, which closes the default channel a second
time. The Redis channel then gives its unacknowledged messages back through the detached
transport and raises ``AttributeError`` ('NoneType' object has no attribute 'hostname'), which is
no connection error, so nothing catches it: "Unrecoverable error", and the worker exits. It
happens whenever the worker holds an unacknowledged message at that moment: an ``acks_late``
task running in one pool process (RNA's perception tasks), a countdown or ETA task. No release
has the fix yet (celery 5.7.0 is the newest).

With the guard, a connection whose transport ``collect()`` detached drops its channel instead of
closing it again: the worker reconnects, and the messages that channel held go back to the queue
after the visibility timeout (``RNA_TASK_REDELIVERY_S``), as a killed worker's do; every task of
RNA is safe to run twice.
"""

from kombu import Connection

_original_close = Connection._do_close_self


def _do_close_self(self) -> None:
    if self._transport is None:
        # collect() ran: nothing is left to close, and closing the channel again would try the
        # broker through the detached transport.
        self._default_channel = None
        self._connection = None
        self.declared_entities.clear()
        return
    _original_close(self)


def guard() -> None:
    """Install the guard (idempotent)."""
    Connection._do_close_self = _do_close_self
