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
The user-side ROS commands of ``phri`` (pub force/velocity, engage, zero-ft, reset).

Each is run as its own process against real DDS peers: the sim for ``reset``, test-side
subscribers/services standing in for the controller's for the others.
"""

from __future__ import annotations

import signal
import subprocess
import sys

from geometry_msgs.msg import TwistStamped
from phri_controller.description import topics
from phri_controller.description.robot import TOOL_FRAME
import pytest
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64
from std_srvs.srv import SetBool, Trigger

pytestmark = pytest.mark.ros

WAIT = 60.0


class Command:
    """
    Run ``python -m phri_controller.apps.user_commands ARGS`` as a subprocess.

    It is spun alongside the client.
    """

    def __init__(self, ros_env, *args: str) -> None:
        self.proc = subprocess.Popen(
            [sys.executable, '-m', 'phri_controller.apps.user_commands', *args],
            env=ros_env,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )

    def finish(self, client) -> tuple[int, str, str]:
        assert client.spin_until(lambda: self.proc.poll() is not None, WAIT), (
            'user command did not finish'
        )
        out, err = self.proc.communicate()
        return self.proc.returncode, out, err


def test_pub_force_and_velocity_reach_a_subscriber(ros_env, ros_client):
    forces: list[float] = []
    twists: list[TwistStamped] = []
    ros_client.node.create_subscription(
        Float64, topics.of_node(topics.DESIRED_FORCE), lambda m: forces.append(m.data), 10
    )
    ros_client.node.create_subscription(
        TwistStamped, topics.of_node(topics.DESIRED_VELOCITY), twists.append, 10
    )
    code, out, err = Command(ros_env, 'pub', 'force', '5.5').finish(ros_client)
    assert code == 0, err
    assert ros_client.spin_until(lambda: forces, 10.0)
    assert forces == [5.5]
    assert '5.5 N' in out
    code, out, err = Command(ros_env, 'pub', 'velocity', '-0.02', '0.01', '--once').finish(
        ros_client
    )
    assert code == 0, err
    assert ros_client.spin_until(lambda: twists, 10.0)
    twist = twists[0]
    assert twist.header.frame_id == TOOL_FRAME
    assert (twist.twist.linear.x, twist.twist.linear.y, twist.twist.linear.z) == (-0.02, 0.01, 0.0)
    assert (twist.twist.angular.x, twist.twist.angular.y, twist.twist.angular.z) == (0.0, 0.0, 0.0)


def test_pub_velocity_keeps_the_deadman_fed_until_interrupted(ros_env, ros_client):
    twists: list[TwistStamped] = []
    ros_client.node.create_subscription(
        TwistStamped, topics.of_node(topics.DESIRED_VELOCITY), twists.append, 100
    )
    command = Command(ros_env, 'pub', 'velocity', '0', '0.015', '--rate', '20')
    assert ros_client.spin_until(lambda: len(twists) >= 10, WAIT), f'only {len(twists)} messages'
    command.proc.send_signal(signal.SIGINT)
    code, out, err = command.finish(ros_client)
    assert code == 0, err
    assert all(t.twist.linear.y == 0.015 for t in twists)
    assert 'until Ctrl-C' in out


@pytest.mark.parametrize(
    'args, needle',
    [
        (['pub', 'force', '-1'], 'must be >= 0'),
        (['pub', 'force', 'nan'], 'must be finite'),
        (['pub', 'velocity', '0.1'], 'VY'),
        (['pub', 'force', '1', '--timeout', '0'], 'must be > 0'),
    ],
)
def test_bad_arguments_exit_2_with_reason(ros_env, args, needle):
    result = subprocess.run(
        [sys.executable, '-m', 'phri_controller.apps.user_commands', *args],
        env=ros_env,
        capture_output=True,
        text=True,
        timeout=WAIT,
    )
    assert result.returncode == 2
    assert needle in result.stderr


def test_no_controller_exits_1_and_says_so(ros_env, ros_client):
    code, _, err = Command(ros_env, 'pub', 'force', '1', '--timeout', '1').finish(ros_client)
    assert code == 1
    assert 'no subscriber on /phri_controller/desired_force' in err
    code, _, err = Command(ros_env, 'zero-ft', '--timeout', '1').finish(ros_client)
    assert code == 1
    assert 'service /phri_controller/zero_ft not available' in err


def test_engage_off_and_zero_ft_call_the_services(ros_env, ros_client):
    requests: list[bool] = []

    def on_engage(request, response):
        requests.append(request.data)
        response.success = request.data  # refuse --off, to see the refusal path too
        response.message = 'engaged' if request.data else 'cannot disengage now'
        return response

    def on_zero(_request, response):
        response.success = True
        response.message = 'bias taken'
        return response

    ros_client.node.create_service(SetBool, topics.of_node(topics.ENGAGE), on_engage)
    ros_client.node.create_service(Trigger, topics.of_node(topics.ZERO_FT), on_zero)
    code, out, err = Command(ros_env, 'engage').finish(ros_client)
    assert code == 0, err
    assert 'engaged' in out
    code, out, err = Command(ros_env, 'engage', '--off').finish(ros_client)
    assert code == 1
    assert 'refused: cannot disengage now' in err
    assert requests == [True, False]
    code, out, err = Command(ros_env, 'zero-ft').finish(ros_client)
    assert code == 0, err
    assert 'bias taken' in out


def test_commands_reach_the_pair_of_their_namespace_and_node_name(ros_env, ros_client):
    """``--namespace /left --node arm``: /left/arm/engage, /left/arm/desired_force; no other."""
    requests: list[bool] = []
    forces: list[float] = []

    def on_engage(request, response):
        requests.append(request.data)
        response.success, response.message = True, 'engaged'
        return response

    ros_client.node.create_service(SetBool, '/left/arm/engage', on_engage)
    ros_client.node.create_subscription(
        Float64, '/left/arm/desired_force', lambda m: forces.append(m.data), 10
    )
    pair = ('--namespace', '/left', '--node', 'arm')
    code, out, err = Command(ros_env, 'engage', *pair).finish(ros_client)
    assert code == 0, err
    assert out.startswith('/left/arm/engage: engaged') and requests == [True]
    code, out, err = Command(ros_env, 'pub', 'force', '3', *pair).finish(ros_client)
    assert code == 0, err
    assert ros_client.spin_until(lambda: forces, 10.0) and forces == [3.0]
    code, _, err = Command(ros_env, 'engage', '--namespace', 'left').finish(ros_client)
    assert code == 2 and 'must be absolute' in err


def test_reset_puts_the_sim_clock_back_to_zero(ros_env, ros_process, ros_client):
    clock: list[int] = []
    # The free-running sim publishes /clock at 1 kHz: a deep queue keeps the reset's 0 even when
    # this process is descheduled for a while (a shallow one loses it on a loaded machine).
    ros_client.node.create_subscription(
        Clock, topics.CLOCK, lambda m: clock.append(m.clock.sec * 10**9 + m.clock.nanosec), 100_000
    )
    sim = ros_process('sim_bridge_node', '-p', 'lockstep:=false')
    assert ros_client.spin_until(lambda: clock and clock[-1] > 100_000_000, WAIT), (
        sim.failure_report()
    )
    n = len(clock)
    code, out, err = Command(ros_env, 'reset').finish(ros_client)
    assert code == 0, err + sim.failure_report()
    assert 'sim time 0' in out
    assert ros_client.spin_until(lambda: 0 in clock[n:], 10.0), 'no /clock 0 after the reset'


def test_registers_with_the_phri_dispatcher():
    """The subcommands plug into ``phri`` (phri_controller.apps.cli), no name clashing."""
    import argparse

    from phri_controller.apps import cli, user_commands

    parser = cli.build_parser()
    if 'phri_controller.apps.user_commands' not in cli.COMMAND_MODULES:
        subparsers = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
        user_commands.add_parser(subparsers)
    for argv in (
        ['pub', 'force', '2'],
        ['pub', 'velocity', '-0.01', '0'],
        ['engage', '--off'],
        ['zero-ft'],
        ['reset'],
    ):
        args = parser.parse_args(argv)
        assert args._run is user_commands.run, argv
    assert parser.parse_args(['engage', '--off']).off is True
    assert parser.parse_args(['pub', 'velocity', '-0.01', '0']).vx == -0.01
