"""What a worker keeps of the knowledge base between decisions, and when it reads it again.

Every decision needs the facts in force on its ward, the patient's weights, the active rule base
and perception models, and whether any face is enrolled. They change only when an expert, an
administrator or a nurse's feedback changes them, so each process keeps what it read and checks
one row instead: the knowledge base's revision, a token written anew in the same transaction as
every change (the models' signals below, and the activations, which update rows in bulk, call
``changed``). A round of decisions reads the token once (``one_reading``).

A change rolled back rolls its token back with it, so no process keeps what was never committed;
a thread whose own change is not yet committed keeps nothing until its transaction ends. Without
the token row (an emptied database) nothing is kept.
"""

import contextvars
import threading
import uuid
from collections.abc import Callable, Hashable, Iterator
from contextlib import contextmanager
from typing import TypeVar

from django.db import connection, transaction
from django.db.models.signals import post_delete, post_save

from robot.models import (
    FaceEnrolment,
    KnowledgeFact,
    KnowledgeRevision,
    PerceptionModel,
    RuleBaseVersion,
    WeightProfile,
)

T = TypeVar("T")

REVISION_ROW = 1
_UNREAD = object()

_lock = threading.Lock()
_kept: dict[Hashable, object] = {}
_kept_token: uuid.UUID | None = None
_round_token: contextvars.ContextVar[object] = contextvars.ContextVar(
    "knowledge_revision", default=_UNREAD
)
_changing = threading.local()


def current() -> uuid.UUID | None:
    """The knowledge base's revision token, read once per round; None without the row."""
    token = _round_token.get()
    if token is _UNREAD:
        return _read_token()
    return token  # type: ignore[return-value]


def _read_token() -> uuid.UUID | None:
    return KnowledgeRevision.objects.filter(pk=REVISION_ROW).values_list("token", flat=True).first()


@contextmanager
def one_reading() -> Iterator[None]:
    """Within it, the revision is read once: a round of decisions checks it once, not per frame.
    Enter it outside the round's transaction."""
    reset = _round_token.set(_read_token())
    try:
        yield
    finally:
        _round_token.reset(reset)


def kept(key: Hashable, read: Callable[[], T]) -> T:
    """``read()``, kept by this process for as long as the knowledge base's revision stays."""
    global _kept_token
    if _changing_here():
        return read()
    token = current()
    if token is None:
        return read()
    with _lock:
        if token != _kept_token:
            _kept.clear()
            _kept_token = token
        if key in _kept:
            return _kept[key]  # type: ignore[return-value]
    # Read after the token: what is read is at least as new as the revision it is kept under.
    value = read()
    with _lock:
        if _kept_token == token and not _changing_here():
            _kept[key] = value
    return value


def changed() -> None:
    """Note a change to the knowledge base, in the changing transaction: every process reads
    what it keeps again once the change is committed."""
    KnowledgeRevision.objects.update_or_create(pk=REVISION_ROW, defaults={"token": uuid.uuid4()})
    if connection.in_atomic_block:
        # The change's transaction is open for as long as this waits to run on its commit:
        # Django drops it on a rollback and runs it on the commit.
        marker = _ChangeOpen()
        transaction.on_commit(marker)
        _changing.marker = marker
    with _lock:
        _kept.clear()


class _ChangeOpen:
    def __call__(self) -> None:
        pass


def _changing_here() -> bool:
    """Whether this thread changed the knowledge base in a transaction still open."""
    marker = getattr(_changing, "marker", None)
    if marker is None:
        return False
    if any(waiting[1] is marker for waiting in connection.run_on_commit):
        return True
    _changing.marker = None
    return False


def _on_change(sender, **kwargs) -> None:
    changed()


for _model in (KnowledgeFact, WeightProfile, RuleBaseVersion, PerceptionModel, FaceEnrolment):
    post_save.connect(_on_change, sender=_model, dispatch_uid=f"knowledge-{_model.__name__}")
    post_delete.connect(_on_change, sender=_model, dispatch_uid=f"knowledge-{_model.__name__}-gone")
