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
The environment every process of a graph runs in.

One private DDS domain, discovery kept on this machine, logs inside the run.
"""

from __future__ import annotations

from collections.abc import Mapping
import os
from pathlib import Path
import random

DOMAIN_IDS = range(1, 102)  # the DDS domains that need no extra port configuration


def ros_environment(
    log_dir: Path,
    domain_id: int | None = None,
    base: Mapping[str, str] | None = None,
    domain_ids: range = DOMAIN_IDS,
) -> dict[str, str]:
    """
    Return ``base`` (default ``os.environ``) with a graph's ROS settings.

    ``domain_id`` wins over ``ROS_DOMAIN_ID`` in ``base``; without either a random domain of
    ``domain_ids`` is chosen, so two runs on one machine rarely meet (tools that run beside a
    demo draw from another range). Discovery stays on the local host unless ``base`` says
    otherwise; rcl's logs go to ``log_dir``.
    """
    env = dict(os.environ if base is None else base)
    if domain_id is not None:
        env['ROS_DOMAIN_ID'] = str(domain_id)
    env.setdefault('ROS_DOMAIN_ID', str(random.SystemRandom().choice(domain_ids)))
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    env['ROS_LOG_DIR'] = str(log_dir)
    env.setdefault('RCUTILS_COLORIZED_OUTPUT', '0')
    return env


def adopt_ros_environment(env: Mapping[str, str]) -> None:
    """Put a graph's domain and discovery range into this process (for its own rclpy nodes)."""
    for key in ('ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE'):
        os.environ[key] = env[key]
    os.environ.setdefault('ROS_LOG_DIR', env['ROS_LOG_DIR'])
