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
``recorder_node`` (node name ``recorder``): records topics to a rosbag2-layout MCAP bag.

Parameters (:class:`RecorderParams`, all fixed at start; docs/parameters.md): ``output`` (the
bag directory; it must not exist or be empty, and must be writable with ``min_free_mb`` free,
else the node exits at once with code 2), ``topics`` (empty = every topic discovered, the
graph polled every ``poll_period`` s and new topics added on the fly; names are absolute or
relative to the recorder's namespace, resolved and remapped as any name of the node, so
``joint_states`` is ``/left/joint_states`` for a recorder in ``/left``), ``compression``,
``chunk_size``, ``max_chunk_interval`` (a chunk is written at least this often, bounding the
loss on a crash), ``queue_depth``, ``min_free_mb``, ``executor``; and ``use_sim_time``
(receive times, the bag's log times, from /clock instead of the system clock).

Subscriptions are ``raw=True`` (the exact bytes on the wire are stored), with reliability and
durability matched to the publishers (as rosbag2 adapts them); the publishers' offered QoS are
stored in the channel metadata / metadata.yaml. The bag's ``phri_names`` metadata record states
the recorder's namespace and what ``/clock`` and ``/diagnostics`` resolved to, so the analysis
reads a namespaced bag as the contract's names. SIGINT/SIGTERM finalize the bag; exit code 0.

TF: with ``derive_tf`` (the default) the bag's ``/tf`` and ``/tf_static`` (tf2_msgs/TFMessage)
are computed from the ``joint_states`` and ``robot_description`` it records
(:class:`~phri_controller.recording.tf.TfSource`), ``/tf`` every ``tf_period`` s of the joint
states' stamps, and the graph's own ``/tf``, ``/tf_static`` are not recorded (the same frames
twice); the PyPI wheels have no tf2_msgs, so without this a bag recorded here had no TF at all.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from datetime import datetime
import importlib
from pathlib import Path
import sys
import time
from typing import Any

from phri_controller.description import topics as contract
from phri_controller.description.parameters import param, Parameters
from phri_controller.recording.msgdefs import BagError, normalize_type, QosProfileDescription
from phri_controller.recording.tf import BagSink, DerivedTf
from phri_controller.recording.writer import BagWriter, check_writable, NAMES_METADATA_NAME
from phri_controller.ros_common.parameters import declare, ParameterError
from phri_controller.ros_common.process import StopSignals
import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions

NODE_NAME = 'recorder'
EXIT_OK, EXIT_WRITE_ERROR, EXIT_BAD_CONFIG = 0, 1, 2


def _check_topics(value: tuple[str, ...]) -> str | None:
    bad = [t for t in value if not t or t.startswith('~')]
    if bad:
        return (
            f"names must be absolute ('/a') or relative to the recorder's namespace ('a', "
            f"'phri_controller/a'), not empty or the recorder's own ('~'): {bad}"
        )
    return None


@dataclass(frozen=True)
class RecorderParams(Parameters):
    """Every parameter of recorder_node (all fixed at start)."""

    output: str = param(
        '',
        "bag directory ('' = runs/rec_<YYYYmmdd_HHMMSS>); must not exist or be empty",
        read_only=True,
    )
    topics: tuple[str, ...] = param(
        (),
        "topics to record, absolute or relative to the recorder's namespace and remapped as "
        'any name of it ([] = every topic discovered, graph polled every poll_period s)',
        read_only=True,
        check=_check_topics,
        kind='str[]',
    )
    compression: str = param(
        'zstd', 'chunk compression', choices=('zstd', 'lz4', 'none'), read_only=True
    )
    chunk_size: int = param(
        1024 * 1024, 'chunk size before compression, bytes', minimum=1, read_only=True
    )
    max_chunk_interval: float = param(
        1.0,
        'a chunk is written at least this often: the most a crash can lose, s',
        positive=True,
        read_only=True,
    )
    queue_depth: int = param(
        1000, 'subscription queue depth per topic, messages', minimum=1, read_only=True
    )
    poll_period: float = param(
        0.5, 'period of the graph poll for new topics, s', positive=True, read_only=True
    )
    min_free_mb: float = param(
        100.0, 'free disk space needed to start, MB', nonnegative=True, read_only=True
    )
    derive_tf: bool = param(
        True,
        'write /tf and /tf_static computed from the recorded /joint_states and '
        "/robot_description (and not the graph's own /tf, /tf_static)",
        read_only=True,
    )
    tf_period: float = param(
        0.005,
        'derived /tf: one message per this much joint-state time (0 = every state), s',
        nonnegative=True,
        read_only=True,
    )
    executor: str = param(
        'events',
        'rclpy executor of the recording loop',
        choices=('events', 'single'),
        read_only=True,
    )


PARAMS_FILE_HEADER = """Defaults of recorder_node (node name recorder):
  recorder_node --ros-args --params-file config/recorder.yaml -p output:=runs/mine
Generated from the declarations (`phri params --write`); see docs/recording.md."""


def message_class(msg_type: str) -> Any:
    """
    Return the Python class of ``pkg/msg/Type``.

    Raises ImportError/AttributeError if not installed.
    """
    package, namespace, name = normalize_type(msg_type).split('/')
    return getattr(importlib.import_module(f'{package}.{namespace}'), name)


def _duration_pair(duration: Any) -> tuple[int, int]:
    ns = int(duration.nanoseconds)
    return ns // 1_000_000_000, ns % 1_000_000_000


def describe_qos(qos: QoSProfile) -> QosProfileDescription:
    """Convert an rclpy QoSProfile to the rosbag2 metadata description."""
    return QosProfileDescription(
        history=qos.history.name.lower(),
        depth=int(qos.depth),
        reliability=qos.reliability.name.lower(),
        durability=qos.durability.name.lower(),
        deadline=_duration_pair(qos.deadline),
        lifespan=_duration_pair(qos.lifespan),
        liveliness=qos.liveliness.name.lower(),
        liveliness_lease_duration=_duration_pair(qos.liveliness_lease_duration),
        avoid_ros_namespace_conventions=bool(qos.avoid_ros_namespace_conventions),
    )


def subscription_qos(offers: list[QoSProfile], depth: int) -> QoSProfile:
    """
    Return a request compatible with every offer (rosbag2's adapt_request_to_offers).

    Reliable only if all publishers are reliable, transient-local only if all are.
    """
    reliable = bool(offers) and all(o.reliability == ReliabilityPolicy.RELIABLE for o in offers)
    latched = bool(offers) and all(
        o.durability == DurabilityPolicy.TRANSIENT_LOCAL for o in offers
    )
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
    )


