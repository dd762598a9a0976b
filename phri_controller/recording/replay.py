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
``phri replay BAG``: republish a bag on its topics, like ``ros2 bag play --clock``.

Messages are published as their recorded CDR bytes (rclpy raw publishing), on their recorded
topics with their recorded QoS (reliability, durability, depth, deadline, lifespan, liveliness),
in log-time order, spaced by their log times divided by ``--rate``. ``/clock``: if the bag
recorded ``/clock`` (and it is selected), those messages are republished as they are; otherwise
a ``rosgraph_msgs/Clock`` carrying the bag's log time is generated every ``1/--clock-rate`` s of
bag time, always before the messages it precedes. Node name ``replay``.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path
import sys
import time
from typing import Any

from phri_controller.recording.msgdefs import (
    BagError,
    INFINITE_DURATION,
    QosProfileDescription,
)
from phri_controller.recording.reader import RawMessage, read_mcap
from phri_controller.recording.recorder_node import message_class
from phri_controller.ros_common.process import StopSignals
import rclpy
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    LivelinessPolicy,
    QoSProfile,
    ReliabilityPolicy,
)
from rclpy.signals import SignalHandlerOptions

NODE_NAME = 'replay'
CLOCK_TOPIC = '/clock'
REPLAY_MIN_DEPTH = (
    1000  # publisher history: a replay at --rate > 1 must not overwrite unsent samples
)
_INFINITE = (INFINITE_DURATION['sec'], INFINITE_DURATION['nsec'])


def qos_from_description(profiles: list[QosProfileDescription]) -> QoSProfile:
    """
    Return the publisher QoS to offer for recorded offers.

    The recorded profile when all publishers agreed on reliability/durability (rosbag2's
    adapt_offer_to_recorded_offers), else the default (reliable, volatile); history keep_last with
    at least REPLAY_MIN_DEPTH.
    """
    if not profiles or any(
        (p.reliability, p.durability) != (profiles[0].reliability, profiles[0].durability)
        for p in profiles
    ):
        return QoSProfile(depth=REPLAY_MIN_DEPTH)
    p = profiles[0]
    qos = QoSProfile(  # the graph does not tell a publisher's history (recorded as unknown/0)
        history=HistoryPolicy.KEEP_ALL if p.history == 'keep_all' else HistoryPolicy.KEEP_LAST,
        depth=max(int(p.depth), REPLAY_MIN_DEPTH),
        reliability=ReliabilityPolicy.BEST_EFFORT
        if p.reliability == 'best_effort'
        else ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL
        if p.durability == 'transient_local'
        else DurabilityPolicy.VOLATILE,
    )
    if p.liveliness == 'manual_by_topic':
        qos.liveliness = LivelinessPolicy.MANUAL_BY_TOPIC
    for name in ('deadline', 'lifespan', 'liveliness_lease_duration'):
        sec, nsec = getattr(p, name)
        if (sec, nsec) != _INFINITE and (sec, nsec) != (0, 0):
            setattr(qos, name, Duration(seconds=sec, nanoseconds=nsec))
    return qos


def playback_schedule(
    messages: list[RawMessage], *, generate_clock: bool, clock_period_ns: int
) -> list[tuple[int, RawMessage | None]]:
    """
    Return the replay timeline: ``(bag time ns, message)`` in order, with /clock ticks.

    A ``(t, None)`` entry is where a generated /clock tick of value ``t`` is due (ticks every
    ``clock_period_ns`` from the first log time, each placed before the messages at or after it).
    """
    ordered = sorted(messages, key=lambda m: m.log_time_ns)
    if not ordered:
        return []
    out: list[tuple[int, RawMessage | None]] = []
    next_tick = ordered[0].log_time_ns
    for msg in ordered:
        while generate_clock and next_tick <= msg.log_time_ns:
            out.append((next_tick, None))
            next_tick += clock_period_ns
        out.append((msg.log_time_ns, msg))
    return out


def clock_message_bytes(stamp_ns: int) -> bytes:
    """
    Return the CDR of a rosgraph_msgs/Clock (little endian).

    Encapsulation header, int32 sec, uint32 nsec.
    """
    import struct

    return b'\x00\x01\x00\x00' + struct.pack(
        '<iI', stamp_ns // 1_000_000_000, stamp_ns % 1_000_000_000
    )


