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
The sim node's ``/diagnostics``: its pace and step time, and the status of the effort commands.

:class:`Counters` counts what happened to the commands; :class:`Diagnostics` keeps the wall-clock
bookkeeping between two reports and publishes them (docs/sim_node.md, "Diagnostics").
"""

from __future__ import annotations

from dataclasses import dataclass

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from phri_controller.description import topics
from phri_controller.ros_common.commanders import CommanderGuard
from rclpy.node import Node


@dataclass
class Counters:
    commands: int = 0
    rejected_length: int = 0
    rejected_nonfinite: int = 0
    saturated: int = 0
    hold_steps: int = 0
    steps_total: int = 0
    refused_commander: int = 0  # valid commands not applied: not exactly one expected commander


class Diagnostics:
    """The two statuses on ``/diagnostics``, published every ``period`` s of wall time."""

    def __init__(
        self,
        node: Node,
        node_name: str,
        scenario: str,
        lockstep: bool,
        dt: float,
        period: float,
        now: float,
    ) -> None:
        self.publisher = node.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, 10)
        self.node_name = node_name
        self.scenario = scenario
        self.lockstep = lockstep
        self.dt = dt
        self.period = period
        self.next = now
        self.last_wall = now
        self.last_steps = 0
        self.step_time = 0.0
        self.step_max = 0.0
        self.steps = 0

    def time_step(self, elapsed: float) -> None:
        """Count one physics step that took ``elapsed`` s of wall time."""
        self.step_time += elapsed
        if elapsed > self.step_max:
            self.step_max = elapsed
        self.steps += 1

    def publish(
        self,
        now: float,
        stamp: Time,
        steps: int,
        counters: Counters,
        status: tuple[int, str],
        holding: bool,
        guard: CommanderGuard,
        command_timeout: float,
    ) -> None:
        """Publish the statuses at wall time ``now``, sim time ``steps`` * dt, and start anew."""
        wall = now - self.last_wall
        sim = (counters.steps_total - self.last_steps) * self.dt
        rtf = sim / wall if wall > 0 else 0.0
        mean_step = self.step_time / self.steps if self.steps else 0.0
        level, message = status
        c = counters
        mode = 'lockstep' if self.lockstep else 'real-time'

        sim_status = DiagnosticStatus(
            level=DiagnosticStatus.OK,
            name=f'{self.node_name}: simulation',
            hardware_id='pybullet',
            message=f'{mode}, t = {steps * self.dt:.3f} s',
            values=[
                KeyValue(key='mode', value='lockstep' if self.lockstep else 'realtime'),
                KeyValue(key='scenario', value=self.scenario),
                KeyValue(key='sim_time', value=f'{steps * self.dt:.6f}'),
                KeyValue(key='steps', value=str(steps)),
                KeyValue(key='real_time_factor', value=f'{rtf:.3f}'),
                KeyValue(key='step_time_mean_ms', value=f'{mean_step * 1e3:.4f}'),
                KeyValue(key='step_time_max_ms', value=f'{self.step_max * 1e3:.4f}'),
            ],
        )
        cmd_status = DiagnosticStatus(
            level=level,
            name=f'{self.node_name}: effort commands',
            hardware_id='pybullet',
            message=message,
            values=[
                KeyValue(key='holding', value=str(holding).lower()),
                KeyValue(key='commands_received', value=str(c.commands)),
                KeyValue(
                    key='commands_rejected', value=str(c.rejected_length + c.rejected_nonfinite)
                ),
                KeyValue(key='rejected_wrong_length', value=str(c.rejected_length)),
                KeyValue(key='rejected_non_finite', value=str(c.rejected_nonfinite)),
                KeyValue(key='commands_over_effort_limit', value=str(c.saturated)),
                KeyValue(key='hold_steps', value=str(c.hold_steps)),
                KeyValue(key='command_steps', value=str(c.steps_total - c.hold_steps)),
                KeyValue(key='commanders', value=','.join(guard.publishers)),
                KeyValue(key='expected_commander', value=guard.expected_node),
                KeyValue(key='commands_refused_commander', value=str(c.refused_commander)),
                KeyValue(key='command_timeout', value=f'{command_timeout:g}'),
            ],
        )
        msg = DiagnosticArray(status=[sim_status, cmd_status])
        msg.header.stamp = Time(sec=stamp.sec, nanosec=stamp.nanosec)
        self.publisher.publish(msg)
        self.last_wall = now
        self.last_steps = c.steps_total
        self.step_time = 0.0
        self.step_max = 0.0
        self.steps = 0
        self.next = now + self.period
