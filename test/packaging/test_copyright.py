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
Every Python file starts with a copyright notice and the Apache-2.0 license header.

ament_copyright does the check on a ROS 2 Jazzy install; it has no wheel on PyPI, so without it
the same check is done here: after an optional shebang or coding line and blank lines, the
file's first comment block holds a `Copyright YEAR NAME` line followed by the standard
Apache-2.0 header (the one ament_copyright's apache2 template matches, whitespace aside).
It is a little stricter than ament_copyright: the header must be the file's first comment
block, and empty files need one too.
"""

import importlib.util
from pathlib import Path
import re

from linted import LINTED, REPO
import pytest

APACHE_2_HEADER = """
Licensed under the Apache License, Version 2.0 (the "License");
you may not use this file except in compliance with the License.
You may obtain a copy of the License at

    http://www.apache.org/licenses/LICENSE-2.0

Unless required by applicable law or agreed to in writing, software
distributed under the License is distributed on an "AS IS" BASIS,
WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
See the License for the specific language governing permissions and
limitations under the License.
"""
YEARS = r'\d{4}(?:-\d{4})?(?:,\s*\d{4}(?:-\d{4})?)*'
COPYRIGHT = re.compile(rf'copyright(?:\s+\(c\))?\s+{YEARS},?\s+\S', re.IGNORECASE)


def python_files(paths: list[str]) -> list[Path]:
    """Return the .py files of paths, skipping folders that start with '.' or '_'."""
    files = []
    for path in map(Path, paths):
        if path.is_file():
            files.append(path)
            continue
        for file in sorted(path.rglob('*.py')):
            inner = file.relative_to(path).parts[:-1]
            if not any(part.startswith(('.', '_')) for part in inner):
                files.append(file)
    return files


def header_problem(text: str) -> str | None:
    """Return what the file's copyright and license header lacks, or None if it is complete."""
    lines = text.splitlines()
    while lines and (lines[0].startswith('#!') or re.match(r'#.*coding[:=]', lines[0])):
        lines.pop(0)
    while lines and not lines[0].strip():
        lines.pop(0)
    block = []
    for line in lines:
        if not line.startswith('#'):
            break
        block.append(line[1:])
    if not block:
        return 'no comment block at the top of the file'
    after_notice = next(
        (i + 1 for i, line in enumerate(block) if COPYRIGHT.match(line.strip())), None
    )
    if after_notice is None:
        return 'no copyright notice (Copyright YEAR NAME) in the first comment block'
    after = ' '.join(' '.join(block[after_notice:]).split())
    if ' '.join(APACHE_2_HEADER.split()) not in after:
        return 'no Apache-2.0 license header after the copyright notice'
    return None


@pytest.mark.copyright
@pytest.mark.linter
def test_copyright():
    if importlib.util.find_spec('ament_copyright') is not None:  # a ROS 2 Jazzy install
        from ament_copyright.main import main

        assert main(argv=LINTED) == 0, 'Found errors'
    else:  # the same check, here
        files = python_files(LINTED)
        for name in ('setup.py', 'launch/sim.launch.py', 'phri_controller/control/law.py'):
            assert REPO / name in files, name
        assert Path(__file__) in files
        problems = [f'{f}: {why}' for f in files if (why := header_problem(f.read_text()))]
        assert not problems, '\n'.join(problems)


def test_the_header_check_fails_on_files_without_the_header(tmp_path):
    good = Path(__file__).read_text()
    assert header_problem(good) is None
    assert header_problem('#!/usr/bin/env python3\n# -*- coding: utf-8 -*-\n\n' + good) is None
    no_header = '"""A module."""\n\nx = 1\n'
    assert header_problem(no_header) == 'no comment block at the top of the file'
    assert header_problem('') == 'no comment block at the top of the file'
    no_notice = good.replace('Copyright 2026', 'Written in 2026', 1)
    assert header_problem(no_notice).startswith('no copyright notice')
    other_license = good.replace('Apache License, Version 2.0', 'MIT License', 1)
    assert header_problem(other_license).startswith('no Apache-2.0 license header')
    below_code = no_header + good
    assert header_problem(below_code) == 'no comment block at the top of the file'
    # and the file walk finds a file without a header, however deep
    (tmp_path / 'pkg' / 'sub').mkdir(parents=True)
    (tmp_path / 'pkg' / 'sub' / 'bad.py').write_text(no_header)
    (tmp_path / 'pkg' / '__pycache__').mkdir()
    (tmp_path / 'pkg' / '__pycache__' / 'skipped.py').write_text(no_header)
    assert python_files([str(tmp_path / 'pkg')]) == [tmp_path / 'pkg' / 'sub' / 'bad.py']
