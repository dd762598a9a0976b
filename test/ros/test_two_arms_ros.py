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
Two arms in one graph: sim + controller pairs under ``/left`` and ``/right``, no code for it.

Each pair is started with ``topics.namespace_arguments`` only (``-r __ns:=/left -r
/clock:=/left/clock``); each presses its own surface with its own force and is judged on its own
sim's ground truth. The graph shows that no node of a pair has a name outside its namespace but
the shared ``/diagnostics``, ``/rosout`` and ``/parameter_events``, and each sim takes its own
controller as its one commander; a recorder in ``/left`` records the left pair's names and its
bag reads back as the contract's.
"""

from __future__ import annotations

from pathlib import Path
import tempfile

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from phri_controller.analysis.decode import read_bag
from phri_controller.description import topics
from phri_controller.description.scenario import load_scenario
import pytest
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64
from std_srvs.srv import SetBool
import yaml

pytestmark = pytest.mark.ros

START_TIMEOUT = 120.0  # s of wall time: four PyBullet/Pinocchio starts on 2 loaded cores
PRESS_SECONDS = 1.5  # s of sim time from engaging: the ramp (rate 5/s) is done after ~1 s
FORCES = {'/left': 4.0, '/right': 8.0}  # N: each arm its own command
# the names every node shares whatever its namespace (topics.py; rclpy's own)
SHARED = {topics.DIAGNOSTICS, '/rosout', '/parameter_events'}
QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
RECORDED = (topics.CLOCK, topics.CONTACT_WRENCH, topics.WRENCH_FILTERED, topics.DESIRED_FORCE)


def in_contact_scenario() -> Path:
    """
    Return plane_frictionless starting 1 mm into its plane, with a fast force ramp.

    The shortest way to a settled press: no approach, no friction or noise, f_d within 1 % of
    its command 1 s after engaging.
    """
    scenario = load_scenario('plane_frictionless')
    scenario['name'] = 'plane_frictionless_in_contact'
    scenario['sim_bridge']['surface']['placement']['depth'] = 0.001
    scenario['phri_controller']['force_ramp_rate'] = 5.0
    path = Path(tempfile.mkdtemp(prefix='phri_two_arms_')) / 'plane_in_contact.yaml'
    path.write_text(yaml.safe_dump(scenario))
    return path


class Arm:
    """The test's view of one pair: its clock, its sim's ground truth, its controller's input."""

    def __init__(self, client, namespace: str) -> None:
        node = client.node
        self.namespace = namespace
        self.t: float | None = None
        self.contact: float | None = None
        self.filtered: float | None = None
        self.commands: dict[str, str] = {}  # the sim's 'effort commands' status values

        def name(contract_name: str) -> str:
            return topics.resolve(contract_name, namespace)

        node.create_subscription(Clock, name('clock'), self._on_clock, QOS)
        node.create_subscription(
            WrenchStamped,
            name(topics.CONTACT_WRENCH),
            lambda m: setattr(self, 'contact', m.wrench.force.z),
            QOS,
        )
        node.create_subscription(
            WrenchStamped,
            name(topics.WRENCH_FILTERED),
            lambda m: setattr(self, 'filtered', m.wrench.force.z),
            QOS,
        )
        node.create_subscription(DiagnosticArray, topics.DIAGNOSTICS, self._on_diagnostics, 100)
        self.force = node.create_publisher(Float64, name(topics.DESIRED_FORCE), 10)
        self.engage = node.create_client(SetBool, name(topics.ENGAGE))

    def _on_clock(self, msg: Clock) -> None:
        self.t = msg.clock.sec + msg.clock.nanosec * 1e-9

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        mine = f'{self.namespace.lstrip("/")}/sim_bridge: effort commands'
        for status in msg.status:
            if status.name == mine:
                self.commands = {v.key: v.value for v in status.values}

    def ready(self) -> bool:
        return None not in (self.t, self.contact, self.filtered) and bool(self.commands)


def graph_names(node, name: str, namespace: str) -> set[str]:
    """Return every topic and service name the node ``namespace/name`` uses."""
    out: set[str] = set()
    for query in (
        node.get_publisher_names_and_types_by_node,
        node.get_subscriber_names_and_types_by_node,
        node.get_service_names_and_types_by_node,
        node.get_client_names_and_types_by_node,
    ):
        out |= {topic for topic, _ in query(name, namespace)}
    return out


