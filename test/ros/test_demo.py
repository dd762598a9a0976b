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
`phri demo` end to end, and the headless variant with the same topics.

Three node processes over DDS, the scenario timeline played by the runner, the bag recorded, the
report written.
"""

from __future__ import annotations

import json
from pathlib import Path
import subprocess
import sys

import numpy as np
from phri_controller.apps.live_view import shipped_layout_topics
from phri_controller.description import graph, topics
import pytest
from rosbags.rosbag2 import Reader

# what the demo's recorder (no namespace) records
RECORDED_TOPICS = tuple(topics.resolve(name) for name in graph.RECORDED_TOPICS)
DERIVED_TOPICS = graph.DERIVED_TOPICS

pytestmark = pytest.mark.ros
PHRI = Path(sys.executable).parent / 'phri'


def _demo(
    args: list[str], env: dict[str, str], timeout: float = 400.0
) -> subprocess.CompletedProcess:
    return subprocess.run(
        [str(PHRI), 'demo', *args], env=env, capture_output=True, text=True, timeout=timeout
    )


def _stamps(bag: Path, topic: str) -> np.ndarray:
    from rosbags.typesys import get_typestore, Stores

    store = get_typestore(Stores.ROS2_JAZZY)
    with Reader(bag) as reader:
        conns = [c for c in reader.connections if c.topic == topic]
        return np.array(
            [
                (lambda m: m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec)(
                    store.deserialize_cdr(raw, c.msgtype)
                )
                for c, _, raw in reader.messages(connections=conns)
            ]
        )


def _check_bag_reads_back(bag: Path) -> None:
    """
    Check that the bag opens in rosbags (directory and lone .mcap) and mcap_ros2's decoder.

    Every message deserializes; counts agree; log times are monotonic per topic.
    """
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    from rosbags.highlevel import AnyReader

    with Reader(bag) as reader:
        expected = {c.topic: c.msgcount for c in reader.connections}
    mcap_file = next(bag.glob('*.mcap'))
    with AnyReader([mcap_file]) as reader:
        seen: dict[str, int] = {}
        last: dict[str, int] = {}
        for conn, log_time, raw in reader.messages():
            reader.deserialize(raw, conn.msgtype)
            seen[conn.topic] = seen.get(conn.topic, 0) + 1
            assert log_time >= last.get(conn.topic, 0), conn.topic
            last[conn.topic] = log_time
    assert seen == expected
    with open(mcap_file, 'rb') as stream:
        decoded = sum(
            1
            for _ in make_reader(
                stream, decoder_factories=[DecoderFactory()]
            ).iter_decoded_messages()
        )
    assert decoded == sum(expected.values())


def _tf_tool_errors(bag: Path, gap_ns: int = 2_500_000) -> tuple[int, float, float]:
    """
    Compose the recorder's /tf_static + /tf base -> tool at each /tf stamp, as a viewer does.

    Compared with the /phri_controller/tool_pose nearest in stamp, at most ``gap_ns`` apart,
    decoded by Foxglove's decoder (mcap_ros2). The recorder's /tf is on 5 ms slots of the joint
    states' stamps and the controller's telemetry every 5th answered state, in a phase the run
    sets, so the nearest pair is up to 2.5 ms apart: at most 0.04 mm of motion at the slide's
    1.5 cm/s, far inside the bound. Returns (poses compared, max position error m, max angle
    error deg).
    """
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    from phri_controller.description.frames import compose, Transform
    import pinocchio as pin

    def transform(t):
        p, r = t.transform.translation, t.transform.rotation
        return Transform(
            t.header.frame_id, t.child_frame_id, np.array([p.x, p.y, p.z]),
            np.array([r.x, r.y, r.z, r.w]),
        )

    def ns(header):
        return header.stamp.sec * 1_000_000_000 + header.stamp.nanosec

    static, moving, poses = [], {}, []
    with open(next(bag.glob('*.mcap')), 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        wanted = ['/tf', '/tf_static', '/phri_controller/tool_pose']
        for _, channel, _, msg in reader.iter_decoded_messages(topics=wanted):
            if channel.topic == '/tf_static':
                static = [transform(t) for t in msg.transforms]
            elif channel.topic == '/tf':
                moving[ns(msg.transforms[0].header)] = [transform(t) for t in msg.transforms]
            else:
                poses.append(msg)
    errors = []
    stamps = np.array(sorted(moving))
    for pose in poses:
        nearest = int(stamps[np.argmin(np.abs(stamps - ns(pose.header)))])
        if abs(nearest - ns(pose.header)) > gap_ns:
            continue
        chain = compose(static + moving[nearest], pose.header.frame_id, 'tool')
        p, o = pose.pose.position, pose.pose.orientation
        rotation = pin.Quaternion(o.w, o.x, o.y, o.z).toRotationMatrix()
        errors.append(
            (
                np.linalg.norm(chain[:3, 3] - [p.x, p.y, p.z]),
                np.degrees(np.linalg.norm(pin.log3(rotation.T @ chain[:3, :3]))),
            )
        )
    worst = np.max(errors, axis=0) if errors else (np.nan, np.nan)
    return len(errors), float(worst[0]), float(worst[1])


def _bag_topics(bag: Path) -> dict[str, int]:
    with Reader(bag) as reader:
        return {c.topic: c.msgcount for c in reader.connections}


def test_phri_demo_records_the_run_and_writes_its_report(ros_env, tmp_path):
    out = tmp_path / 'runs' / 'demo'
    done = _demo(['--scenario', 'plane_friction', '--duration', '3', '--out', str(out)], ros_env)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    assert 'bag written' in done.stdout and str(out) in done.stdout
    assert 'report:' in done.stdout
    _check_bag_reads_back(out)
    counts = _bag_topics(out)
    # the shipped Foxglove layout shows nothing this bag lacks (its 3D view, plots and mode)
    missing = [t for t in shipped_layout_topics() + ['/tf', '/tf_static'] if not counts.get(t)]
    assert not missing, (missing, sorted(counts))
    # every node's topics made it into the bag, the sim's at 1 kHz for at least the 3 s
    for topic in RECORDED_TOPICS + DERIVED_TOPICS:
        if topic not in ('/phri_controller/desired_force',):
            assert counts.get(topic, 0) > 0, (topic, counts)
    assert counts['/phri/run'] == 1
    # nothing lost while the timeline ran: one /joint_states per 1 ms step from t0 to t0 + 3 s
    t0 = json.loads((out / 'report' / 'metrics.json').read_text())['t0_sim_s']
    stamps = _stamps(out, '/joint_states')
    during = stamps[(stamps >= t0) & (stamps <= t0 + 3.0)]
    assert during[0] - t0 < 0.002 and t0 + 3.0 - during[-1] < 0.002
    assert np.all(np.round(np.diff(during) * 1e3) == 1), 'a state is missing from the bag'
    metrics = json.loads((out / 'report' / 'metrics.json').read_text())
    assert metrics['scenario'] == 'plane_friction' and metrics['phases_source'] == 'metadata'
    assert [p['name'] for p in metrics['phases']][0] == 'align'
    assert metrics['events']['peak_contact_force_N'] < 20.0
    # the run announced what the report judges with: no fallback to the installed scenario file
    assert not [n for n in metrics['notes'] if 'lacks' in n or 'assumed' in n], metrics['notes']
    # the 3D view: the recorder's /tf (from the recorded joint states and URDF) composed to the
    # tool agrees with the controller's tool pose of the same stamp
    compared, position, angle = _tf_tool_errors(out)
    assert compared >= 100 and position < 1e-3 and angle < 0.1, (compared, position, angle)
    report = (out / 'report' / 'report.md').read_text()
    assert '## The scene' in report and (out / 'report' / 'scene_0.png').stat().st_size > 10_000


def test_headless_demo_writes_the_same_topics(ros_env, tmp_path):
    out = tmp_path / 'runs' / 'headless'
    done = _demo(
        ['--headless', '--scenario', 'plane_friction', '--duration', '1', '--out', str(out)],
        ros_env,
    )
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    _check_bag_reads_back(out)
    counts = _bag_topics(out)
    ros_only = {'/diagnostics'}  # no nodes, so no node diagnostics
    wanted = set(RECORDED_TOPICS + DERIVED_TOPICS) - ros_only
    assert wanted <= set(counts), wanted - set(counts)
    assert counts['/phri/run'] == 1 and counts['/phri_controller/desired_force'] == 1
    assert (
        counts['/phri_controller/desired_velocity'] == 11
    )  # t = 0 and every 0.1 s, like the ROS runner
    metrics = json.loads((out / 'report' / 'metrics.json').read_text())
    assert not [n for n in metrics['notes'] if 'lacks' in n or 'assumed' in n], metrics['notes']
    assert counts['/joint_states'] == 1001  # t = 0 ... 1 s at 1 kHz, deterministic


def test_phri_demo_with_the_panda_records_and_judges_the_panda(ros_env, tmp_path):
    """
    The whole graph on another robot: the bag carries its description, the report its joints.

    Judged from ground truth after the 5 s alignment with the Sec. V-C bound.
    """
    out = tmp_path / 'runs' / 'panda'
    done = _demo(
        ['--robot', 'panda', '--scenario', 'plane_friction', '--duration', '7', '--out', str(out)],
        ros_env,
    )
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    _check_bag_reads_back(out)
    counts = _bag_topics(out)
    assert counts['/robot_description'] == 1 and counts['/phri/run'] == 1
    metrics = json.loads((out / 'report' / 'metrics.json').read_text())
    assert metrics['robot'] == 'panda'
    assert metrics['joints'] == [f'panda_joint{i}' for i in range(1, 8)]
    assert metrics['effort_limits_from'] == topics.ROBOT_DESCRIPTION
    slide = next(p for p in metrics['phases'] if p['name'] == 'slide+')
    assert slide['force_error_truth']['max_abs'] < 0.5, (
        slide['force_error_truth'],
        metrics['notes'],
        done.stdout[-3000:],
    )
    pos = slide['position_error_commanded']  # against the user's command (the paper's Fig. 12)
    assert pos['max_abs'] < 0.002, pos  # <= 0.2 cm
