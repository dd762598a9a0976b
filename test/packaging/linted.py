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
What the ROS 2 linters check: every Python file of the package.

The paths ament_flake8, ament_pep257 and ament_copyright are given (test_flake8.py,
test_pep257.py, test_copyright.py), absolute so that the tests pass from any working directory.
"""

from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
LINTED = [
    str(REPO / name) for name in ('phri_controller', 'sim_bridge', 'test', 'launch', 'setup.py')
]