def test_two_namespaced_arms_press_their_own_forces_without_cross_talk(
    ros_process, ros_client, tmp_path
):
    scenario = f'scenario:={in_contact_scenario()}'
    procs = []
    for ns in FORCES:
        pair = topics.namespace_arguments(ns)
        procs.append(
            ros_process('sim_bridge_node', *pair, '-p', scenario, '-p', 'command_timeout:=1.0')
        )
        procs.append(
            ros_process('controller_node', *pair, '-p', scenario, '-p', 'use_sim_time:=true')
        )
    bag = tmp_path / 'left_bag'
    recorded = '[' + ','.join(topics.of_node(t) for t in RECORDED) + ']'
    procs.append(
        ros_process(
            'recorder_node',
            *topics.namespace_arguments('/left'),
            '-p',
            f'output:={bag}',
            '-p',
            f'topics:={recorded}',
        )
    )
    arms = {ns: Arm(ros_client, ns) for ns in FORCES}

    def report() -> str:
        return '\n'.join(p.failure_report() for p in procs)

    node = ros_client.node

    def recorder_subscribed() -> bool:  # it subscribes a topic once it sees its publisher
        return all(
            any(
                i.node_name == 'recorder'
                for i in node.get_subscriptions_info_by_topic(topics.resolve(t, '/left'))
            )
            for t in ('clock', *RECORDED[1:])
        )

    assert ros_client.spin_until(
        lambda: all(arm.ready() for arm in arms.values()) and recorder_subscribed(),
        START_TIMEOUT,
    ), report()

    # each sim's one commander is its own namespace's controller (expected_commander's default)
    for ns, arm in arms.items():
        assert arm.commands['commanders'] == f'{ns}/phri_controller', arm.commands
        assert arm.commands['expected_commander'] == f'{ns}/phri_controller', arm.commands

    # no node of a pair names anything outside its namespace but the shared names; its clock
    # is its pair's own
    pairs = [(n, ns) for n, ns in node.get_node_names_and_namespaces() if ns in FORCES]
    assert sorted(pairs) == sorted(
        [(n, ns) for ns in FORCES for n in ('phri_controller', 'sim_bridge')]
        + [('recorder', '/left')]
    ), pairs
    for name, ns in pairs:
        names = graph_names(node, name, ns)
        outside = {t for t in names if not t.startswith(ns + '/')} - SHARED
        assert not outside, f'{ns}/{name} uses {sorted(outside)}'
        assert f'{ns}/clock' in names, f'{ns}/{name} is not on its pair clock: {sorted(names)}'

    for ns, arm in arms.items():
        arm.force.publish(Float64(data=FORCES[ns]))
    starts = {}
    for ns, arm in arms.items():

        def advance(arm: Arm = arm) -> None:
            t = arm.t
            assert ros_client.spin_until(lambda: arm.t >= t + 0.05, START_TIMEOUT), report()

        ros_client.engage(arm.engage, advance, retry_if=ros_client.inputs_catching_up)
        starts[ns] = arm.t
    assert ros_client.spin_until(
        lambda: all(arm.t - starts[ns] >= PRESS_SECONDS for ns, arm in arms.items()),
        START_TIMEOUT,
    ), {ns: (starts[ns], arm.t) for ns, arm in arms.items()}

    # judged on each sim's own ground truth: each arm at its own command
    for ns, arm in arms.items():
        assert -arm.contact == pytest.approx(FORCES[ns], abs=0.3), (ns, arm.contact)
    assert all(p.alive() for p in procs), report()

    # the left recorder's bag: the left pair's names, read back as the contract's
    assert procs[-1].stop() == 0, procs[-1].failure_report()
    recording = read_bag(bag)
    assert recording.namespace == '/left'
    assert set(recording.counts) == set(RECORDED), recording.counts
    assert recording.counts[topics.DESIRED_FORCE] == 1  # the left command only
    truth = recording.series[topics.CONTACT_WRENCH]['force'][:, 2]
    assert -truth[-1] == pytest.approx(FORCES['/left'], abs=0.3)
