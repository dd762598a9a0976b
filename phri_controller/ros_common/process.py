# Copyright 2026 phri_controller developers
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""
The process skeleton of every node and CLI here (rclpy only, no math).

* :func:`run_node` / :class:`SpinLoop`: rclpy is initialised without its own signal handlers;
  SIGINT and SIGTERM set a flag that the ``EventsExecutor.spin_once`` loop checks
  (``EventsExecutor.spin()`` ignores signals and spins at 100 % CPU, a bounded ``spin_once``
  loop does not), so a node stops cleanly within one loop period and its ``close()`` runs.
* :class:`StopSignals`: that flag, for loops that are not a SpinLoop (recorder, replay).
* :class:`ThrottledLog`: a log call that says at most once per period per *key* and reports
  how many similar messages it swallowed meanwhile.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
import math
import signal
import sys
import time
from types import FrameType
from typing import Any

from phri_controller.ros_common.parameters import ParameterError
import rclpy
from rclpy.context import Context
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from rclpy.subscription import Subscription

# --------------------------------------------------------------------------- logging


class ThrottledLog:
    """
    Log at most once per ``period`` (wall seconds) per key; say how many were swallowed.

    ``warn("bad_length", "rejected ...")`` logs the first time, then stays quiet for
    ``period`` seconds, then logs again with "(N similar messages suppressed)". Keys keep
    different problems from silencing each other (rclpy's own ``throttle_duration_sec``
    throttles per call site).
    """

    def __init__(self, logger: Any, period: float = 1.0) -> None:
        if not period > 0:
            raise ValueError(f'ThrottledLog period must be > 0, got {period}')
        self._logger = logger
        self._period = period
        self._next: dict[str, float] = {}
        self._suppressed: dict[str, int] = {}

    def _emit(self, level: Callable[[str], Any], key: str, message: str) -> bool:
        now = time.monotonic()
        if now < self._next.get(key, -math.inf):
            self._suppressed[key] = self._suppressed.get(key, 0) + 1
            return False
        suppressed = self._suppressed.pop(key, 0)
        if suppressed:
            message = (
                f'{message} ({suppressed} similar message(s) suppressed '
                f'in the last {self._period:g} s)'
            )
        level(message)
        self._next[key] = now + self._period
        return True

    def warn(self, key: str, message: str) -> bool:
        return self._emit(self._logger.warning, key, message)

    def error(self, key: str, message: str) -> bool:
        return self._emit(self._logger.error, key, message)

    def info(self, key: str, message: str) -> bool:
        return self._emit(self._logger.info, key, message)


# --------------------------------------------------------------------------- process skeleton


class StopSignals:
    """
    SIGINT and SIGTERM set a flag instead of raising.

    A process loop checks :attr:`stopped` and ends cleanly (finalizing what it must).

    rclpy's own handlers are off (init_context).
    """

    def __init__(self) -> None:
        self.stopped = False
        self.signal_received: int | None = None

    def _on_signal(self, signum: int, _frame: FrameType | None) -> None:
        self.signal_received = signum
        self.stopped = True

    def install(self) -> 'StopSignals':
        signal.signal(signal.SIGINT, self._on_signal)
        signal.signal(signal.SIGTERM, self._on_signal)
        return self


class SpinLoop:
    """
    Spins an EventsExecutor with bounded ``spin_once`` calls until stopped.

    ``stop()`` (also called by SIGINT/SIGTERM once :meth:`install_signal_handlers` ran) makes
    :meth:`run` return within ``max_wait`` seconds.
    """

    def __init__(self, context: Context, max_wait: float = 0.1) -> None:
        self.context = context
        self.executor = EventsExecutor(context=context)
        self.max_wait = max_wait
        self.signals = StopSignals()

    @property
    def stopped(self) -> bool:
        return self.signals.stopped

    @property
    def signal_received(self) -> int | None:
        return self.signals.signal_received

    def add_node(self, node: Node) -> None:
        self.executor.add_node(node)

    def stop(self) -> None:
        self.signals.stopped = True

    def install_signal_handlers(self) -> None:
        self.signals.install()

    def ok(self) -> bool:
        return not self.stopped and self.context.ok()

    def spin_once(self, timeout: float) -> None:
        """Dispatch at most one ready callback, waiting at most ``min(timeout, max_wait)``."""
        self.executor.spin_once(timeout_sec=max(0.0, min(timeout, self.max_wait)))

    def spin_until(self, predicate: Callable[[], Any], timeout: float) -> bool:
        """
        Dispatch callbacks until ``predicate()`` is truthy, ``timeout`` s pass or the loop stops.

        Returns True for the predicate, False for a timeout or a stop.
        """
        deadline = time.monotonic() + timeout
        while not predicate():
            remaining = deadline - time.monotonic()
            if remaining <= 0 or not self.ok():
                return bool(predicate())
            self.spin_once(remaining)
        return True

    def run(self, tick: Callable[[], float] | None = None) -> None:
        """
        Run until stopped: ``tick()`` returns how long (s) the loop may block before the next tick.

        Without ``tick`` the loop only dispatches callbacks.
        """
        wait = self.max_wait
        while self.ok():
            self.spin_once(wait)
            if tick is not None:
                wait = tick()

    def shutdown(self) -> None:
        self.executor.shutdown()


def take_queued(subscription: Subscription, limit: int) -> list[Any]:
    """
    Take the messages already queued on ``subscription`` (oldest first, at most ``limit``).

    For a callback that must act on the newest sample only: called from the callback of the
    message being handled, it returns the ones that arrived behind it. The executor's events for
    the messages taken here find an empty queue later and dispatch nothing.
    """
    taken: list[Any] = []
    with subscription.handle:
        while len(taken) < limit:
            message = subscription.handle.take_message(subscription.msg_type, subscription.raw)
            if message is None:
                break
            taken.append(message[0])
    return taken


def init_context(args: Sequence[str] | None) -> Context:
    """Return a fresh rclpy context initialised with ``args``, without rclpy's signal handlers."""
    context = Context()
    rclpy.init(
        args=list(args) if args is not None else None,
        context=context,
        signal_handler_options=SignalHandlerOptions.NO,
    )
    return context


def run_node(
    build: Callable[[Context], Any],
    args: Sequence[str] | None = None,
    *,
    program: str = 'node',
) -> int:
    """
    Run the whole life of a node process; return the exit code.

    ``build(context)`` returns an object with ``node`` (an rclpy Node), ``loop_tick()`` (the
    periodic work, returning how long the loop may block) and ``close()``. A
    :class:`ParameterError` (or ValueError) raised by ``build`` is printed to stderr naming the
    parameter, and the exit code is 2. SIGINT/SIGTERM end the loop cleanly with exit code 0.
    """
    argv = list(sys.argv if args is None else args)
    context = init_context(argv)
    loop = SpinLoop(context)
    loop.install_signal_handlers()
    app = None
    code = 0
    try:
        try:
            app = build(context)
        except (ParameterError, ValueError) as err:
            print(f'{program}: error: {err}', file=sys.stderr, flush=True)
            return 2
        loop.add_node(app.node)
        loop.run(app.loop_tick)
    except KeyboardInterrupt:
        code = 0
    finally:
        if app is not None:
            app.close()
        loop.shutdown()
        if context.ok():
            rclpy.shutdown(context=context)
    return code
