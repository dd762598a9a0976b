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

"""The labelled telemetry arrays, written as the headless runner does and decoded by the report."""

from __future__ import annotations

from pathlib import Path

from builtin_interfaces.msg import Time
import numpy as np
from phri_controller.analysis.decode import labelled, read_bag
from phri_controller.control.controller import Telemetry
from phri_controller.description import labels, topics
from phri_controller.recording.writer import BagWriter
from phri_controller.ros.telemetry import TELEMETRY_TYPES, TelemetryMessages
import pytest

JOINTS = ('j1', 'j2', 'j3')


def test_sliding_surface_and_energies_decode_with_their_labels_and_stamps(tmp_path: Path):
    telemetry = TelemetryMessages(JOINTS, 'base')
    directory = tmp_path / 'bag'
    order = np.array([2, 0, 1])  # the model's order -> the published (joints) order
    with BagWriter(directory) as writer:
        for topic, cls in TELEMETRY_TYPES.items():
            msg_type = f'{cls.__module__.split(".")[0]}/msg/{cls.__name__}'
            writer.add_topic(topics.resolve(topic), msg_type)
        for k in range(4):
            tm = Telemetry(
                S=np.array([0.1, 0.2, 0.3]) * (k + 1), work=1.0 * k, excess_work=0.5 * k, tank=2.0
            )
            stamp = Time(sec=7, nanosec=250_000_000 + k * 5_000_000)
            for topic, msg in telemetry.fill(tm, stamp, order):
                # log times in another clock: the sample's time is its stamp element
                writer.write_msg(topics.resolve(topic), msg, 10**12 + k)
    bag = read_bag(directory)
    assert not bag.problems
    sliding = bag.series[topics.SLIDING_SURFACE]
    assert list(sliding['labels']) == list(JOINTS)
    assert sliding['stamp'] == pytest.approx(7.25 + 0.005 * np.arange(4))
    assert sliding['data'][3] == pytest.approx([1.2, 0.4, 0.8])  # S in the joints order
    passivity = bag.series[topics.PASSIVITY]
    assert list(passivity['labels']) == list(labels.PASSIVITY_LABELS)
    assert passivity['stamp'] == pytest.approx(sliding['stamp'])
    assert labelled(passivity, 'W') == pytest.approx([0.0, 1.0, 2.0, 3.0])
    assert labelled(passivity, 'excess_work') == pytest.approx([0.0, 0.5, 1.0, 1.5])
    assert labelled(passivity, 'tank') == pytest.approx([2.0] * 4)
    with pytest.raises(KeyError, match='tank_level'):
        labelled(passivity, 'tank_level')
