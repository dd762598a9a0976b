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
The payload services of controller_node over real DDS, with sim_bridge_node (short).

The fit itself is tested on sim data in test/unit/test_ft_sensor.py; here: the services exist
under the contract's names, take samples while passive, refuse with a reason when the poses are
too few or too similar, and refuse sampling while engaged.
"""

from __future__ import annotations

from pathlib import Path

from phri_controller.description import topics
import pytest
from rosgraph_msgs.msg import Clock
from std_srvs.srv import SetBool, Trigger
import yaml

pytestmark = pytest.mark.ros

SCENARIOS = Path(__file__).resolve().parents[2] / 'config' / 'scenarios'
START_TIMEOUT = 90.0  # s of wall time: two PyBullet/Pinocchio starts on 2 loaded cores


def test_payload_sample_and_identify_services(ros_process, ros_client, tmp_path):
    scenario = yaml.safe_load((SCENARIOS / 'plane_frictionless.yaml').read_text())
    scenario['sim_bridge']['surface']['placement']['depth'] = -0.04  # the tool in free space
    path = tmp_path / 'free.yaml'
    path.write_text(yaml.safe_dump(scenario))
    sim = ros_process('sim_bridge_node', '-p', f'scenario:={path}')
    ctl = ros_process('controller_node', '-p', f'scenario:={path}', '-p', 'use_sim_time:=true')
    node = ros_client.node
    clock = {'t': None}
    node.create_subscription(
        Clock, topics.CLOCK, lambda m: clock.update(t=m.clock.sec + m.clock.nanosec * 1e-9), 10
    )
    sample = node.create_client(Trigger, topics.of_node(topics.PAYLOAD_SAMPLE))
    identify = node.create_client(Trigger, topics.of_node(topics.PAYLOAD_IDENTIFY))
    engage = node.create_client(SetBool, topics.of_node(topics.ENGAGE))
    assert ros_client.spin_until(
        lambda: clock['t'] is not None and clock['t'] > 0.2, START_TIMEOUT
    ), (
        f'no sim time: sim alive {sim.alive()}, controller alive {ctl.alive()}\n'
        f'{ctl.failure_report()}'
    )

    first = ros_client.call(sample, Trigger.Request())
    assert first.success, first.message
    assert 'sample 1' in first.message
    few = ros_client.call(identify, Trigger.Request())
    assert not few.success and 'at least 3 poses' in few.message, few.message
    for _ in range(2):  # the same pose again
        assert ros_client.call(sample, Trigger.Request()).success
    similar = ros_client.call(identify, Trigger.Request())
    assert not similar.success and 'too similar' in similar.message, similar.message

    def advance() -> None:
        since = clock['t']
        assert ros_client.spin_until(lambda: clock['t'] - since >= 0.05, START_TIMEOUT)

    ros_client.engage(engage, advance, retry_if=ros_client.inputs_catching_up)
    refused = ros_client.call(sample, Trigger.Request())
    assert not refused.success and 'refused while' in refused.message, refused.message
    assert sim.alive() and ctl.alive()