def default_output() -> Path:
    return Path('runs') / datetime.now().strftime('rec_%Y%m%d_%H%M%S')


class Recorder(Node):
    """The ``recorder`` node: writes the topics it subscribes to a rosbag2 MCAP bag."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        self.params = declare(self, RecorderParams)
        params = self.params
        output = params.output or str(default_output())
        topics = list(params.topics)
        compression = params.compression
        chunk_size = params.chunk_size
        interval = params.max_chunk_interval
        self.queue_depth = params.queue_depth
        poll = params.poll_period
        min_free = int(params.min_free_mb * 1e6)
        self.output = Path(output)
        self.wanted = {self.resolve_topic_name(t) for t in topics}
        self.max_chunk_interval = interval
        self.writer = BagWriter(
            self.output,
            compression=compression,
            chunk_size=chunk_size,
            max_chunk_interval_s=interval,
            min_free_bytes=min_free,
        )
        self.writer.add_metadata(NAMES_METADATA_NAME, self.names_record())
        self.use_sim_time = bool(self.get_parameter('use_sim_time').value)
        self._last_log_time = 0
        self._recorded: dict[str, Any] = {}
        self._skipped: set[str] = set()
        self.error: Exception | None = None
        self.tf = (
            DerivedTf(
                BagSink(self.writer),
                params.tf_period,
                joint_states=self.resolve_topic_name(contract.JOINT_STATES),
                robot_description=self.resolve_topic_name(contract.ROBOT_DESCRIPTION),
            )
            if params.derive_tf
            else None
        )
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._poll_timer = self.create_timer(poll, self.poll_graph, clock=steady)
        self.get_logger().info(
            f'recording {"all topics" if not topics else sorted(self.wanted)} to {self.output} '
            f'({compression})'
        )
        self.poll_graph()

    def names_record(self) -> dict[str, str]:
        """
        Return the bag's names record: the recorder's namespace and the contract's absolute names.

        Each absolute name (``/clock``, ``/diagnostics``) maps to what it resolves to here, e.g.
        ``/left/clock`` for a pair given its own clock with ``-r /clock:=/left/clock``.
        """
        return {'namespace': self.get_namespace()} | {
            name: self.resolve_topic_name(name) for name in contract.ABSOLUTE
        }

    def receive_time_ns(self) -> int:
        """
        Return the receive time, never decreasing so the bag is in log-time order.

        The node clock under use_sim_time, else system time.
        """
        now = self.get_clock().now().nanoseconds if self.use_sim_time else time.time_ns()
        if now < self._last_log_time:
            now = self._last_log_time
        self._last_log_time = now
        return now

    def poll_graph(self) -> None:
        """Subscribe to new topics that have publishers; flush an idle chunk."""
        if self.error is not None:
            return
        try:
            for topic, types in self.get_topic_names_and_types():
                if topic in self._recorded or topic in self._skipped:
                    continue
                if self.wanted and topic not in self.wanted:
                    continue
                if self.tf is not None and topic in (contract.TF, contract.TF_STATIC):
                    self.get_logger().info(f'not recording {topic}: derived (derive_tf)')
                    self._skipped.add(topic)
                    continue
                self._try_subscribe(topic, types)
            self.writer.flush_if_older_than(self.max_chunk_interval)
        except (OSError, BagError) as exc:
            self._fail(exc)

    def _try_subscribe(self, topic: str, types: list[str]) -> None:
        if len(types) != 1:
            self.get_logger().warn(f'not recording {topic}: several types {types}')
            self._skipped.add(topic)
            return
        msg_type = types[0]
        infos = self.get_publishers_info_by_topic(topic)
        if not infos:
            return  # only subscribers so far: look again at the next poll
        try:
            cls = message_class(msg_type)
        except (ImportError, AttributeError, BagError):
            self.get_logger().warn(
                f'not recording {topic}: message type {msg_type} is not installed'
            )
            self._skipped.add(topic)
            return
        offers = [info.qos_profile for info in infos]
        self.writer.add_topic(topic, msg_type, [describe_qos(q) for q in offers])
        writer = self.writer
        derive = self.tf.callback_for(topic) if self.tf is not None else None

        def on_message(data: bytes, _topic: str = topic) -> None:
            if self.error is not None:
                return
            try:
                now = self.receive_time_ns()
                writer.write(_topic, data, now)
                if derive is not None:
                    derive(data, now)
            except (OSError, BagError) as exc:
                self._fail(exc)
            except ValueError as exc:  # a description the TF cannot use: record on without TF
                self.get_logger().error(f'no TF from {_topic}: {exc}')

        self._recorded[topic] = self.create_subscription(
            cls, topic, on_message, subscription_qos(offers, self.queue_depth), raw=True
        )
        self.get_logger().info(f'recording {topic} [{msg_type}]')

    def _fail(self, exc: Exception) -> None:
        if self.error is None:
            self.error = exc
            self.get_logger().error(f'recording stopped: cannot write {self.output}: {exc}')

    def finish(self) -> None:
        try:
            self.writer.close()
        except (OSError, BagError) as exc:
            self._fail(exc)
        counts = {t: self.writer.message_count(t) for t in self.writer.topics}
        self.get_logger().info(
            f'bag {self.output} closed: {sum(counts.values())} messages {counts}'
        )


def main(args: list[str] | None = None) -> int:
    """Entry point of ``recorder_node``; returns (and exits with) the process exit code."""
    from rclpy.utilities import remove_ros_args

    plain = remove_ros_args(list(sys.argv if args is None else args))[1:]
    if '-h' in plain or '--help' in plain:
        print(__doc__.strip())
        print(
            'usage: recorder_node [--ros-args -p output:=DIR -p "topics:=[/a,/b]" -p '
            'compression:=zstd ...]'
        )
        print('parameters:')
        print(RecorderParams.help_text())
        return EXIT_OK
    if plain:
        print(
            f'recorder_node: unknown argument(s) {plain}; '
            'parameters go after --ros-args (see --help)',
            file=sys.stderr,
        )
        return EXIT_BAD_CONFIG
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop = StopSignals().install()
    code = EXIT_OK
    node: Recorder | None = None
    try:
        try:
            node = Recorder()
        except (BagError, OSError, ParameterError) as exc:
            print(f'recorder: cannot record: {exc}', file=sys.stderr, flush=True)
            return EXIT_BAD_CONFIG
        if node.params.executor == 'events':
            from rclpy.experimental import EventsExecutor

            executor: Any = EventsExecutor()
        else:
            executor = rclpy.executors.SingleThreadedExecutor()
        executor.add_node(node)
        try:
            while not stop.stopped and node.error is None:
                executor.spin_once(timeout_sec=0.1)
        except Exception as exc:  # never leave the bag unfinalized
            node._fail(exc)
        node.finish()
        if node.error is not None:
            code = EXIT_WRITE_ERROR
        executor.shutdown(timeout_sec=1.0)
    finally:
        if node is not None:
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return code


# -- `phri record` ----------------------------------------------------------------------------


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        'record', help='record topics to a bag (runs the recorder node)'
    )
    parser.add_argument(
        '-o', '--output', type=Path, default=None, help='bag directory (default runs/rec_<time>)'
    )
    parser.add_argument('--compression', choices=('zstd', 'lz4', 'none'), default='zstd')
    parser.add_argument('--use-sim-time', action='store_true', help='log times from /clock')
    parser.add_argument(
        '--namespace',
        default=None,
        help="the pair's namespace, in which relative topic names resolve, with its own clock "
        '(e.g. /left: joint_states is /left/joint_states, /clock is /left/clock)',
    )
    parser.add_argument('topics', nargs='*', help='topics to record (default: all)')
    parser.set_defaults(_run=run)


def ros_arguments(args: argparse.Namespace) -> list[str]:
    """Return the recorder node's ROS arguments for a ``phri record`` command line."""
    out = ['--ros-args', '-p', f'compression:={args.compression}']
    if args.output is not None:
        out += ['-p', f'output:={args.output}']
    if args.topics:
        out += ['-p', 'topics:=[' + ','.join(args.topics) + ']']
    if args.use_sim_time:
        out += ['-p', 'use_sim_time:=true']
    if args.namespace:
        out += contract.namespace_arguments(args.namespace)  # the pair's namespace and clock
    return out


def run(args: argparse.Namespace) -> int:
    bad = _check_topics(tuple(args.topics))
    if bad is None and args.namespace:
        try:
            contract.namespace_arguments(args.namespace)
        except ValueError as exc:
            bad = str(exc)
    if bad:
        print(f'phri record: {bad}', file=sys.stderr)
        return EXIT_BAD_CONFIG
    if args.output is not None:
        try:
            check_writable(args.output)
        except BagError as exc:
            print(f'phri record: cannot record: {exc}', file=sys.stderr)
            return EXIT_BAD_CONFIG
    return main(['phri_record', *ros_arguments(args)])


if __name__ == '__main__':
    sys.exit(main())
