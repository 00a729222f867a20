"""``Rebuilder``: one worker thread that builds estimators, the newest request winning.

Building an ``Estimator`` for new fills or parameters takes 0.1-2 s (the liquid model's modes
and paths), far longer than one IMU period, so the node never builds in its executor thread.
A thread per request (as before issue 12 item 8) let a flood of 20 fill messages in 0.5 s run
up to 14 builds at once: the executor thread starved of the GIL for 1-2 s, and every build's
arrays and its thread's malloc arena stayed resident (65 MB per flood).  And a daemon thread
still inside compiled code when the interpreter exits is ended by ``pthread_exit``, which
aborts a C++ frame on its stack ("terminate called without an active exception", exit -6;
item 7).

So there is one worker for the node's lifetime:

- ``request(config)`` stores the newest configuration and wakes the worker; a request that
  arrives while a build runs replaces any request still waiting (coalesced: a flood costs at
  most the build already running plus one for the newest request);
- the worker builds the newest request it finds, and keeps the result only if no newer request
  came meanwhile (a superseded result is dropped at once, so its memory is freed);
- ``take()`` hands the finished result to the executor thread (the swap);
- ``close()`` refuses further requests and joins the worker (after the build it may be in),
  so no thread of ours runs when rclpy and the interpreter shut down.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Generic, TypeVar

__all__ = ['Built', 'Rebuilder']

C = TypeVar('C')
R = TypeVar('R')


@dataclass(frozen=True)
class Built(Generic[C, R]):
    """A finished build.

    Attributes:
        generation: The request it answers (``Rebuilder.request``'s return value).
        config: What was built from.
        result: The build's return value, ``None`` if it raised.
        seconds: Wall time of the build, s.
        error: ``'TypeName: message'`` of the exception it raised, else ``''``.
    """

    generation: int
    config: C
    result: R | None
    seconds: float
    error: str = ''


class Rebuilder(Generic[C, R]):
    """Runs ``build(config)`` in one worker thread for the newest ``request``.

    Args:
        build: What to run; an ``Exception`` it raises is caught and returned in ``Built``.
        name: The worker thread's name.
    """

    def __init__(self, build: Callable[[C], R], *, name: str) -> None:
        self._build = build
        self._cond = threading.Condition()
        self._generation = 0
        self._request: tuple[int, C] | None = None
        self._done: Built[C, R] | None = None
        self._running = 0  # generation being built, 0 if none
        self._builds = 0
        self._closed = False
        self._thread = threading.Thread(target=self._work, name=name, daemon=True)
        self._thread.start()

    def request(self, config: C) -> int:
        """Ask for a build of ``config``, superseding every earlier request; its generation.

        Raises:
            RuntimeError: After ``close``.
        """
        with self._cond:
            if self._closed:
                raise RuntimeError('the rebuilder is closed')
            self._generation += 1
            self._request = (self._generation, config)
            self._done = None  # an older result is superseded too
            self._cond.notify()
            return self._generation

    @property
    def builds(self) -> int:
        """Builds started so far (a request superseded while waiting is never built)."""
        return self._builds

    @property
    def busy(self) -> bool:
        """Whether a request is waiting, being built or finished but not yet taken."""
        with self._cond:
            return (self._request is not None or self._running != 0
                    or self._done is not None)

    def take(self) -> Built[C, R] | None:
        """The newest request's finished build, once (``None`` while none is ready)."""
        if self._done is None:  # cheap test without the lock, once per IMU sample
            return None
        with self._cond:
            done, self._done = self._done, None
            return done

    def close(self, timeout: float | None = None) -> bool:
        """Refuse further requests, drop waiting ones and join the worker.

        Args:
            timeout: Longest wait for a build in progress to end, s (``None``: as long as it
                takes).

        Returns:
            Whether the worker has ended.
        """
        with self._cond:
            self._closed = True
            self._request = None
            self._done = None
            self._cond.notify()
        self._thread.join(timeout)
        return not self._thread.is_alive()

    def _work(self) -> None:
        while True:
            with self._cond:
                while self._request is None and not self._closed:
                    self._cond.wait()
                if self._closed:
                    return
                (generation, config), self._request = self._request, None
                self._running = generation
                self._builds += 1
            start = time.perf_counter()
            result, error = None, ''
            try:
                result = self._build(config)
            except Exception as exc:  # returned to the executor thread, which reports it
                error = f'{type(exc).__name__}: {exc}'
            built = Built(generation, config, result, time.perf_counter() - start, error)
            del result
            with self._cond:
                self._running = 0
                if generation == self._generation and not self._closed:
                    self._done = built
            del built  # a superseded build's estimator is freed here, not at the next one
