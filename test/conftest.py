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
Suite-wide collection: the ROS tests run one at a time on one pytest-xdist worker.

``make test`` runs ``pytest -n auto --dist loadgroup``: the CPU-bound unit, closed-loop and
packaging tests spread over the workers, while every test marked ``ros`` (several processes over
DDS, with wall-clock watchdogs) joins the group ``ros`` and so never shares the machine with
another ROS test. Without xdist (plain ``pytest``) the marker is inert.
"""

from __future__ import annotations

import pytest


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    for item in items:
        if item.get_closest_marker('ros') is not None:
            item.add_marker(pytest.mark.xdist_group('ros'))
