"""``LeanExecutor``: a single-threaded rclpy executor with a cheap path per message.

Opt-in (``tank-slosh monitor --executor lean``): it is built on rclpy internals, each named and
checked by ``test/test_node_executor.py::test_rclpy_internals_that_lean_executor_relies_on``
(rclpy 7.1, Jazzy; fenced below 8).  The node's default is rclpy's ``SingleThreadedExecutor``.

rclpy's ``SingleThreadedExecutor`` (Jazzy, ``rclpy/executors.py``) does this for every callback
it runs: it walks every node's entity lists through ``can_execute`` filters, enters each handle
in an ``ExitStack``, allocates a new ``rcl`` wait set, waits, looks each entity up in the ready
lists, wraps the callback in a ``Task`` around two coroutines, and triggers its own guard
condition twice — which wakes the next wait at once for a second full pass that finds nothing.
At 1 kHz this costs more CPU than the node's estimator: in ``benchmarks/bench_node`` on this
2-core machine the bare relay node took ~520-580 µs of CPU per message on it and ~375 µs on
this executor, the monitor ~560-620 µs and ~410-470 µs.

``LeanExecutor`` waits on the same entities with the same ``rcl`` calls, but

- keeps its entity lists, their ``rcl`` pointers and the wait set from one wait to the next,
  and rebuilds them only when something changed: a node added or removed, or ``wake()``
  (``Node`` calls it on every entity it creates or destroys; ``Context`` on shutdown; a
  future's completion in ``spin_until_future_complete``);
- runs a ready subscription or timer whose callback is a plain function directly: the take
  (``take_message`` / ``call_timer``) and the call, inside the callback group's
  ``beginning_execution`` / ``ending_execution``, with no ``Task`` and no guard trigger; and
  optionally (``batch``) takes the messages queued behind the first one in the same go;
- hands everything else to the base class's own machinery, unchanged: services and clients
  (the parameter services), node guard conditions, waitables (QoS event handlers), coroutine
  callbacks and tasks made by ``create_task`` or by futures' done callbacks go through
  ``Executor._make_handler`` / ``Task``, as ``SingleThreadedExecutor`` runs them.

Shutdown is the base class's: ``shutdown()`` ends ``spin()``; SIGINT / SIGTERM (rclpy's signal
handlers shut the context down and trigger the signal guard condition this executor waits on)
make ``spin()`` raise ``ExternalShutdownException``, as in Jazzy.

Each wait enters every handle (so no entity is destroyed under ``rcl_wait``) and leaves them
before any callback runs; each take enters its handle again, so an entity destroyed by an
earlier callback of the same wait is skipped (``InvalidHandle``).  While a coroutine callback is
suspended (its ``Task`` waits in ``self._tasks``) the wait set skips entities that
``Executor.can_execute`` refuses, as the base class does; with no such task every callback
group is free, so the filter is skipped.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from rclpy.context import Context
from rclpy.exceptions import InvalidHandle
from rclpy.executors import Executor, ExternalShutdownException, TimeoutObject
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.subscription import Subscription
from rclpy.task import Future
from rclpy.utilities import timeout_sec_to_nsec
from rclpy.waitable import NumberOfEntities

__all__ = ['LeanExecutor']

_MESSAGE_ONLY = Subscription.CallbackType.MessageOnly


@dataclass
class _Entities:
    """What one wait set waits on, as of the last rebuild.

    Each entity list holds ``(entity, node, pointer)``: the ``rcl`` pointer is what
    ``WaitSet.get_ready_entities`` returns for it (waitables: 0, they test themselves).
    """

    changes: int
    """``LeanExecutor._changes`` when the rebuild began."""
    nodes: list[Node]
    subscriptions: list[tuple[Any, Node, int]] = field(default_factory=list)
    timers: list[tuple[Any, Node, int]] = field(default_factory=list)
    clients: list[tuple[Any, Node, int]] = field(default_factory=list)
    services: list[tuple[Any, Node, int]] = field(default_factory=list)
    guards: list[tuple[Any, Node, int]] = field(default_factory=list)
    waitables: list[tuple[Any, Node, int]] = field(default_factory=list)
    handles: list[tuple[Any, Any, Callable[[Any, Any], Any]]] = field(default_factory=list)
    """``(entity, handle, WaitSet.add_...)`` of every entity above but the waitables."""
    direct: set[int] = field(default_factory=set)
    """``id`` of the subscriptions and timers whose callbacks are run directly."""
    wait_set: Any = None


_Ready = tuple[set[int], set[int], set[int], set[int], list[tuple[Any, Node]]]
"""Ready subscriptions, timers, clients and services (``rcl`` pointers), and waitables."""


class LeanExecutor(Executor):
    """Run callbacks in the thread that calls ``spin``, with little work per callback.

    Args:
        context: The context to wait in (``None``: the default context).
        batch: Most messages taken from one ready subscription (plain callback) per wait;
            1 is what ``SingleThreadedExecutor`` does.  More saves a wait (an ``rcl_wait``
            costs 30-60 µs of CPU here, an empty take 1 µs) for every message already queued
            behind the first, so a backlog after a stall drains at the callback's own cost;
            timers and the other entities then wait for at most ``batch`` callbacks, and a
            message of another subscription ready in the same wait runs after them, not
            between them (the order within each subscription stays the arrival order).

    Raises:
        ValueError: If ``batch`` is less than 1.

    """

    def __init__(self, *, context: Context | None = None, batch: int = 1) -> None:
        self._changes = 0
        self._entities: _Entities | None = None
        super().__init__(context=context)  # first: the base class's __del__ needs its fields
        if batch < 1:
            raise ValueError(f'LeanExecutor batch must be at least 1, not {batch}')
        self._batch = int(batch)

    # -- changes that make the wait set stale -----------------------------------------------
    def wake(self) -> None:
        """Wake the wait and rebuild the wait set before the next one (entities changed)."""
        self._changes += 1
        super().wake()

    def add_node(self, node: Node) -> bool:
        """Add ``node``; return ``True`` if it was not there yet."""
        self._changes += 1
        return super().add_node(node)

    def remove_node(self, node: Node) -> None:
        """Stop serving ``node``'s callbacks."""
        self._changes += 1
        super().remove_node(node)

    def shutdown(self, timeout_sec: float | None = None) -> bool:
        """End ``spin``; wait ``timeout_sec`` s (``None``: forever) for a running callback.

        Returns:
            ``True`` if no callback was still running when it returned.

        """
        done = super().shutdown(timeout_sec)
        self._entities = None  # the wait set goes with the last reference to it
        return done

    # -- spinning ---------------------------------------------------------------------------
    def spin_once(self, timeout_sec: float | None = None) -> None:
        """Run waiting tasks, wait up to ``timeout_sec`` s (``None``: forever), run the ready.

        Raises:
            ExternalShutdownException: If the context was shut down (SIGINT, SIGTERM,
                ``rclpy.shutdown``).

        """
        self._spin_once(timeout_sec_to_nsec(timeout_sec))

    def spin_once_until_future_complete(self, future: Future,
                                        timeout_sec: float | TimeoutObject | None = None
                                        ) -> None:
        """``spin_once``, woken by ``future``'s completion; nothing if it is done already."""
        if isinstance(timeout_sec, TimeoutObject):
            timeout_sec = timeout_sec.timeout
        future.add_done_callback(lambda _: self.wake())  # as SingleThreadedExecutor does
        if not future.done():
            self._spin_once(timeout_sec_to_nsec(timeout_sec))

    def _spin_once(self, timeout_ns: int) -> None:
        if self._is_shutdown:
            return
        if self._tasks:
            self._run_tasks()
        try:
            entities = self._entities
            if entities is None or entities.changes != self._changes:
                entities = self._entities = self._rebuild()
            ready = self._wait(entities, timeout_ns)
        except InvalidHandle:
            return  # the context was destroyed: spin() ends (not ok)
        except _rclpy.RCLError:
            # From rcl when the context was shut down meanwhile (SIGINT, SIGTERM): "the given
            # context is not valid" (wait set init) or a failed rcl_wait.
            if self._context.ok():
                raise
            raise ExternalShutdownException() from None
        if self._is_shutdown:
            return
        if not self._context.ok():
            raise ExternalShutdownException()
        if ready is not None:
            self._dispatch(entities, *ready)

    def _rebuild(self) -> _Entities:
        """Collect the nodes' entities (those not being destroyed) and size a wait set."""
        entities = _Entities(self._changes, self.get_nodes())
        for node in entities.nodes:
            for target, source in ((entities.subscriptions, node.subscriptions),
                                   (entities.timers, node.timers),
                                   (entities.clients, node.clients),
                                   (entities.services, node.services),
                                   (entities.guards, node.guards)):
                for entity in source:
                    try:
                        with entity.handle:
                            target.append((entity, node, entity.handle.pointer))
                    except InvalidHandle:
                        pass  # being destroyed
            entities.waitables += [(w, node, 0) for w in node.waitables]
        for target, add in ((entities.subscriptions, _rclpy.WaitSet.add_subscription),
                            (entities.timers, _rclpy.WaitSet.add_timer),
                            (entities.clients, _rclpy.WaitSet.add_client),
                            (entities.services, _rclpy.WaitSet.add_service),
                            (entities.guards, _rclpy.WaitSet.add_guard_condition)):
            entities.handles += [(entity, entity.handle, add) for entity, _, _ in target]
        for entity, _, _ in (*entities.subscriptions, *entities.timers):
            if not inspect.iscoroutinefunction(entity.callback):
                entities.direct.add(id(entity))
        count = NumberOfEntities(len(entities.subscriptions), len(entities.guards) + 2,
                                 len(entities.timers), len(entities.clients),
                                 len(entities.services))
        for waitable, _, _ in entities.waitables:
            count += waitable.get_num_entities()
        with self._context.handle:
            entities.wait_set = _rclpy.WaitSet(
                count.num_subscriptions, count.num_guard_conditions, count.num_timers,
                count.num_clients, count.num_services, count.num_events, self._context.handle)
        return entities

    def _wait(self, entities: _Entities, timeout_ns: int) -> _Ready | None:
        """Wait once; return what is ready, or ``None`` if nothing with a callback is.

        An entity whose destruction was requested since the rebuild is left out (as the base
        class does) and makes the next wait rebuild.

        Raises:
            InvalidHandle: If the context was destroyed.

        """
        ws = entities.wait_set
        filtered = bool(self._tasks)  # a suspended coroutine may hold a callback group
        can_execute = self.can_execute
        entered: list[Any] = []
        stale = False
        try:
            ws.clear_entities()
            for entity, handle, add in entities.handles:
                if filtered and not can_execute(entity):
                    continue
                try:
                    handle.__enter__()
                except InvalidHandle:
                    stale = True
                    continue
                entered.append(handle)
                add(ws, handle)
            for gc, _, _ in entities.guards:
                if gc._executor_triggered and not (filtered and not can_execute(gc)):
                    gc.trigger()  # triggered but not handled yet: again (as the base class)
            waitables = []
            for waitable, node, _ in entities.waitables:
                if filtered and not can_execute(waitable):
                    continue
                try:
                    waitable.__enter__()
                except InvalidHandle:
                    stale = True
                    continue
                entered.append(waitable)
                waitable.add_to_wait_set(ws)
                waitables.append((waitable, node))
            for gc in (self._guard, self._sigint_gc):
                try:
                    gc.handle.__enter__()
                except (AttributeError, InvalidHandle):
                    continue  # destroyed by shutdown() from another thread
                entered.append(gc.handle)
                ws.add_guard_condition(gc.handle)
            self._context.handle.__enter__()
            entered.append(self._context.handle)

            ws.wait(timeout_ns)

            subs = ws.get_ready_entities('subscription') if entities.subscriptions else ()
            timers = ws.get_ready_entities('timer') if entities.timers else ()
            clients = ws.get_ready_entities('client') if entities.clients else ()
            services = ws.get_ready_entities('service') if entities.services else ()
            guards = False
            if entities.guards:
                ready_guards = set(ws.get_ready_entities('guard_condition'))
                for gc, _, pointer in entities.guards:
                    if pointer in ready_guards:
                        gc._executor_triggered = True
                guards = any(gc._executor_triggered for gc, _, _ in entities.guards)
            ready_waitables = [(w, n) for w, n in waitables if w.is_ready(ws)]
        finally:
            for handle in reversed(entered):
                handle.__exit__(None, None, None)
        if stale:
            self._entities = None
        if not (subs or timers or clients or services or guards or ready_waitables):
            return None
        return set(subs), set(timers), set(clients), set(services), ready_waitables

    def _dispatch(self, entities: _Entities, subs: set[int], timers: set[int],
                  clients: set[int], services: set[int],
                  waitables: list[tuple[Any, Node]]) -> None:
        """Run the callbacks of one wait, in the base class's order.

        Raises:
            Exception: What a callback raised (the rest stay ready for the next wait).

        """
        for waitable, node in waitables:
            if waitable.callback_group.can_execute(waitable):
                self._run_handler(waitable, node, self._take_waitable)
        direct = entities.direct
        if timers:
            for tmr, node, pointer in entities.timers:
                if pointer in timers:
                    if id(tmr) in direct:
                        self._run_timer(tmr)
                    elif tmr.callback_group.can_execute(tmr):
                        self._run_handler(tmr, node, self._take_ready_timer)
        if subs:
            for sub, node, pointer in entities.subscriptions:
                if pointer in subs:
                    if id(sub) in direct:
                        self._run_subscription(sub, self._batch)
                    elif sub.callback_group.can_execute(sub):
                        self._run_handler(sub, node, self._take_subscription)
        for gc, node, _ in entities.guards:
            if gc._executor_triggered and gc.callback_group.can_execute(gc):
                self._run_handler(gc, node, self._take_guard_condition)
        if clients:
            for client, node, pointer in entities.clients:
                if pointer in clients and client.callback_group.can_execute(client):
                    self._run_handler(client, node, self._take_client)
        if services:
            for srv, node, pointer in entities.services:
                if pointer in services and srv.callback_group.can_execute(srv):
                    self._run_handler(srv, node, self._take_service)

    # -- the direct path --------------------------------------------------------------------
    @staticmethod
    def _run_subscription(sub: Any, batch: int) -> None:
        """Take up to ``batch`` queued messages, calling the plain-function callback on each."""
        group = sub.callback_group
        if not group.beginning_execution(sub):
            return  # the messages stay queued until the group is free
        try:
            message_only = sub._callback_type is _MESSAGE_ONLY
            for _ in range(batch):
                try:
                    with sub.handle:
                        taken = sub.handle.take_message(sub.msg_type, sub.raw)
                except InvalidHandle:
                    return  # destroyed by an earlier callback
                if taken is None:
                    return
                if message_only:
                    sub.callback(taken[0])
                else:
                    sub.callback(*taken)
        finally:
            group.ending_execution(sub)

    @staticmethod
    def _run_timer(tmr: Any) -> None:
        """Restart a ready timer and call its plain-function callback."""
        group = tmr.callback_group
        if not group.beginning_execution(tmr):
            return
        try:
            try:
                with tmr.handle:
                    # rcl reports a cancelled timer ready (the base class checks this too).
                    if not tmr.handle.is_timer_ready():
                        return
                    tmr.handle.call_timer()
            except InvalidHandle:
                return
            tmr.callback()
        finally:
            group.ending_execution(tmr)

    # -- the base class's path --------------------------------------------------------------
    def _take_ready_timer(self, tmr: Any) -> Callable[[], Any] | None:
        """``Executor._take_timer`` for a timer that is still ready (a cancelled one is not)."""
        try:
            with tmr.handle:
                if not tmr.handle.is_timer_ready():
                    return None
        except InvalidHandle:
            return None
        return self._take_timer(tmr)

    def _run_handler(self, entity: Any, node: Node, take: Callable[[Any], Any]) -> None:
        """Run ``entity``'s callback as ``SingleThreadedExecutor`` does (in a ``Task``).

        Raises:
            Exception: What the callback raised.

        """
        task = self._make_handler(entity, node, take)
        task()
        if task.done():
            with self._tasks_lock:
                self._tasks = [t for t in self._tasks if t[0] is not task]
        if task.exception() is not None:
            raise task.exception()

    def _run_tasks(self) -> None:
        """Run or resume waiting tasks (newest first, as the base class); drop finished ones.

        Raises:
            Exception: What a task raised.

        """
        nodes = self.get_nodes()
        with self._tasks_lock:
            tasks = list(self._tasks)
        try:
            for task, _, node in reversed(tasks):
                if (not task.executing() and not task.done()
                        and (node is None or node in nodes)):
                    task()
                    if task.exception() is not None:
                        raise task.exception()
        finally:
            with self._tasks_lock:
                self._tasks = [t for t in self._tasks
                               if not t[0].done() and not t[0].cancelled()]
