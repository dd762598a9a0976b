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
The physical robot, stated once: a robot profile, its wrist F/T sensor and the end tool.

A robot is configuration, not code: a :class:`RobotProfile` (``config/robots/NAME.yaml``, or a
YAML file of the user's) names the URDF, the controlled joints (base to tip), the base frame,
the link the F/T sensor is mounted on, what to take off the arm (a gripper), the tool, named
start postures, and per-robot defaults for the controller and the simulator. Both the
simulator (PyBullet) and the controller's model (Pinocchio) load the URDF that
:func:`build_urdf` makes of it, so the two see the same links, masses, limits and frames. From
the robot's URDF the function

* keeps the controlled joints movable (a continuous joint becomes revolute within its URDF
  limits, so that configuration and velocity have the same size) and turns every other movable
  joint into a fixed one;
* removes the profile's ``remove`` subtrees (a gripper) and mounts the paper's end tool
  (Fig. 2) instead: a rigid partial sphere of radius ``r_R`` whose centre sits ``r_off`` behind
  the F/T sensor on the tool axis;
* adds the frames ``ft_sensor`` (at the sensor, where the profile puts it on its parent link)
  and ``tool`` (the tool tip, ``r_R - r_off`` beyond the sensor on the same axis);
* applies the profile's limit overrides, and resolves mesh paths so PyBullet finds them (or,
  for ``/robot_description``, writes them as ``package://`` / ``file://`` URIs for viewers).

Frames (REP-103). The base frame is the profile's. The sensor and tool frames share their axes;
their z axis is the approach axis and points out of the wrist, through the tool tip, towards
the surface being touched. A wrench is always the one the environment exerts on the tool, so
pressing on a surface in front of the tool reads a *negative* ``f_z``.

This module does no ROS and no physics; it states facts, checks them and writes XML.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
import hashlib
from pathlib import Path
from typing import Any
import xml.etree.ElementTree as ET

import numpy as np
from phri_controller.description.files import (
    config_dir,
    example_robot_data_dir,
    package_share,
    write_cached,
)
import yaml

SENSOR_FRAME = 'ft_sensor'
TOOL_FRAME = 'tool'
TOOL_BODY = 'phri_tool_body'
DEFAULT_ROBOT = 'baxter'
URDF_FROM_TOPIC = 'topic'  # a profile's urdf: take the robot description from /robot_description
ERD_PREFIX = 'example-robot-data:'  # a profile's urdf inside example-robot-data's share folder
PROFILE_KEYS = (
    'name',
    'description',
    'urdf',
    'joints',
    'base_frame',
    'sensor',
    'effort_includes_gravity',
    'remove',
    'tool',
    'limits',
    'postures',
    'phri_controller',
    'sim_bridge',
)


@dataclass(frozen=True)
class ToolGeometry:
    """
    The end tool of Fig. 2: a rigid partial sphere behind/after the wrist F/T sensor.

    ``r_off``: distance from the sphere centre to the sensor origin (the centre lies on the
    tool axis, behind the sensor), m. ``r_R``: sphere radius, m, larger than ``r_off`` so the
    sphere protrudes ``r_R - r_off`` beyond the sensor. ``mass``: kg (what the sensor carries).
    ``com``: its centre of mass in the sensor frame, m (None: the sphere centre, (0, 0, -r_off)).
    The paper gives no dimensions; these were chosen so that the F/T noise of Sec. V-C
    (sigma 0.0315 N*m) moves the torque-derived attitude estimate by less than its 0.01 claim.
    """

    r_off: float = 0.05
    r_R: float = 0.08
    mass: float = 0.3
    com: tuple[float, float, float] | None = None

    def __post_init__(self) -> None:
        if not (self.r_off > 0.0 and self.r_R > self.r_off):
            raise ValueError(
                f'tool geometry needs 0 < r_off < r_R, got r_off={self.r_off}, r_R={self.r_R}'
            )
        if not self.mass > 0.0:
            raise ValueError(f'tool mass must be > 0, got {self.mass}')
        if self.com is not None and (
            len(self.com) != 3 or not all(np.isfinite(v) for v in self.com)
        ):
            raise ValueError(f'tool com must be 3 finite numbers (m), got {self.com}')

    @property
    def centre_of_mass(self) -> tuple[float, float, float]:
        """Return the tool's centre of mass in the sensor frame, m."""
        return (0.0, 0.0, -self.r_off) if self.com is None else self.com

    @property
    def tip_offset(self) -> float:
        """Distance from the sensor origin to the tool tip on the tool axis (|r_d|, eq. 54ff)."""
        return self.r_R - self.r_off

    @property
    def lever_bound(self) -> float:
        """Return a known bound r_m on |r_e| for misalignments up to 90 deg (eqs. 69, 70)."""
        return float((self.r_off**2 + self.r_R**2) ** 0.5)

    @classmethod
    def from_dict(cls, d: Mapping[str, Any], where: str = 'tool') -> ToolGeometry:
        """Return the tool of a mapping {r_off, r_R, mass, com} (missing keys: the defaults)."""
        unknown = set(d) - {'r_off', 'r_R', 'mass', 'com'}
        if unknown:
            raise ValueError(
                f'{where}: unknown key(s) {sorted(unknown)}; allowed: com, mass, r_R, r_off'
            )
        try:
            kw: dict[str, Any] = {k: float(v) for k, v in d.items() if k != 'com'}
            if d.get('com') is not None:
                kw['com'] = _vector3(d['com'], f'{where}.com')
            return cls(**kw)
        except (TypeError, ValueError) as err:
            raise ValueError(f'{where}: {err}') from None


def misalignment_angle_deg(normal_tool: np.ndarray) -> np.ndarray:
    """
    Angle between the tool's approach axis (+z) and the inward surface normal, degrees.

    ``normal_tool`` is the unit outward surface normal in the tool frame, shape (3,) or (N, 3);
    aligned means the tool z axis points straight into the surface, n = (0, 0, -1). The angle
    is arccos(-n_z / |n|), computed as atan2(|n_xy|, -n_z), the same angle but accurate near 0.
    A zero normal (no contact) gives NaN.
    """
    n = np.asarray(normal_tool, dtype=float)
    angle = np.degrees(np.arctan2(np.hypot(n[..., 0], n[..., 1]), -n[..., 2]))
    return np.where(np.linalg.norm(n, axis=-1) > 0, angle, np.nan)


# --------------------------------------------------------------------------- robot profiles


@dataclass(frozen=True)
class RobotProfile:
    """
    One robot, as configuration (see the module docstring and docs/robots.md).

    ``urdf`` is ``example-robot-data:<path below its share folder>``, a file path (absolute, or
    relative to the profile's file), or ``topic`` (the controller takes the robot description
    from /robot_description; a simulator needs a file). ``joints`` are the controlled joints,
    base to tip. ``postures`` map a name to joint positions (rad, in ``joints`` order).
    ``phri_controller`` and ``sim_bridge`` are this robot's defaults for those sections of a
    scenario (the scenario's own values win).
    """

    name: str
    urdf: str
    joints: tuple[str, ...]
    base_frame: str
    sensor_parent: str
    sensor_xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    sensor_rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    remove: tuple[str, ...] = ()
    tool: ToolGeometry = ToolGeometry()
    effort_limits: Mapping[str, float] = field(default_factory=dict)
    velocity_limits: Mapping[str, float] = field(default_factory=dict)
    # True: the robot applies exactly the commanded joint torque (our sim); False: it adds its own
    # gravity compensation to the command (Franka's FCI, Kinova's torque mode, an unsuppressed
    # Baxter), so the controller must leave its gravity model out (docs/robots.md)
    effort_includes_gravity: bool = True
    postures: Mapping[str, tuple[float, ...]] = field(default_factory=dict)
    controller: Mapping[str, Any] = field(default_factory=dict)
    sim: Mapping[str, Any] = field(default_factory=dict)
    description: str = ''
    source: Path | None = None  # the YAML file it was read from

    @property
    def n(self) -> int:
        """Return the number of controlled joints."""
        return len(self.joints)

    def posture(self, name: str) -> tuple[float, ...]:
        """Return a named posture; ValueError naming the known ones."""
        if name not in self.postures:
            raise ValueError(
                f'robot {self.name!r} has no posture {name!r}; '
                f'its postures: {sorted(self.postures)}'
            )
        return self.postures[name]

    def urdf_path(self) -> Path:
        """Return the robot's own URDF file (before :func:`build_urdf`)."""
        if self.urdf == URDF_FROM_TOPIC:
            raise ValueError(
                f'robot {self.name!r} takes its URDF from /robot_description (urdf: topic); '
                'a simulator needs a URDF file'
            )
        if self.urdf.startswith(ERD_PREFIX):
            path = example_robot_data_dir() / self.urdf.removeprefix(ERD_PREFIX)
        else:
            path = Path(self.urdf)
            if not path.is_absolute() and self.source is not None:
                path = self.source.parent / path
        if not path.is_file():
            raise FileNotFoundError(f'robot {self.name!r}: URDF {path} not found')
        return path


def robot_names() -> list[str]:
    """Return the names of the profiles shipped in config/robots."""
    return sorted(p.stem for p in (config_dir() / 'robots').glob('*.yaml'))


def robot_path(name_or_path: str) -> Path:
    """Return the profile file of a name (config/robots/NAME.yaml) or a YAML path."""
    candidate = Path(name_or_path)
    if candidate.suffix in ('.yaml', '.yml') and candidate.is_file():
        return candidate
    path = config_dir() / 'robots' / f'{name_or_path}.yaml'
    if not path.is_file():
        raise ValueError(
            f'unknown robot {name_or_path!r}: not a file, and not one of {robot_names()}'
        )
    return path


def load_robot(name_or_path: str = DEFAULT_ROBOT) -> RobotProfile:
    """Read and check a robot profile; ValueError naming the file and the field at fault."""
    path = robot_path(name_or_path)
    data = yaml.safe_load(path.read_text()) or {}
    try:
        return profile_from_dict(data, path)
    except ValueError as err:
        raise ValueError(f'robot profile {path}: {err}') from None


def robot_problem(value: str) -> str | None:
    """Return why ``value`` names no loadable robot profile, or None (a parameter check)."""
    try:
        load_robot(value)
    except (ValueError, OSError) as err:
        return str(err)
    return None


def profile_from_dict(data: Mapping[str, Any], source: Path | None = None) -> RobotProfile:
    """Return the profile a mapping describes (the YAML's content), checked."""
    if not isinstance(data, Mapping):
        raise ValueError('top level must be a mapping')
    unknown = set(data) - set(PROFILE_KEYS)
    if unknown:
        raise ValueError(f'unknown key(s) {sorted(unknown)}; allowed: {list(PROFILE_KEYS)}')
    for key in ('name', 'urdf', 'joints', 'base_frame', 'sensor'):
        if key not in data:
            raise ValueError(f'{key}: missing (required)')
    joints = _names(data['joints'], 'joints')
    if not joints or len(set(joints)) != len(joints):
        raise ValueError(f'joints: must name each controlled joint once, got {list(joints)}')
    sensor = _mapping(data['sensor'], 'sensor', {'parent', 'xyz', 'rpy'})
    if 'parent' not in sensor:
        raise ValueError('sensor.parent: missing (the link the F/T sensor is mounted on)')
    limits = _mapping(data.get('limits'), 'limits', {'effort', 'velocity'})
    postures = {}
    for name, value in _mapping(data.get('postures'), 'postures', None).items():
        postures[str(name)] = _posture(value, joints, f'postures.{name}')
    return RobotProfile(
        name=str(data['name']),
        description=str(data.get('description', '')).strip(),
        urdf=str(data['urdf']),
        joints=joints,
        base_frame=str(data['base_frame']),
        sensor_parent=str(sensor['parent']),
        sensor_xyz=_vector3(sensor.get('xyz', (0.0, 0.0, 0.0)), 'sensor.xyz'),
        sensor_rpy=_vector3(sensor.get('rpy', (0.0, 0.0, 0.0)), 'sensor.rpy'),
        remove=_names(data.get('remove') or (), 'remove'),
        tool=ToolGeometry.from_dict(_mapping(data.get('tool'), 'tool', None)),
        effort_limits=_limits(limits.get('effort'), joints, 'limits.effort'),
        velocity_limits=_limits(limits.get('velocity'), joints, 'limits.velocity'),
        effort_includes_gravity=_flag(
            data.get('effort_includes_gravity', True), 'effort_includes_gravity'
        ),
        postures=postures,
        controller=dict(_mapping(data.get('phri_controller'), 'phri_controller', None)),
        sim=dict(_mapping(data.get('sim_bridge'), 'sim_bridge', None)),
        source=source,
    )


def _flag(value: Any, where: str) -> bool:
    if not isinstance(value, bool):
        raise ValueError(f'{where}: must be true or false, got {value!r}')
    return value


def _mapping(value: Any, where: str, allowed: set[str] | None) -> Mapping[str, Any]:
    if value is None:
        return {}
    if not isinstance(value, Mapping):
        raise ValueError(f'{where}: must be a mapping, got {value!r}')
    if allowed is not None and set(value) - allowed:
        raise ValueError(
            f'{where}: unknown key(s) {sorted(set(value) - allowed)}; allowed: {sorted(allowed)}'
        )
    return value


def _names(value: Any, where: str) -> tuple[str, ...]:
    if isinstance(value, str) or not isinstance(value, (list, tuple)):
        raise ValueError(f'{where}: must be a list of names, got {value!r}')
    return tuple(str(v) for v in value)


def _number(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value):
        raise ValueError(f'{where}: must be a finite number, got {value!r}')
    return float(value)


def _vector3(value: Any, where: str) -> tuple[float, float, float]:
    if not isinstance(value, (list, tuple)) or len(value) != 3:
        raise ValueError(f'{where}: must be 3 numbers, got {value!r}')
    x, y, z = (_number(v, f'{where}[{i}]') for i, v in enumerate(value))
    return x, y, z


def _posture(value: Any, joints: tuple[str, ...], where: str) -> tuple[float, ...]:
    """Read a posture: a mapping joint -> rad (all controlled joints) or a list in joint order."""
    if isinstance(value, Mapping):
        missing = [j for j in joints if j not in value]
        extra = sorted(set(value) - set(joints))
        if missing or extra:
            raise ValueError(
                f'{where}: needs exactly the joints {list(joints)}; '
                f'missing {missing}, unknown {extra}'
            )
        return tuple(_number(value[j], f'{where}.{j}') for j in joints)
    if not isinstance(value, (list, tuple)) or len(value) != len(joints):
        raise ValueError(f'{where}: must give {len(joints)} joint positions, got {value!r}')
    return tuple(_number(v, f'{where}[{i}]') for i, v in enumerate(value))


def _limits(value: Any, joints: tuple[str, ...], where: str) -> dict[str, float]:
    out = {}
    for name, limit in _mapping(value, where, set(joints)).items():
        out[str(name)] = _number(limit, f'{where}.{name}')
        if not out[str(name)] > 0.0:
            raise ValueError(f'{where}.{name}: must be > 0, got {limit!r}')
    return out


# --------------------------------------------------------------------------- the URDF


def _descendants(root: ET.Element, link: str) -> set[str]:
    children: dict[str, list[str]] = {}
    for joint in root.findall('joint'):
        children.setdefault(_link_of(joint, 'parent'), []).append(_link_of(joint, 'child'))
    out, todo = set(), [link]
    while todo:
        name = todo.pop()
        out.add(name)
        todo.extend(children.get(name, []))
    return out


def _link_of(joint: ET.Element, tag: str) -> str:
    element = joint.find(tag)
    if element is None or not element.get('link'):
        raise ValueError(f'URDF joint {joint.get("name")!r} has no {tag} link')
    return str(element.get('link'))


def _fixed_joint(
    name: str,
    parent: str,
    child: str,
    xyz: tuple[float, float, float],
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0),
) -> ET.Element:
    joint = ET.Element('joint', name=name, type='fixed')
    ET.SubElement(
        joint,
        'origin',
        xyz=' '.join(f'{v:.9g}' for v in xyz),
        rpy=' '.join(f'{v:.9g}' for v in rpy),
    )
    ET.SubElement(joint, 'parent', link=parent)
    ET.SubElement(joint, 'child', link=child)
    return joint