class Player(Node):
    """The replay node: republishes a bag's messages on their topics."""

    def __init__(self, bag: Path, topics: list[str] | None, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        contents = read_mcap(bag, topics)
        for problem in contents.problems:
            self.get_logger().warn(f'{bag}: {problem} (replaying what is readable)')
        channels = {c.topic: c for c in contents.channels.values()}
        if topics:
            missing = sorted(set(topics) - set(channels))
            if missing:
                raise BagError(f'--topics {missing} not in bag {bag} (it has {sorted(channels)})')
            channels = {t: c for t, c in channels.items() if t in topics}
        self.messages = contents.messages
        self.generate_clock = CLOCK_TOPIC not in channels
        self.publishers_by_topic: dict[str, Any] = {}
        for topic, channel in sorted(channels.items()):
            try:
                cls = message_class(channel.msg_type)
            except (ImportError, AttributeError) as exc:
                if topics:
                    raise BagError(
                        f'cannot replay {topic}: message type {channel.msg_type} is not installed'
                    ) from exc
                self.get_logger().warn(
                    f'skipping {topic}: message type {channel.msg_type} is not installed'
                )
                continue
            self.publishers_by_topic[topic] = self.create_publisher(
                cls, topic, qos_from_description(channel.qos)
            )
        self.messages = [m for m in self.messages if m.topic in self.publishers_by_topic]
        if self.generate_clock:
            from rosgraph_msgs.msg import Clock

            self.clock_publisher = self.create_publisher(Clock, CLOCK_TOPIC, QoSProfile(depth=10))

    def wait_for_subscribers(self, timeout_s: float, stopped: Callable[[], bool]) -> bool:
        """Wait (bounded) until every publisher has at least one matched subscription."""
        publishers = list(self.publishers_by_topic.values())
        if self.generate_clock:
            publishers.append(self.clock_publisher)
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline and not stopped():
            if all(p.get_subscription_count() > 0 for p in publishers):
                return True
            time.sleep(0.02)
        return False

    def wait_until_delivered(self, timeout_s: float) -> None:
        """Before exiting: let reliable subscribers acknowledge everything (bounded)."""
        publishers = list(self.publishers_by_topic.values())
        if self.generate_clock:
            publishers.append(self.clock_publisher)
        for publisher in publishers:
            publisher.wait_for_all_acked(Duration(seconds=timeout_s))

    def play(self, rate: float, clock_rate: float, stopped: Callable[[], bool]) -> int:
        """Publish the whole bag once at ``rate``; returns the number of messages published."""
        schedule = playback_schedule(
            self.messages,
            generate_clock=self.generate_clock,
            clock_period_ns=int(1e9 / clock_rate),
        )
        if not schedule:
            return 0
        bag_start = schedule[0][0]
        wall_start = time.perf_counter()
        published = 0
        for bag_time, msg in schedule:
            due = wall_start + (bag_time - bag_start) / 1e9 / rate
            while True:
                if stopped():
                    return published
                remaining = due - time.perf_counter()
                if remaining <= 0:
                    break
                time.sleep(min(remaining, 0.05))
            if msg is None:
                self.clock_publisher.publish(clock_message_bytes(bag_time))
            else:
                self.publishers_by_topic[msg.topic].publish(msg.data)
                published += 1
        return published


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser('replay', help='republish a bag (like ros2 bag play --clock)')
    parser.add_argument('bag', type=Path, help='bag directory or .mcap file')
    parser.add_argument(
        '--rate', type=float, default=1.0, help='playback speed factor (default 1)'
    )
    parser.add_argument('--topics', nargs='+', default=None, help='only these topics')
    parser.add_argument('--loop', action='store_true', help='play again and again until Ctrl-C')
    parser.add_argument(
        '--clock-rate',
        type=float,
        default=100.0,
        help='Hz of bag time for the generated /clock when the bag has none (default 100)',
    )
    parser.add_argument(
        '--wait-subscribers',
        type=float,
        default=0.0,
        metavar='SECONDS',
        help='before playing, wait up to SECONDS for every topic to have a subscriber',
    )
    parser.set_defaults(_run=run)


def run(args: argparse.Namespace) -> int:
    if not args.rate > 0 or not args.clock_rate > 0:
        print(
            f'phri replay: --rate ({args.rate}) and --clock-rate ({args.clock_rate}) must be > 0',
            file=sys.stderr,
        )
        return 2
    rclpy.init(args=None, signal_handler_options=SignalHandlerOptions.NO)
    stop = StopSignals().install()
    player: Player | None = None
    try:
        try:
            player = Player(args.bag, args.topics)
        except (BagError, OSError, ImportError, AttributeError) as exc:
            print(f'phri replay: {exc}', file=sys.stderr)
            return 2
        stopped = lambda: stop.stopped  # noqa: E731
        if args.wait_subscribers > 0 and not player.wait_for_subscribers(
            args.wait_subscribers, stopped
        ):
            player.get_logger().warn('not every topic has a subscriber; playing anyway')
        total = 0
        while not stop.stopped:
            total += player.play(args.rate, args.clock_rate, stopped)
            if not args.loop:
                break
        player.wait_until_delivered(timeout_s=5.0)
        player.get_logger().info(f'replayed {total} messages from {args.bag}')
        return 0
    finally:
        if player is not None:
            player.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog='phri_replay')
    sub = parser.add_subparsers(dest='command', required=True)
    add_parser(sub)
    args = parser.parse_args(['replay', *(sys.argv[1:] if argv is None else argv)])
    return run(args)


if __name__ == '__main__':
    sys.exit(main())
