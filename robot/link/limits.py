"""What one robot may cost the server: its rate of observations and bytes, and its sign-ins.

A robot has one socket, so a token bucket per connection bounds what a robot sends. Sign-in
attempts are counted in Django's cache (Redis when ``REDIS_URL`` is set), per address and per
serial, so every server process sees the same count and parallel attempts queue up.
"""

import contextlib
import hashlib
import time
from collections.abc import Callable

from django.conf import settings
from django.core.cache import cache


def daphne_options() -> list[str]:
    """daphne's limits on a WebSocket message, above RNA's own so that RNA answers an oversized
    message with its error (daphne's default, 1 MiB, drops the socket instead)."""
    size = str(settings.ROBOT_SOCKET_MAX_BYTES)
    return ["--websocket-max-message-size", size, "--websocket-max-frame-size", size]


class TokenBucket:
    """``rate`` per second on average, up to ``burst`` at once."""

    def __init__(self, rate: float, burst: float, clock: Callable[[], float] = time.monotonic):
        self.rate = rate
        self.capacity = burst
        self.tokens = burst
        self.clock = clock
        self.updated = clock()

    def take(self, amount: float = 1.0) -> bool:
        """Spend ``amount`` if the bucket holds it; False (and nothing spent) otherwise."""
        now = self.clock()
        self.tokens = min(self.capacity, self.tokens + (now - self.updated) * self.rate)
        self.updated = now
        if amount > self.tokens:
            return False
        self.tokens -= amount
        return True


class ConnectionLimits:
    """Observations and bytes per second of one robot's socket, each with a burst allowance."""

    def __init__(self, observations_per_s: float, bytes_per_s: float, burst_s: float, clock=None):
        clock = clock or time.monotonic
        self.observations = TokenBucket(observations_per_s, observations_per_s * burst_s, clock)
        self.bytes = TokenBucket(bytes_per_s, bytes_per_s * burst_s, clock)


# Sign-in: the first attempts are answered at once; after them each attempt's answer waits
# for its turn, the turns FIRST_DELAY_S, twice that, ... up to MAX_DELAY_S apart, counted over
# WINDOW_S. Attempts made in parallel take turns too; one whose turn is further away than
# MAX_DELAY_S is refused at once, its token unread.
FREE_ATTEMPTS = 3
FIRST_DELAY_S = 0.5
MAX_DELAY_S = 30.0
WINDOW_S = 600


def _turn(attempt: int) -> float:
    """Seconds after the first attempt that attempt number ``attempt`` (from 1) is answered."""
    total = 0.0
    for number in range(FREE_ATTEMPTS + 1, attempt + 1):
        total += min(MAX_DELAY_S, FIRST_DELAY_S * 2 ** (number - FREE_ATTEMPTS - 1))
    return total


def _keys(address: str, serial: str) -> list[str]:
    digest = hashlib.sha256(serial.encode()).hexdigest()[:32]
    return [f"robot-sign-in:address:{address}", f"robot-sign-in:serial:{digest}"]


def _count(key: str, now: float) -> tuple[int, float]:
    """This attempt's number under ``key`` and when the key's first attempt came."""
    cache.add(f"{key}:first", now, WINDOW_S)
    cache.add(f"{key}:count", 0, WINDOW_S)
    try:
        number = cache.incr(f"{key}:count")
    except ValueError:  # the window ended between the two calls
        cache.set(f"{key}:count", 1, WINDOW_S)
        number = 1
    return number, cache.get(f"{key}:first", now)


def sign_in_wait(address: str, serial: str, now: float | None = None) -> float | None:
    """Seconds to wait before this sign-in attempt is answered; None: refuse it at once.

    Each attempt counts as a failure until ``sign_in_succeeded`` takes it back.
    """
    now = time.time() if now is None else now
    keys = _keys(address, serial)
    wait = 0.0
    for key in keys:
        number, first = _count(key, now)
        wait = max(wait, first + _turn(number) - now)
    if wait > MAX_DELAY_S:
        _take_back(keys)
        return None
    return wait


def sign_in_succeeded(address: str, serial: str) -> None:
    """The attempt was the robot's own: it does not count against its address or serial."""
    _take_back(_keys(address, serial))


def _take_back(keys: list[str]) -> None:
    for key in keys:
        with contextlib.suppress(ValueError):  # its window has ended
            cache.decr(f"{key}:count")