def _frame_link(name: str) -> ET.Element:
    """
    Return a link that only names a frame.

    PyBullet gives a link without <inertial> 1 kg, so it gets a negligible explicit one (both
    simulators then agree on the arm's inertia).
    """
    link = ET.Element('link', name=name)
    _inertial(link, (0.0, 0.0, 0.0), 1e-6, 1e-12)
    return link


def _inertial(
    link: ET.Element, xyz: tuple[float, float, float], mass: float, inertia: float
) -> None:
    inertial = ET.SubElement(link, 'inertial')
    ET.SubElement(inertial, 'origin', xyz=' '.join(f'{v:.9g}' for v in xyz), rpy='0 0 0')
    ET.SubElement(inertial, 'mass', value=f'{mass:.9g}')
    i = f'{inertia:.9g}'
    ET.SubElement(inertial, 'inertia', ixx=i, iyy=i, izz=i, ixy='0', ixz='0', iyz='0')


def _tool_link(tool: ToolGeometry) -> ET.Element:
    """Return the tool body, with its origin at the sensor and its sphere centre at -r_off on z."""
    link = ET.Element('link', name=TOOL_BODY)
    # The mass is lumped at the tool's centre of mass (default: the sphere centre, a solid ball).
    _inertial(link, tool.centre_of_mass, tool.mass, 0.4 * tool.mass * tool.r_R**2)
    for tag in ('visual', 'collision'):
        shape = ET.SubElement(link, tag)
        ET.SubElement(shape, 'origin', xyz=f'0 0 {-tool.r_off:.9g}', rpy='0 0 0')
        geometry = ET.SubElement(shape, 'geometry')
        ET.SubElement(geometry, 'sphere', radius=f'{tool.r_R:.9g}')
        if tag == 'visual':
            material = ET.SubElement(shape, 'material', name='phri_tool_rubber')
            ET.SubElement(material, 'color', rgba='0.9 0.55 0.2 1')
    return link


def _resolve_mesh(filename: str, urdf_dir: Path) -> str:
    """Return a mesh path PyBullet can open (package:// and file:// resolved where possible)."""
    if filename.startswith('package://'):
        package, _, rest = filename.removeprefix('package://').partition('/')
        if package == 'example-robot-data':
            return str(example_robot_data_dir() / rest)
        share = package_share(package)
        return str(share / rest) if share is not None else filename
    if filename.startswith('file://'):
        return filename.removeprefix('file://')
    return filename if Path(filename).is_absolute() else str(urdf_dir / filename)


def _portable_mesh(filename: str, urdf_dir: Path) -> str:
    """
    Return a mesh URI a viewer on another machine can resolve: ``package://`` or ``file://``.

    A ``package://`` or ``file://`` URI stays as the URDF wrote it (Foxglove and RViz resolve the
    package through the ROS package path); a plain path becomes ``file://`` of its absolute path.
    """
    if filename.startswith(('package://', 'file://')):
        return filename
    path = Path(filename) if Path(filename).is_absolute() else urdf_dir / filename
    return path.resolve().as_uri()


def build_urdf(
    profile: RobotProfile,
    tool: ToolGeometry | None = None,
    *,
    urdf_text: str | None = None,
    arm_collisions: bool = False,
    portable_meshes: bool = False,
) -> str:
    """
    Return the URDF text of the profile's robot with only its joints movable and the tool on.

    ``tool`` defaults to the profile's; ``urdf_text`` replaces the profile's URDF file (the
    string on /robot_description). A text that already has the ``ft_sensor`` frame (one this
    function made) is taken as it is. ``arm_collisions=False`` drops every link's collision
    geometry except the tool's (the simulator needs only the tool to touch the surfaces; the
    dynamics do not change). ``portable_meshes=False`` writes mesh paths PyBullet opens (plain
    file paths of this machine); True writes ``package://`` or ``file://`` URIs, what
    ``/robot_description`` carries for viewers. ValueError if the URDF lacks a joint or link the
    profile names.
    """
    tool = profile.tool if tool is None else tool
    urdf_dir = Path('.')
    if urdf_text is None:
        path = profile.urdf_path()
        urdf_text, urdf_dir = path.read_text(), path.parent
    root = ET.fromstring(urdf_text)
    links = {link.get('name') for link in root.findall('link')}
    if SENSOR_FRAME in links:
        return urdf_text
    joints = {joint.get('name'): joint for joint in root.findall('joint')}
    missing = [j for j in profile.joints if j not in joints]
    if missing:
        raise ValueError(f'robot {profile.name!r}: URDF has no joint(s) {missing}')
    for link in (profile.base_frame, profile.sensor_parent, *profile.remove):
        if link not in links:
            raise ValueError(f'robot {profile.name!r}: URDF has no link {link!r}')

    removed: set[str] = set()
    for link in profile.remove:
        removed |= _descendants(root, link)
    if profile.sensor_parent in removed:
        raise ValueError(
            f'robot {profile.name!r}: the sensor link {profile.sensor_parent!r} is removed'
        )
    for element in list(root):
        if element.tag == 'link' and element.get('name') in removed:
            root.remove(element)
        elif element.tag == 'joint' and _link_of(element, 'child') in removed:
            root.remove(element)
        elif element.tag in ('gazebo', 'transmission'):
            root.remove(element)

    controlled = set(profile.joints)
    for joint in root.findall('joint'):
        name = joint.get('name')
        if name not in controlled:
            if joint.get('type') != 'fixed':
                joint.set('type', 'fixed')
                for tag in ('limit', 'mimic', 'dynamics', 'axis', 'safety_controller'):
                    for child in joint.findall(tag):
                        joint.remove(child)
            continue
        if joint.get('type') == 'continuous':
            joint.set('type', 'revolute')  # same nq and nv; the URDF's limits (or +/-2 pi) hold
        if joint.get('type') not in ('revolute', 'prismatic'):
            raise ValueError(
                f'robot {profile.name!r}: joint {name!r} is {joint.get("type")}, not revolute'
            )
        # Friction is simulated explicitly (eq. 68); URDF damping/friction would be a second,
        # hidden friction model, so it is taken out.
        for child in joint.findall('dynamics'):
            joint.remove(child)
        limit = joint.find('limit')
        if limit is None:
            limit = ET.SubElement(joint, 'limit')
        if joint.get('type') == 'revolute' and (
            limit.get('lower') is None or limit.get('upper') is None
        ):
            limit.set('lower', f'{-2 * np.pi:.9g}')
            limit.set('upper', f'{2 * np.pi:.9g}')
        if name in profile.effort_limits:
            limit.set('effort', f'{profile.effort_limits[name]:.9g}')
        if name in profile.velocity_limits:
            limit.set('velocity', f'{profile.velocity_limits[name]:.9g}')

    for link in root.findall('link'):
        if not arm_collisions:
            for collision in link.findall('collision'):
                link.remove(collision)
        mesh_uri = _portable_mesh if portable_meshes else _resolve_mesh
        for mesh in link.iter('mesh'):
            mesh.set('filename', mesh_uri(mesh.get('filename', ''), urdf_dir))

    root.append(_frame_link(SENSOR_FRAME))
    root.append(
        _fixed_joint(
            'ft_sensor_joint',
            profile.sensor_parent,
            SENSOR_FRAME,
            profile.sensor_xyz,
            profile.sensor_rpy,
        )
    )
    root.append(_tool_link(tool))
    root.append(_fixed_joint('phri_tool_body_joint', SENSOR_FRAME, TOOL_BODY, (0.0, 0.0, 0.0)))
    root.append(_frame_link(TOOL_FRAME))
    root.append(
        _fixed_joint('tool_tip_joint', SENSOR_FRAME, TOOL_FRAME, (0.0, 0.0, tool.tip_offset))
    )
    return ET.tostring(root, encoding='unicode')


def robot_description(profile: RobotProfile, tool: ToolGeometry | None = None) -> str:
    """Return the URDF text ``/robot_description`` carries: :func:`build_urdf` with mesh URIs."""
    return build_urdf(profile, tool, portable_meshes=True)


def write_urdf(
    profile: RobotProfile, tool: ToolGeometry | None = None, *, arm_collisions: bool = False
) -> Path:
    """Write :func:`build_urdf` to a cache file (named by content) and return its path."""
    text = build_urdf(profile, tool, arm_collisions=arm_collisions)
    digest = hashlib.sha1(text.encode()).hexdigest()[:12]
    return write_cached(f'{profile.name}_phri_{digest}.urdf', text)
