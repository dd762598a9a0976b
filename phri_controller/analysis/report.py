"""``phri report BAG``: a recorded run -> ``metrics.json``, PNG figures like the paper's and
``report.md`` with the paper's numbers beside this run's.

Pure Python (mcap + rosbags' CDR decoder, numpy, matplotlib's Agg canvas); no rclpy, so it
works on any machine with the bag alone. The metric definitions live in
:mod:`phri_controller.analysis.metrics`, the paper's numbers in :mod:`phri_controller.analysis.claims`,
the user documentation in ``docs/report.md``.

Time axis: every stamped topic is placed by its ``header.stamp`` (sim time), shifted so that
t = 0 is the timeline's t = 0 (see :func:`timeline_origin`). ``/effort_commands`` has no
header: it gets the sim time of the latest ``/clock`` (else ``/joint_states``) message
received before it (log time), i.e. the state the command answers.
"""

from __future__ import annotations

import argparse
import json
import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np
from mcap_ros2.decoder import DecoderFactory

from phri_controller.analysis import metrics as mx
from phri_controller.analysis import claims as paper_results
from phri_controller.description.robot import misalignment_angle_deg
from phri_controller.description import topics
from phri_controller.description.robot import JOINT_NAMES, ToolGeometry
from phri_controller.recording.bag import BagError, ChannelInfo, RawMessage, read_mcap

# topics the report uses, and what is lost without each
USED_TOPICS: dict[str, str] = {
    topics.WRIST_FT: "raw force in the force figure",
    topics.CONTACT_WRENCH: "ground-truth force error, peak contact force, ground-truth lever",
    topics.SURFACE_NORMAL: "misalignment angle and time to align",
    topics.JOINT_STATES: "log-to-sim time map of /effort_commands (fallback)",
    topics.EFFORT_COMMANDS: "joint efforts vs limits",
    topics.CLOCK: "log-to-sim time map of /effort_commands",
    topics.WRENCH_FILTERED: "force error, torques, friction forces, equivalent lever",
    topics.WRENCH_REFERENCE: "desired force and torque (the timeline's force is used instead)",
    topics.TOOL_POSE: "pose-based path displacement (figure only)",
    topics.TOOL_TWIST: "velocity and position tracking",
    topics.TWIST_REFERENCE: "desired velocity (the timeline's velocity is used instead)",
    topics.MISALIGNMENT: "quaternion figure and ||q|| / ||e|| metrics",
    topics.SLIDING_SURFACE: "sliding surface figure and metrics",
    topics.PASSIVITY: "passivity energy figure, final W and W-excess",
}

RUN_METADATA = "phri_run"  # MCAP metadata record written by the runner
DESCRIPTION = ("From a recorded run (bag) alone: metrics.json, PNG figures like the paper's and "
               "report.md with the paper's numbers beside this run's.")


@dataclass(frozen=True)
class Thresholds:
    """Evaluation settings (all stated in metrics.json)."""

    contact_force: float = 1.0  # N: |F_z| below this is "no contact" for the lever
    align_deg: float = 2.0  # deg: aligned when the misalignment angle stays below this
    steady_window: float = 1.0  # s: "steady state" = mean over the last second of a window
    force_excursion: float = 2.0  # N: excursions of |force error| beyond this are timed
    torque_excursion: float = 0.05  # N*m: same for the tilting-torque error

    def as_dict(self) -> dict[str, float]:
        return {"contact_force_N": self.contact_force, "align_deg": self.align_deg,
                "steady_window_s": self.steady_window, "force_excursion_N": self.force_excursion,
                "torque_excursion_Nm": self.torque_excursion}


# ============================================================================ reading the bag


@dataclass
class Bag:
    """The decoded bag: per topic a dict of numpy arrays (``stamp`` = header stamp in sim
    seconds, or ``log_ns`` for header-less messages), MCAP metadata records, and notes."""

    path: Path
    files: list[Path]
    series: dict[str, dict[str, np.ndarray]]
    counts: dict[str, int]
    schemas: dict[str, str]
    metadata: dict[str, dict[str, str]]
    problems: list[str]


def mcap_files(path: Path) -> list[Path]:
    """The ``.mcap`` files of a bag: the file itself, or every ``*.mcap`` in a rosbag2 directory
    (split bags in name order)."""
    path = Path(path)
    if path.is_file():
        if path.suffix != ".mcap":
            raise ValueError(f"bag {path}: not an .mcap file")
        return [path]
    if path.is_dir():
        files = sorted(path.glob("*.mcap"))
        if not files:
            raise ValueError(f"bag {path}: directory holds no .mcap file")
        return files
    raise FileNotFoundError(f"bag {path}: no such file or directory")


def read_messages(files: list[Path]) -> tuple[dict[str, list[RawMessage]], dict[str, dict[str, str]], list[str]]:
    """The messages per topic (file order), the metadata records and the problems of the files,
    through the recorder's tolerant reader (:func:`phri_controller.recording.bag.read_mcap`:
    files without a summary, e.g. after the recorder was killed, and cut or damaged files up to
    the damage)."""
    by_topic: dict[str, list[RawMessage]] = {}
    metadata: dict[str, dict[str, str]] = {}
    problems: list[str] = []
    for file in files:
        try:
            contents = read_mcap(file)
        except (BagError, OSError) as exc:
            problems.append(f"{file.name}: unreadable ({exc})")
            continue
        for message in contents.messages:
            by_topic.setdefault(message.topic, []).append(message)
        metadata.update(contents.metadata)
        problems += [f"{file.name}: {p}; the report uses the messages before that point" for p in contents.problems]
    return by_topic, metadata, problems


def cdr_decoder(channel: ChannelInfo) -> Callable[[bytes], Any]:
    """mcap_ros2's CDR decoder for a channel, built from the bag's own schema text (fields as
    attributes, like the ROS message)."""
    decoder = DecoderFactory().decoder_for(channel.message_encoding, channel.schema)
    if decoder is None:
        raise ValueError(f"{channel.topic}: no CDR decoder for {channel.message_encoding!r} / {channel.msg_type!r}")
    return decoder


# fixed-layout stamped types: number of float64 after the header
_FIXED_STAMPED = {
    "geometry_msgs/msg/WrenchStamped": 6,
    "geometry_msgs/msg/TwistStamped": 6,
    "geometry_msgs/msg/PoseStamped": 7,
    "geometry_msgs/msg/Vector3Stamped": 3,
    "geometry_msgs/msg/QuaternionStamped": 4,
}


def decode_fixed_stamped(data: list[bytes], n_floats: int) -> tuple[np.ndarray, np.ndarray] | None:
    """Vectorised CDR decode of ``Header header`` + ``n_floats`` float64 (little endian) when
    every message of the topic has the same layout (same frame_id length); else ``None``
    (the caller falls back to mcap_ros2's decoder). Measured on a 40 s run it takes the report's
    decoding of these types from 2.5 s to 0.1 s (docs/recording.md)."""
    if not data:
        return None
    length = len(data[0])
    if length < 16 or any(len(d) != length for d in data):
        return None
    buf = np.frombuffer(b"".join(data), dtype=np.uint8).reshape(len(data), length)
    if not (np.all(buf[:, 1] == 1) and np.all(buf[:, 0] == 0)):  # CDR_LE encapsulation
        return None
    strlen = buf[:, 12:16].copy().view("<u4")[:, 0]
    if np.any(strlen != strlen[0]):
        return None
    start = 4 + int(math.ceil((16 + int(strlen[0]) - 4) / 8.0)) * 8
    if start + 8 * n_floats != length:
        return None
    sec = buf[:, 4:8].copy().view("<i4")[:, 0].astype(float)
    nsec = buf[:, 8:12].copy().view("<u4")[:, 0].astype(float)
    values = buf[:, start:].copy().view("<f8").reshape(len(data), n_floats)
    return sec + 1e-9 * nsec, values


def _stamp(msg: Any) -> float:
    return float(msg.header.stamp.sec) + 1e-9 * float(msg.header.stamp.nanosec)


def _vec(v: Any) -> list[float]:
    return [float(v.x), float(v.y), float(v.z)]


def _fixed_values(msg: Any, schema: str) -> list[float]:
    if schema.endswith("WrenchStamped"):
        return _vec(msg.wrench.force) + _vec(msg.wrench.torque)
    if schema.endswith("TwistStamped"):
        return _vec(msg.twist.linear) + _vec(msg.twist.angular)
    if schema.endswith("PoseStamped"):
        o = msg.pose.orientation
        return _vec(msg.pose.position) + [float(o.x), float(o.y), float(o.z), float(o.w)]
    if schema.endswith("Vector3Stamped"):
        return _vec(msg.vector)
    q = msg.quaternion
    return [float(q.x), float(q.y), float(q.z), float(q.w)]


def _series_of_fixed(schema: str, stamp: np.ndarray, values: np.ndarray) -> dict[str, np.ndarray]:
    if schema.endswith("WrenchStamped"):
        return {"stamp": stamp, "force": values[:, 0:3], "torque": values[:, 3:6]}
    if schema.endswith("TwistStamped"):
        return {"stamp": stamp, "linear": values[:, 0:3], "angular": values[:, 3:6]}
    if schema.endswith("PoseStamped"):
        return {"stamp": stamp, "position": values[:, 0:3], "orientation": values[:, 3:7]}
    if schema.endswith("Vector3Stamped"):
        return {"stamp": stamp, "vector": values}
    return {"stamp": stamp, "quaternion": values}


def _joint_order(names: list[str]) -> list[int] | None:
    """Indices that put a JointState's entries in JOINT_NAMES order (None if names differ)."""
    if set(JOINT_NAMES) <= set(names):
        return [names.index(n) for n in JOINT_NAMES]
    return None


def decode_topic(messages: list[RawMessage]) -> dict[str, np.ndarray]:
    """Numpy arrays of one topic's messages (raises on undecodable data)."""
    channel = messages[0].channel
    schema = channel.msg_type
    log_ns = np.array([m.log_time_ns for m in messages], dtype=np.int64)
    if schema in _FIXED_STAMPED:
        fast = decode_fixed_stamped([m.data for m in messages], _FIXED_STAMPED[schema])
        if fast is None:
            decode = cdr_decoder(channel)
            msgs = [decode(m.data) for m in messages]
            fast = (np.array([_stamp(m) for m in msgs]), np.array([_fixed_values(m, schema) for m in msgs], dtype=float))
        out = _series_of_fixed(schema, *fast)
        out["log_ns"] = log_ns
        return out
    decode = cdr_decoder(channel)
    msgs = [decode(m.data) for m in messages]
    if schema == "sensor_msgs/msg/JointState":
        stamp, pos, vel, eff, used = [], [], [], [], []
        names: list[str] | None = None
        for k, m in enumerate(msgs):
            order = _joint_order(list(m.name))
            if order is None:
                if names is None:
                    names = list(m.name)
                if list(m.name) != names:
                    continue  # a message about other joints
                order = list(range(len(names)))
            stamp.append(_stamp(m))
            used.append(k)
            for target, src in ((pos, m.position), (vel, m.velocity), (eff, m.effort)):
                arr = np.asarray(src, dtype=float)
                target.append(arr[order] if arr.size >= len(order) else np.full(len(order), np.nan))
        return {"stamp": np.asarray(stamp), "position": np.asarray(pos), "velocity": np.asarray(vel),
                "effort": np.asarray(eff), "log_ns": log_ns[used]}
    if schema == "rosgraph_msgs/msg/Clock":
        return {"clock": np.array([float(m.clock.sec) + 1e-9 * float(m.clock.nanosec) for m in msgs]),
                "log_ns": log_ns}
    if schema == "std_msgs/msg/Float64MultiArray":
        widths = {len(m.data) for m in msgs}
        width = max(widths) if widths else 0
        data = np.full((len(msgs), width), np.nan)
        for i, m in enumerate(msgs):
            data[i, : len(m.data)] = m.data
        return {"data": data, "log_ns": log_ns}
    return {"log_ns": log_ns}


def read_bag(path: Path | str) -> Bag:
    """Decode every topic the report can use; a topic that fails to decode is recorded as a
    problem and left out, never raised."""
    path = Path(path)
    files = mcap_files(path)
    by_topic, metadata, problems = read_messages(files)
    if RUN_METADATA not in metadata and by_topic.get(topics.RUN):
        record = run_record_from_topic(by_topic[topics.RUN][-1])
        if record is None:
            problems.append(f"{topics.RUN}: message is not the JSON the runner publishes")
        else:
            metadata[RUN_METADATA] = record
    series: dict[str, dict[str, np.ndarray]] = {}
    for topic, messages in by_topic.items():
        if topic not in USED_TOPICS:
            continue
        try:
            decoded = decode_topic(messages)
        except Exception as exc:  # noqa: BLE001 - a bad topic must not take the report down
            problems.append(f"{topic}: could not decode {messages[0].channel.msg_type} ({type(exc).__name__}: {exc})")
            continue
        if "stamp" in decoded:
            order = np.argsort(decoded["stamp"], kind="stable")
            decoded = {k: v[order] if len(v) == len(order) else v for k, v in decoded.items()}
        series[topic] = decoded
    return Bag(path, files, series, {t: len(m) for t, m in by_topic.items()},
               {t: m[0].channel.msg_type for t, m in by_topic.items()}, metadata, problems)


# ============================================================================ run description


def run_record_from_topic(message: RawMessage) -> dict[str, str] | None:
    """The ``phri_run`` record from a ``/phri/run`` message (ROS runs publish the timeline and
    its sim-time origin there, see phri_controller.apps.demo): keys scenario, timeline, t0, and
    force_ramp_rate and tool where the run announced them."""
    try:
        run = json.loads(cdr_decoder(message.channel)(message.data).data)
        record = {"scenario": str(run["scenario"]), "timeline": json.dumps(run["timeline"]),
                  "t0": str(float(run["time_offset"]))}
        if "force_ramp_rate" in run:
            record["force_ramp_rate"] = str(float(run["force_ramp_rate"]))
        if "tool" in run:
            record["tool"] = json.dumps(run["tool"])
        return record
    except Exception:  # noqa: BLE001 - a malformed message is reported, not raised
        return None


def run_description(bag: Bag) -> tuple[str | None, dict[str, Any] | None, list[str]]:
    """Scenario name and runner section from the ``phri_run`` metadata record (None if absent)."""
    notes: list[str] = []
    record = bag.metadata.get(RUN_METADATA)
    if record is None:
        return None, None, [f"no '{RUN_METADATA}' metadata record: phases inferred from "
                            f"{topics.TWIST_REFERENCE}"]
    scenario: Any = record.get("scenario")
    if isinstance(scenario, str) and scenario.strip().startswith("{"):
        try:
            scenario = json.loads(scenario).get("name")
        except (ValueError, AttributeError):
            notes.append("metadata 'scenario' is not valid JSON")
            scenario = None
    runner = None
    if "timeline" in record:
        try:
            runner = json.loads(record["timeline"])
            if isinstance(runner, list):
                runner = {"timeline": runner}
            if not isinstance(runner, dict):
                raise ValueError("not a mapping")
        except ValueError as exc:
            notes.append(f"metadata 'timeline' unusable ({exc}): phases inferred instead")
            runner = None
    if runner is not None and "t0" in record:
        runner = dict(runner, t0=record["t0"])
    return (str(scenario) if scenario else None), runner, notes


def timeline_origin(bag: Bag, runner: dict[str, Any] | None) -> float:
    """Sim time (s) of the timeline's t = 0: the ``t0`` metadata key if the runner wrote one;
    else 0 (sim time starts at 0 with the sim) when the bag's earliest header stamp is a sim
    time (< 1e6 s); else (wall-clock stamps) the earliest stamp."""
    if runner is not None and runner.get("t0") is not None:
        return float(runner["t0"])
    stamps = [s["stamp"][0] for s in bag.series.values() if "stamp" in s and len(s["stamp"])]
    earliest = min(stamps) if stamps else 0.0
    return 0.0 if earliest < 1e6 else float(earliest)


# ============================================================================ derived signals


@dataclass
class Signals:
    """Derived, time-aligned signals (each ``(t, values)``, t in s since the timeline's 0)."""

    data: dict[str, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)

    def get(self, name: str) -> tuple[np.ndarray, np.ndarray] | None:
        return self.data.get(name)

    def put(self, name: str, t: np.ndarray, v: np.ndarray) -> None:
        self.data[name] = (np.asarray(t, dtype=float), np.asarray(v, dtype=float))


def effort_limits() -> np.ndarray:
    """URDF effort limits of the 7 arm joints (N*m), from the package's Baxter URDF."""
    from phri_controller.description.robot import build_urdf

    root = ET.fromstring(build_urdf())
    limits = {}
    for joint in root.iter("joint"):
        limit = joint.find("limit")
        if joint.get("name") in JOINT_NAMES and limit is not None and limit.get("effort"):
            limits[joint.get("name")] = float(limit.get("effort"))
    return np.array([limits.get(n, np.nan) for n in JOINT_NAMES])


def _times(series: dict[str, np.ndarray], t0: float) -> np.ndarray:
    return series["stamp"] - t0


def _phase_reference(phases: list[mx.Phase], t: np.ndarray, what: str) -> np.ndarray:
    """The timeline's commanded force (N) or velocity (m/s, (N, 2)) held over each phase."""
    starts = np.array([p.start for p in phases])
    values = np.array([(np.nan if p.force is None else p.force) if what == "force" else p.velocity
                       for p in phases], dtype=float)
    return mx.hold_at(starts, values, t)


def _rowwise_nanmax(x: np.ndarray) -> np.ndarray:
    """Max of each row's finite entries (NaN for a row without any)."""
    x = np.where(np.isfinite(x), x, -np.inf)
    out = np.max(x, axis=1) if x.shape[1] else np.full(x.shape[0], -np.inf)
    return np.where(np.isfinite(out), out, np.nan)


@dataclass(frozen=True)
class Judge:
    """What a run is judged against from the user's side, never from the controller's view of
    itself: the ramp the paper puts on the commanded force (rate, 1/s), when contact control
    was engaged (timeline s), and the tool geometry."""

    force_ramp_rate: float
    engage_at: float
    tool: ToolGeometry
    notes: tuple[str, ...] = ()


def _positive_number(value: Any) -> float | None:
    try:
        out = float(value)
    except (TypeError, ValueError):
        return None
    return out if math.isfinite(out) and out > 0.0 else None


def _tool_from_record(value: Any) -> ToolGeometry | None:
    """A ``tool`` entry of the run record: a mapping (or its JSON) of ToolGeometry's fields."""
    try:
        fields = json.loads(value) if isinstance(value, str) else value
        return ToolGeometry(**{k: float(v) for k, v in fields.items()})
    except (TypeError, ValueError, AttributeError):
        return None


def _installed_scenario(name: str | None) -> dict[str, Any] | None:
    from phri_controller.description.scenario import load_scenario

    try:
        return load_scenario(name) if name else None
    except (ValueError, OSError):
        return None


def judge_settings(bag: Bag) -> Judge:
    """The judge of a bag: ``force_ramp_rate`` and ``tool`` from its run record (``/phri/run``,
    :func:`~phri_controller.description.timeline.run_announcement`), ``engage_at`` from its
    timeline. A bag from before these keys existed takes them from the installed scenario file
    of the same name, else the controller's defaults (the paper's Sec. VI ramp, 0.2/s, and
    the default tool); each fallback is noted."""
    from phri_controller.control.params import ControllerParams
    from phri_controller.description.scenario import tool_geometry

    scenario, runner, _ = run_description(bag)
    record = bag.metadata.get(RUN_METADATA) or {}
    try:
        engage_at = float((runner or {}).get("engage_at", 0.0))
    except (TypeError, ValueError):
        engage_at = 0.0
    rate = _positive_number(record.get("force_ramp_rate"))
    tool = _tool_from_record(record.get("tool"))
    notes: list[str] = []
    if rate is None or tool is None:
        missing = " and ".join(k for k, v in (("force_ramp_rate", rate), ("tool", tool)) if v is None)
        sc = _installed_scenario(scenario)
        if sc is not None:
            try:
                rate = rate if rate is not None else ControllerParams.from_dict(sc["phri_controller"]).force_ramp_rate
                tool = tool if tool is not None else tool_geometry(sc)
                notes.append(f"the run record lacks {missing}: taken from the installed scenario file {scenario!r}")
            except ValueError as exc:
                notes.append(f"the run record lacks {missing}, and scenario {scenario!r} is unusable ({exc})")
        if rate is None:
            rate = ControllerParams().force_ramp_rate
            notes.append(f"no force ramp rate known: the controller's default {rate:g}/s is assumed")
        if tool is None:
            tool = ToolGeometry()
            notes.append(f"no tool geometry known: the default one (r_off {tool.r_off:g} m, r_R {tool.r_R:g} m) is assumed")
    return Judge(rate, engage_at, tool, tuple(notes))


def user_force_reference(phases: list[mx.Phase], judge: Judge, t: np.ndarray) -> np.ndarray:
    """The pressing force the user commanded (the timeline's), after the paper's ramp from 0 at
    engage (:func:`~phri_controller.analysis.metrics.ramped_force_reference`); NaN without a
    commanded force (phases inferred from the velocity carry none)."""
    commanded = [p for p in phases if p.force is not None]
    if not commanded:
        return np.full(np.shape(t), np.nan)
    return mx.ramped_force_reference(t, [p.start for p in commanded], [p.force for p in commanded],
                                     judge.engage_at, judge.force_ramp_rate)


def derive_signals(bag: Bag, t0: float, phases: list[mx.Phase], th: Thresholds) -> Signals:
    """Everything the metrics and figures use, from whatever topics the bag holds.

    Errors are judged against what the user commanded (:func:`user_force_reference`) and, where
    the bag has it, on the ground-truth contact wrench; ``*_controller`` signals are the
    controller's view of itself (its own f_d), kept beside them as secondary numbers."""
    s = Signals()
    series = bag.series
    judge = judge_settings(bag)
    s.notes.extend(judge.notes)
    ref = series.get(topics.WRENCH_REFERENCE)
    if ref is not None:
        t_ref = _times(ref, t0)
        s.put("force_desired_controller", t_ref, mx.pressing_force(ref["force"][:, 2]))
        s.put("torque_desired", t_ref, ref["torque"])

    def controller_force_at(t: np.ndarray) -> np.ndarray:
        return mx.hold_at(_times(ref, t0), mx.pressing_force(ref["force"][:, 2]), t)

    commanded = any(p.force is not None for p in phases)

    def desired_force_at(t: np.ndarray) -> np.ndarray:
        return user_force_reference(phases, judge, t) if commanded or ref is None else controller_force_at(t)

    if not commanded and ref is not None:
        s.notes.append(f"desired force: no commanded force in the timeline, the controller's own f_d "
                       f"({topics.WRENCH_REFERENCE}) is used")
    for name, topic in (("filtered", topics.WRENCH_FILTERED), ("raw", topics.WRIST_FT),
                        ("truth", topics.CONTACT_WRENCH)):
        w = series.get(topic)
        if w is None:
            continue
        t = _times(w, t0)
        f_press = mx.pressing_force(w["force"][:, 2])
        s.put(f"force_press_{name}", t, f_press)
        s.put(f"force_error_{name}", t, mx.force_error(f_press, desired_force_at(t)))
        if s.get("force_desired") is None:
            s.put("force_desired", t, desired_force_at(t))
        if name == "filtered" and ref is not None:
            s.put("force_error_controller", t, mx.force_error(f_press, controller_force_at(t)))
        if name == "truth":
            s.put("quaternion_error_truth", t, mx.quaternion_error_norm(
                w["force"], w["torque"], judge.tool.tip_offset, judge.tool.lever_bound, th.contact_force))
        s.put(f"force_{name}", t, w["force"])
        s.put(f"torque_{name}", t, w["torque"])
        if name != "raw":
            s.put(f"lever_{name}_m", t, mx.equivalent_lever(w["torque"], w["force"], th.contact_force))
        if name in ("filtered", "truth"):  # the controller's view, and the torque on the person
            suffix = "" if name == "filtered" else "_truth"
            s.put(f"torque_xy{suffix}", t, mx.row_norm(w["torque"][:, :2]))
            if name == "truth":  # tau_d = r_d x f of the true force, not the controller's tau_d
                s.put("torque_error_xy_truth", t, mx.tilting_torque_error(w["force"], w["torque"], judge.tool.tip_offset))
            elif ref is not None:
                tau_d = mx.hold_at(_times(ref, t0), ref["torque"], t)
                s.put("torque_error_xy", t, mx.row_norm((w["torque"] - tau_d)[:, :2]))
    for name in ("truth", "filtered", "raw"):
        f = s.get(f"force_{name}")
        if f is not None:
            s.put("contact_force", f[0], mx.row_norm(f[1]))
            if name != "truth":
                s.notes.append(f"peak contact force from the {name} wrench (no ground truth)")
            break

    twist = series.get(topics.TOOL_TWIST)
    vref = series.get(topics.TWIST_REFERENCE)
    if vref is not None:
        s.put("velocity_desired", _times(vref, t0), vref["linear"][:, :2])
    if twist is not None:
        t = _times(twist, t0)
        keep = t >= 0.0
        t = t[keep]
        v = twist["linear"][keep, :2]
        if vref is not None:
            v_d = mx.hold_at(_times(vref, t0), vref["linear"][:, :2], t)
        elif phases:
            v_d = _phase_reference(phases, t, "velocity")
            s.notes.append(f"desired velocity: {topics.TWIST_REFERENCE} missing, the timeline's "
                           "velocity command is used")
        else:
            v_d = np.full(v.shape, np.nan)
        s.put("velocity", t, v)
        s.put("velocity_desired_held", t, v_d)
        s.put("velocity_error", t, v_d - v)
        p, p_d = mx.cumulative_integral(t, v), mx.cumulative_integral(t, v_d)
        s.put("position", t, p)
        s.put("position_desired", t, p_d)
        s.put("position_error", t, p_d - p)
        if phases:  # the paper's definition: against the user's command, not the shaped reference
            p_cmd = mx.cumulative_integral(t, _phase_reference(phases, t, "velocity"))
            s.put("position_desired_commanded", t, p_cmd)
            s.put("position_error_commanded", t, p_cmd - p)
    pose = series.get(topics.TOOL_POSE)
    if pose is not None:
        t = _times(pose, t0)
        keep = t >= 0.0
        s.put("position_from_pose", t[keep],
              mx.path_displacement_in_tool_frame(pose["position"][keep], pose["orientation"][keep]))

    mis = series.get(topics.MISALIGNMENT)
    if mis is not None:
        t = _times(mis, t0)
        s.put("quaternion", t, mis["quaternion"])
        s.put("quaternion_norm", t, mx.quaternion_vector_norm(mis["quaternion"]))
    normal = series.get(topics.SURFACE_NORMAL)
    if normal is not None:
        s.put("misalignment_deg", _times(normal, t0), misalignment_angle_deg(normal["vector"]))
    sliding = series.get(topics.SLIDING_SURFACE)
    if sliding is not None and sliding["velocity"].size:
        t = _times(sliding, t0)
        s.put("sliding_surface_joints", t, sliding["velocity"])
        s.put("sliding_surface", t, _rowwise_nanmax(np.abs(sliding["velocity"])))
    passivity = series.get(topics.PASSIVITY)
    if passivity is not None:
        s.put("passivity", _times(passivity, t0), passivity["vector"])

    efforts = series.get(topics.EFFORT_COMMANDS)
    if efforts is not None and efforts["data"].size:
        clock = series.get(topics.CLOCK)
        states = series.get(topics.JOINT_STATES)
        if clock is not None and clock["clock"].size:
            t = mx.log_to_sim_time(efforts["log_ns"], clock["log_ns"], clock["clock"]) - t0
        elif states is not None and states["stamp"].size:
            t = mx.log_to_sim_time(efforts["log_ns"], states["log_ns"], states["stamp"]) - t0
        else:
            t = None
            s.notes.append(f"{topics.EFFORT_COMMANDS}: no {topics.CLOCK} or {topics.JOINT_STATES} "
                           "to place the commands in sim time; efforts left out")
        if t is not None:
            good = np.isfinite(t)
            order = np.argsort(t[good], kind="stable")
            eff = efforts["data"][good][order]
            s.put("efforts", t[good][order], eff)
            if eff.shape[1] == len(JOINT_NAMES):
                s.put("effort_ratio", t[good][order], _rowwise_nanmax(mx.effort_ratio(eff, effort_limits())))
    return s


# ============================================================================ metrics


Intervals = list[tuple[float, float]]


def _windowed(sig: tuple[np.ndarray, np.ndarray] | None, intervals: Intervals
              ) -> tuple[np.ndarray, np.ndarray] | None:
    if sig is None:
        return None
    t, v = sig
    mask = np.zeros(t.shape, dtype=bool)
    for start, end in intervals:
        mask |= mx.window_mask(t, start, end)
    return (t[mask], v[mask]) if mask.any() else None


def _steady(t: np.ndarray, x: np.ndarray, th: Thresholds) -> float | None:
    return mx.steady_state_mean(t, x, float(t[-1]), th.steady_window) if t.size else None


def window_metrics(s: Signals, intervals: Intervals, th: Thresholds) -> dict[str, Any]:
    """All statistics over a window, the union of ``intervals`` ``[start, end)`` (a phase, the
    whole run, after alignment, while moving). A statistic whose signal is missing is ``None``;
    "steady" values are means over the window's last ``steady_window`` seconds of data."""
    out: dict[str, Any] = {}
    for name in ("force_error_filtered", "force_error_raw", "force_error_truth", "force_error_controller"):
        w = _windowed(s.get(name), intervals)
        if w is None:
            out[name] = None
            continue
        t, e = w
        stats = mx.error_stats(e)
        stats["steady_abs"] = _steady(t, np.abs(e), th)
        stats["longest_above_s"] = mx.longest_excursion(t, np.abs(e), th.force_excursion)
        out[name] = stats
    for name in ("velocity_error", "position_error", "position_error_commanded"):
        w = _windowed(s.get(name), intervals)
        out[name] = None if w is None else mx.error_stats(w[1])
    w = _windowed(s.get("misalignment_deg"), intervals)
    out["misalignment_deg"] = None if w is None else {
        "mean": mx.mean(w[1]), "max": mx.max_abs(w[1]), "steady": _steady(*w, th)}
    for name in ("quaternion_norm", "quaternion_error_truth"):
        w = _windowed(s.get(name), intervals)
        out[name] = None if w is None else {"mean": mx.mean(w[1]), "max": mx.max_abs(w[1]), "steady": _steady(*w, th)}
    for name in ("lever_filtered_m", "lever_truth_m"):
        w = _windowed(s.get(name), intervals)
        out[name] = None if w is None else {
            "median": mx.median(w[1]), "max": mx.max_abs(w[1]), "steady": _steady(*w, th),
            "n_contact": int(np.isfinite(w[1]).sum())}
    for suffix in ("", "_truth"):
        w = _windowed(s.get(f"torque_xy{suffix}"), intervals)
        out[f"torque_xy{suffix}"] = None if w is None else {"max": mx.max_abs(w[1]), "steady": _steady(*w, th)}
        w = _windowed(s.get(f"torque_error_xy{suffix}"), intervals)
        out[f"torque_error_xy{suffix}"] = None if w is None else dict(
            mx.error_stats(w[1]), p95=mx.percentile(w[1], 95.0),
            longest_above_s=mx.longest_excursion(w[0], w[1], th.torque_excursion))
    w = _windowed(s.get("sliding_surface"), intervals)
    out["sliding_surface"] = None if w is None else {
        "max_abs": mx.max_abs(w[1]),
        "steady_max_abs": mx.max_abs(w[1][mx.steady_window_mask(w[0], float(w[0][-1]), th.steady_window)])}
    w = _windowed(s.get("contact_force"), intervals)
    out["contact_force_peak_N"] = None if w is None else mx.max_abs(w[1])
    w = _windowed(s.get("effort_ratio"), intervals)
    out["effort_ratio_max"] = None if w is None else mx.max_abs(w[1])
    return out


def event_metrics(s: Signals, phases: list[mx.Phase], th: Thresholds) -> dict[str, Any]:
    """Whole-run numbers: time to align, peak contact force, final passivity energies."""
    out: dict[str, Any] = {"time_to_align_s": None, "time_to_align_run_s": None}
    angle = s.get("misalignment_deg")
    if angle is not None:
        t, a = angle
        a, t = a[t >= 0.0], t[t >= 0.0]
        if phases:
            first = mx.window_mask(t, phases[0].start, phases[0].end)
            out["time_to_align_s"] = mx.time_to_settle(t[first], a[first], th.align_deg)
        out["time_to_align_run_s"] = mx.time_to_settle(t, a, th.align_deg)
    force = s.get("contact_force")
    out["peak_contact_force_N"] = None if force is None else mx.max_abs(force[1])
    passivity = s.get("passivity")
    if passivity is not None and passivity[1].size:
        last = passivity[1][-1]
        out.update(final_W=float(last[0]), final_W_excess=float(last[1]), final_tank=float(last[2]),
                   max_W_excess=mx.max_abs(np.maximum(passivity[1][:, 1], 0.0)),
                   min_tank=mx.min_finite(passivity[1][:, 2]))
    else:
        out.update(final_W=None, final_W_excess=None, final_tank=None, max_W_excess=None, min_tank=None)
    ratio = s.get("effort_ratio")
    out["effort_ratio_max"] = None if ratio is None else mx.max_abs(ratio[1])
    return out


def compute_metrics(bag: Bag, th: Thresholds = Thresholds()) -> tuple[dict[str, Any], Signals, list[mx.Phase]]:
    """metrics.json's content, with the derived signals and phases (for the figures)."""
    scenario, runner, notes = run_description(bag)
    t0 = timeline_origin(bag, runner)
    ends = [float(np.max(s["stamp"])) - t0 for s in bag.series.values() if "stamp" in s and len(s["stamp"])]
    data_end = max(ends) if ends else 0.0
    phases: list[mx.Phase] = []
    source = "none"
    if runner is not None:
        try:
            phases = mx.phases_from_timeline(runner, data_end)
            source = "metadata"
        except ValueError as exc:
            notes.append(f"timeline unusable ({exc}): phases inferred instead")
    if not phases:
        vref = bag.series.get(topics.TWIST_REFERENCE)
        if vref is not None and len(vref["stamp"]):
            phases = mx.phases_from_velocity(_times(vref, t0), vref["linear"][:, :2])
            source = topics.TWIST_REFERENCE
    if not phases:
        phases = [mx.Phase("run", 0.0, data_end, (0.0, 0.0))]
        notes.append("no timeline and no desired velocity: one phase over the whole run")
    signals = derive_signals(bag, t0, phases, th)
    empty = [p.name for p in phases if p.start >= data_end]
    if empty:
        notes.append(f"the data ends at t = {data_end:.3f} s, before phase(s) {', '.join(empty)} "
                     "started: their numbers are not measured")
    last_end = max(phases[-1].end, data_end) + 1e-9  # the last phase runs to the end of the data
    bounds = [(p.start, p.end if i + 1 < len(phases) else last_end) for i, p in enumerate(phases)]
    moving = [b for p, b in zip(phases, bounds) if p.moving]
    metrics: dict[str, Any] = {
        "bag": str(bag.path),
        "scenario": scenario,
        "paper_scenario": paper_results.paper_scenario(scenario),
        "t0_sim_s": t0,
        "data_end_s": data_end,
        "phases_source": source,
        "thresholds": th.as_dict(),
        "topics": {t: bag.counts.get(t, 0) for t in USED_TOPICS},
        "missing_topics": [t for t in USED_TOPICS if t not in bag.series],
        "notes": notes + signals.notes + bag.problems,
        "phases": [dict(p.as_dict(), **window_metrics(signals, [b], th)) for p, b in zip(phases, bounds)],
        "overall": dict(window_metrics(signals, [(0.0, last_end)], th), intervals=[[0.0, data_end]]),
        "after_alignment": (dict(window_metrics(signals, [(bounds[1][0], last_end)], th),
                                 intervals=[[bounds[1][0], data_end]]) if len(phases) > 1 else None),
        "moving": (dict(window_metrics(signals, moving, th), intervals=[list(b) for b in moving])
                   if moving else None),
        "events": event_metrics(signals, phases, th),
    }
    return metrics, signals, phases


# ============================================================================ figures


def _figure(nrows: int, title: str, height: float = 2.3) -> tuple[Any, list[Any]]:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(9.0, 0.6 + height * nrows), dpi=110, layout="constrained")
    axes = [fig.add_subplot(nrows, 1, i + 1) for i in range(nrows)]
    for ax in axes[1:]:
        ax.sharex(axes[0])
    fig.suptitle(title, fontsize=11)
    for ax in axes:
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("time since timeline start [s] (sim time)")
    return fig, axes


def _mark_phases(axes: list[Any], phases: list[mx.Phase]) -> None:
    for i, ax in enumerate(axes):
        for p in phases[1:]:
            ax.axvline(p.start, color="0.45", linestyle="--", linewidth=0.8)
        if i == 0:
            for p in phases:
                ax.annotate(p.name, xy=(p.start, 1.0), xycoords=("data", "axes fraction"),
                            xytext=(2, -10), textcoords="offset points", fontsize=7, color="0.3")


def _save(fig: Any, path: Path) -> Path:
    for ax in fig.axes:
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7, loc="best", ncol=2)
    fig.savefig(path)
    return path


def _plot(ax: Any, sig: tuple[np.ndarray, np.ndarray] | None, label: str, column: int | None = None,
          scale: float = 1.0, **style: Any) -> bool:
    if sig is None or sig[0].size == 0:
        return False
    t, v = sig
    y = v if column is None else v[:, column]
    ax.plot(t, y * scale, label=label, linewidth=style.pop("linewidth", 1.0), **style)
    return True


def figure_force(s: Signals, phases: list[mx.Phase], path: Path) -> Path | None:
    """Figs. 4/10/15/21/27: pressing force vs desired, force error, friction forces."""
    if not any(s.get(f"force_press_{n}") for n in ("filtered", "raw", "truth")):
        return None
    fig, (a0, a1, a2) = _figure(3, "Contact force (environment on tool; pressing force = -f_z)")
    _plot(a0, s.get("force_press_raw"), "measured, raw /wrist_ft", color="0.75", linewidth=0.5)
    _plot(a0, s.get("force_press_truth"), "ground truth", color="tab:green", linewidth=0.8)
    _plot(a0, s.get("force_press_filtered"), "measured, filtered", color="tab:blue")
    _plot(a0, s.get("force_desired"), "desired: the user's command, ramped", color="k", linestyle="--")
    _plot(a0, s.get("force_desired_controller"), "the controller's own f_d", color="tab:orange", linestyle=":")
    a0.set_ylabel("f_press [N]")
    _plot(a1, s.get("force_error_truth"), "ground truth", color="tab:green", linewidth=0.8)
    _plot(a1, s.get("force_error_filtered"), "filtered", color="tab:blue")
    a1.axhline(0.0, color="k", linewidth=0.6)
    a1.set_ylabel("f_press - f_d [N]")
    f = s.get("force_filtered") or s.get("force_raw")
    _plot(a2, f, "f_x", column=0, color="tab:red")
    _plot(a2, f, "f_y", column=1, color="tab:purple")
    a2.set_ylabel("tangential (friction) force [N]")
    _mark_phases([a0, a1, a2], phases)
    return _save(fig, path)


def figure_torque(s: Signals, phases: list[mx.Phase], path: Path) -> Path | None:
    """Figs. 16/22/28: measured torques vs the desired torque tau_d = r_d x f."""
    tau = s.get("torque_filtered") or s.get("torque_raw")
    if tau is None:
        return None
    fig, (a0, a1) = _figure(2, "Torque at the sensor (filtered) vs desired")
    tau_d = s.get("torque_desired")
    for i, (axis, color) in enumerate(zip("xyz", ("tab:red", "tab:purple", "tab:blue"))):
        _plot(a0, tau, f"tau_{axis}", column=i, color=color)
        _plot(a0, tau_d, f"tau_d,{axis}", column=i, color=color, linestyle="--")
    a0.set_ylabel("torque [N*m]")
    if not _plot(a1, s.get("torque_error_xy"), "|tau_xy - tau_d,xy|", color="tab:orange"):
        _plot(a1, s.get("torque_xy"), "|tau_xy|", color="tab:orange")
    a1.set_ylabel("tilting torque error [N*m]")
    _mark_phases([a0, a1], phases)
    return _save(fig, path)


def figure_velocity(s: Signals, phases: list[mx.Phase], path: Path) -> Path | None:
    """Figs. 5/12/17/23/29: tangential velocity (tool frame) vs desired."""
    if s.get("velocity") is None:
        return None
    fig, axes = _figure(3, "Tangential velocity in the tool frame")
    for i, axis in enumerate("xy"):
        _plot(axes[i], s.get("velocity"), f"v_{axis} measured", column=i, scale=100.0, color="tab:blue")
        _plot(axes[i], s.get("velocity_desired_held"), f"v_d,{axis}", column=i, scale=100.0,
              color="k", linestyle="--")
        axes[i].set_ylabel(f"v_{axis} [cm/s]")
    _plot(axes[2], s.get("velocity_error"), "e_v,x", column=0, scale=100.0, color="tab:red")
    _plot(axes[2], s.get("velocity_error"), "e_v,y", column=1, scale=100.0, color="tab:purple")
    axes[2].set_ylabel("v_d - v [cm/s]")
    _mark_phases(axes, phases)
    return _save(fig, path)


def figure_position(s: Signals, phases: list[mx.Phase], path: Path) -> Path | None:
    """Figs. 6/18/24/30: integral of v_d vs integral of measured v_e (tool frame), and error."""
    if s.get("position") is None:
        return None
    fig, axes = _figure(3, "Position tracking along the path (integrals of tool-frame velocities)")
    for i, axis in enumerate("xy"):
        _plot(axes[i], s.get("position"), f"x_{axis} = int v_e,{axis} dt", column=i, scale=100.0, color="tab:blue")
        _plot(axes[i], s.get("position_from_pose"), f"from tool pose", column=i, scale=100.0,
              color="tab:green", linewidth=0.8, linestyle=":")
        _plot(axes[i], s.get("position_desired"), f"x_d,{axis} = int v_d,{axis} dt (controller's reference)",
              column=i, scale=100.0, color="k", linestyle="--")
        _plot(axes[i], s.get("position_desired_commanded"), f"int of the commanded v_{axis}", column=i, scale=100.0,
              color="tab:orange", linewidth=0.8, linestyle="-.")
        axes[i].set_ylabel(f"{axis} [cm]")
    commanded = s.get("position_error_commanded") is not None
    error = "position_error_commanded" if commanded else "position_error"
    _plot(axes[2], s.get(error), "e_x", column=0, scale=100.0, color="tab:red")
    _plot(axes[2], s.get(error), "e_y", column=1, scale=100.0, color="tab:purple")
    axes[2].set_ylabel("commanded - x [cm]" if commanded else "x_d - x [cm]")
    _mark_phases(axes, phases)
    return _save(fig, path)


def figure_quaternion(s: Signals, phases: list[mx.Phase], path: Path) -> Path | None:
    """Figs. 7/11: misalignment quaternion q (eq. 27/28) or error e (eq. 57), and its norm."""
    if s.get("quaternion") is None:
        return None
    fig, (a0, a1, a2) = _figure(3, "Misalignment quaternion (q of eq. 27/28, or e of eq. 57)", height=2.0)
    for i, (axis, color) in enumerate(zip("xyz", ("tab:red", "tab:purple", "tab:blue"))):
        _plot(a0, s.get("quaternion"), f"q_{axis}", column=i, color=color)
    a0.set_ylabel("vector part")
    _plot(a1, s.get("quaternion"), "q_0", column=3, color="0.3")
    a1.set_ylabel("scalar part")
    _plot(a2, s.get("quaternion_norm"), "||q|| (vector part), the controller's", color="tab:orange")
    _plot(a2, s.get("quaternion_error_truth"), "||e|| from the ground-truth wrench", color="tab:green", linewidth=0.8)
    a2.set_ylabel("norm")
    _mark_phases([a0, a1, a2], phases)
    return _save(fig, path)


def figure_alignment(s: Signals, phases: list[mx.Phase], path: Path, th: Thresholds) -> Path | None:
    """Figs. 8/13/19/25/31: misalignment angle (ground truth) and the equivalent lever."""
    if s.get("misalignment_deg") is None and s.get("lever_filtered_m") is None and s.get("lever_truth_m") is None:
        return None
    fig, (a0, a1) = _figure(2, "Alignment: angle between tool z and inward surface normal; equivalent lever")
    if _plot(a0, s.get("misalignment_deg"), "arccos(-n_z) from /sim/surface_normal", color="tab:blue"):
        a0.axhline(th.align_deg, color="tab:red", linestyle=":", linewidth=0.8, label=f"{th.align_deg:g} deg")
    a0.set_ylabel("misalignment [deg]")
    _plot(a1, s.get("lever_truth_m"), "ground-truth wrench", scale=1000.0, color="tab:green", linewidth=0.8)
    _plot(a1, s.get("lever_filtered_m"), "filtered wrench", scale=1000.0, color="tab:blue")
    a1.set_ylabel("r_tan = |tau_xy|/|F_z| [mm]")
    _mark_phases([a0, a1], phases)
    return _save(fig, path)


def figure_sliding_surface(s: Signals, phases: list[mx.Phase], path: Path) -> Path | None:
    """Fig. 14: the sliding surface S (eq. 18), one line per joint."""
    sig = s.get("sliding_surface_joints")
    if sig is None:
        return None
    fig, (a0,) = _figure(1, "Sliding surface S (eq. 18)", height=3.0)
    for i in range(sig[1].shape[1]):
        label = JOINT_NAMES[i] if sig[1].shape[1] == len(JOINT_NAMES) else f"S_{i + 1}"
        _plot(a0, sig, label, column=i)
    a0.set_ylabel("S_i [rad/s]")
    _mark_phases([a0], phases)
    return _save(fig, path)


def figure_passivity(s: Signals, phases: list[mx.Phase], path: Path) -> Path | None:
    """Thms. 5 and 9: W(t), W(t) - int v_d^T B_e v_d and the energy-tank level."""
    sig = s.get("passivity")
    if sig is None:
        return None
    fig, (a0, a1) = _figure(2, "Passivity: energy delivered to the environment")
    _plot(a0, sig, "W (Thm. 5)", column=0, color="tab:blue")
    _plot(a0, sig, "W - int v_d^T B_e v_d (Thm. 9)", column=1, color="tab:orange")
    a0.set_ylabel("energy [J]")
    _plot(a1, sig, "energy tank", column=2, color="tab:green")
    a1.set_ylabel("tank [J]")
    _mark_phases([a0, a1], phases)
    return _save(fig, path)


def figure_efforts(s: Signals, phases: list[mx.Phase], path: Path) -> Path | None:
    """Commanded joint efforts as a share of each joint's URDF limit."""
    sig = s.get("efforts")
    if sig is None:
        return None
    fig, (a0,) = _figure(1, "Commanded joint efforts vs URDF limits", height=3.0)
    limits = effort_limits() if sig[1].shape[1] == len(JOINT_NAMES) else np.full(sig[1].shape[1], np.nan)
    for i in range(sig[1].shape[1]):
        if np.isfinite(limits[i]):
            a0.plot(sig[0], 100.0 * sig[1][:, i] / limits[i], linewidth=0.9,
                    label=f"{JOINT_NAMES[i]} (limit {limits[i]:g} N*m)")
        else:
            a0.plot(sig[0], sig[1][:, i], linewidth=0.9, label=f"joint {i} [N*m]")
    for y in (-100.0, 100.0):
        a0.axhline(y, color="tab:red", linestyle=":", linewidth=0.8)
    a0.set_ylabel("tau / tau_max [%]")
    _mark_phases([a0], phases)
    return _save(fig, path)


FIGURES: tuple[tuple[str, str, str], ...] = (
    ("force", "force.png", "Contact force (paper Figs. 4, 10, 15, 21, 27)"),
    ("torque", "torque.png", "Torques (Figs. 16, 22, 28)"),
    ("velocity", "velocity.png", "Tangential velocity tracking (Figs. 5, 12, 17, 23, 29)"),
    ("position", "position.png", "Position tracking and error (Figs. 6, 18, 24, 30)"),
    ("quaternion", "quaternion.png", "Misalignment quaternion / quaternion error (Figs. 7, 11)"),
    ("alignment", "alignment.png", "Misalignment angle and equivalent lever (Figs. 8, 13, 19, 25, 31)"),
    ("sliding_surface", "sliding_surface.png", "Sliding surface S (Fig. 14)"),
    ("passivity", "passivity.png", "Passivity energy (Thms. 5, 9) and energy tank"),
    ("efforts", "efforts.png", "Joint efforts vs limits"),
)


def make_figures(s: Signals, phases: list[mx.Phase], out_dir: Path, th: Thresholds
                 ) -> tuple[dict[str, Path], list[str]]:
    """Write every figure whose data exists; returns {key: path} and problems."""
    makers: dict[str, Callable[[Path], Path | None]] = {
        "force": lambda p: figure_force(s, phases, p),
        "torque": lambda p: figure_torque(s, phases, p),
        "velocity": lambda p: figure_velocity(s, phases, p),
        "position": lambda p: figure_position(s, phases, p),
        "quaternion": lambda p: figure_quaternion(s, phases, p),
        "alignment": lambda p: figure_alignment(s, phases, p, th),
        "sliding_surface": lambda p: figure_sliding_surface(s, phases, p),
        "passivity": lambda p: figure_passivity(s, phases, p),
        "efforts": lambda p: figure_efforts(s, phases, p),
    }
    written: dict[str, Path] = {}
    problems: list[str] = []
    for key, filename, _ in FIGURES:
        try:
            path = makers[key](out_dir / filename)
        except Exception as exc:  # noqa: BLE001 - one broken figure must not lose the report
            problems.append(f"figure {filename} failed: {type(exc).__name__}: {exc}")
            continue
        if path is not None:
            written[key] = path
    return written, problems


# ============================================================================ report.md


def _fmt(value: Any, scale: float = 1.0, digits: int = 4) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "-"
    return f"{float(value) * scale:.{digits}g}"


def _cell(text: str) -> str:
    """Text safe inside a markdown table cell (a bare '|' would split the cell)."""
    return text.replace("|", "&#124;")


def claims_table(metrics: dict[str, Any]) -> list[str]:
    claims = paper_results.claims_for(metrics.get("scenario"))
    if not claims:
        return [f"No paper claims apply to scenario `{metrics.get('scenario')}` (the paper's scenarios: "
                f"{', '.join(paper_results.SCENARIOS)})."]
    lines = ["| claim | figure | paper | this run | pass? |", "|---|---|---|---|---|"]
    for c in claims:
        value, ok = paper_results.evaluate(c, metrics)
        ours = "- (not measured)" if value is None else f"{value:.4g} {c.unit}".strip()
        verdict = "n/a" if ok is None else ("yes" if ok else "**no**")
        paper = c.paper_text()
        if c.relation == "->0":
            paper += f" (we require <= {c.threshold:g} {c.unit})".replace(" )", ")")
        lines.append(f"| {_cell(c.quantity)}: {_cell(c.text)} | {c.figure}, {c.section} | {_cell(paper)} "
                     f"| {_cell(ours)} | {verdict} |")
    return lines


def _window_rows(name: str, m: dict[str, Any] | None) -> str:
    if m is None:
        return f"| {name} | - | - | - | - | - | - | - | - |"

    def get(key: str, sub: str) -> Any:
        entry = m.get(key)
        return None if entry is None else entry.get(sub)

    return (f"| {name} | {_fmt(get('force_error_filtered', 'rms'))} | {_fmt(get('force_error_filtered', 'max_abs'))}"
            f" | {_fmt(get('force_error_truth', 'rms'))} | {_fmt(get('velocity_error', 'rms'), 100)}"
            f" | {_fmt(get('position_error', 'max_abs'), 100)} | {_fmt(get('misalignment_deg', 'steady'))}"
            f" | {_fmt(get('quaternion_norm', 'max'))} | {_fmt(get('lever_filtered_m', 'median'), 1000)} |")


def render_report(metrics: dict[str, Any], figures: dict[str, Path], out_dir: Path) -> str:
    ev = metrics["events"]
    lines = [f"# Run report: {metrics.get('scenario') or '(unknown scenario)'}", "",
             f"Bag: `{metrics['bag']}`  ", f"Timeline t = 0 at sim time {metrics['t0_sim_s']:g} s; data until "
             f"t = {metrics['data_end_s']:.3f} s; phases from: {metrics['phases_source']}.", ""]
    if metrics["missing_topics"]:
        lines += ["## Missing topics", "", "This bag lacks these topics; what depends on them is left out:", ""]
        lines += [f"- `{t}`: {USED_TOPICS[t]}" for t in metrics["missing_topics"]] + [""]
    if metrics["notes"]:
        lines += ["## Notes", ""] + [f"- {n}" for n in metrics["notes"]] + [""]
    lines += ["## The paper's claims beside this run", ""] + claims_table(metrics) + [""]
    lines += ["## Headline numbers", "",
              "| | value |", "|---|---|",
              f"| time to align (< {metrics['thresholds']['align_deg']:g} deg for the rest of the alignment phase) "
              f"| {_fmt(ev['time_to_align_s'])} s |",
              f"| time to align (... for the rest of the run) | {_fmt(ev['time_to_align_run_s'])} s |",
              f"| peak contact force | {_fmt(ev['peak_contact_force_N'])} N |",
              f"| final W / W - int v_d^T B_e v_d / tank | {_fmt(ev['final_W'])} / {_fmt(ev['final_W_excess'])} / "
              f"{_fmt(ev['final_tank'])} J |",
              f"| max joint effort / limit | {_fmt(ev['effort_ratio_max'], 100)} % |", ""]
    lines += ["## Per phase", "",
              "Force error = f_press - f_d (N); velocity error RMS (cm/s); position error max (cm); "
              "misalignment = mean over the last second (deg); norm(q) = max of the quaternion's vector-part "
              "norm; lever median (mm).", "",
              "| window | f err RMS (filt.) | f err max (filt.) | f err RMS (truth) | v err RMS | p err max "
              "| misalign. steady | norm(q) max | lever median |",
              "|---|---|---|---|---|---|---|---|---|"]
    for p in metrics["phases"]:
        end = "end" if p["end"] is None else f"{p['end']:g}"
        lines.append(_window_rows(f"{p['name']} [{p['start']:g}, {end}) s", p))
    lines.append(_window_rows("after alignment", metrics["after_alignment"]))
    lines.append(_window_rows("while moving", metrics["moving"]))
    lines.append(_window_rows("overall", metrics["overall"]))
    lines += ["", "All numbers, with their definitions, are in `metrics.json` (see docs/report.md).", ""]
    if metrics.get("scene"):
        lines += ["## The scene", "", "Rendered from the recorded joint states (PyBullet, headless).", "",
                  " ".join(f"![{f['label']} (t = {f['t']:.1f} s)]({f['file']})" for f in metrics["scene"]), "",
                  " | ".join(f"{f['label']}: t = {f['t']:.1f} s" for f in metrics["scene"]), ""]
    lines += ["## Figures", ""]
    for key, filename, caption in FIGURES:
        if key in figures:
            lines += [f"### {caption}", "", f"![{caption}]({figures[key].relative_to(out_dir).as_posix()})", ""]
        else:
            lines += [f"### {caption}", "", "_Not produced: the bag lacks the data for it._", ""]
    return "\n".join(lines)


def default_out_dir(bag_path: Path) -> Path:
    """Where the report goes by default: ``<bag dir>/report`` for a rosbag2 directory,
    ``<stem>_report`` beside a lone ``.mcap`` file."""
    bag_path = Path(bag_path)
    return bag_path / "report" if bag_path.is_dir() else bag_path.with_name(bag_path.stem + "_report")


def make_report(bag_path: Path | str, out_dir: Path | str | None = None,
                thresholds: Thresholds = Thresholds()) -> Path:
    """Read the bag, write ``metrics.json``, the PNG figures and ``report.md`` into ``out_dir``
    (default :func:`default_out_dir`); returns the path of ``report.md``."""
    bag = read_bag(bag_path)
    out = Path(out_dir) if out_dir is not None else default_out_dir(Path(bag_path))
    out.mkdir(parents=True, exist_ok=True)
    metrics, signals, phases = compute_metrics(bag, thresholds)
    figures, problems = make_figures(signals, phases, out, thresholds)
    metrics["notes"] += problems
    metrics["scene"] = scene_frames(bag, metrics, phases, out)
    metrics["figures"] = {k: p.name for k, p in figures.items()}
    metrics = json_safe(metrics)
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2, allow_nan=False))
    report = out / "report.md"
    report.write_text(render_report(metrics, figures, out))
    return report


def scene_frames(bag: Bag, metrics: dict[str, Any], phases: list[mx.Phase], out: Path) -> list[dict[str, Any]]:
    """Rendered frames of the arm at key moments (needs the scenario and /joint_states)."""
    from phri_controller.analysis import scene

    states = bag.series.get(topics.JOINT_STATES)
    scenario = metrics.get("scenario")
    if states is None or not len(states.get("stamp", [])) or not scenario:
        metrics["notes"].append("no scene frames: the bag lacks /joint_states or a scenario name")
        return []
    t0 = float(metrics["t0_sim_s"])
    base = str(scenario)
    try:
        scene.load_scenario(base)
    except ValueError:
        metrics["notes"].append(f"no scene frames: scenario {base!r} is not installed")
        return []
    spans = [(p.name, p.start, p.end) for p in phases]
    t_end = float(states["stamp"][-1]) - t0
    moments = [(label, t + t0) for label, t in scene.key_times(spans, t_end)]
    frames = scene.render_frames(base, states["stamp"], states["position"], moments, out)
    return [{"label": label, "t": t - t0, "file": path.name} for label, t, path in frames]


def json_safe(value: Any) -> Any:
    """Plain JSON types; NaN/inf (a non-finite sample in the bag) become null."""
    if isinstance(value, dict):
        return {str(k): json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    if value is None or isinstance(value, str):
        return value
    return str(value)


# ============================================================================ CLI


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Register ``phri report`` on the umbrella CLI's subparsers."""
    parser = subparsers.add_parser("report", help="bag -> metrics.json, PNG figures, report.md",
                                   description=DESCRIPTION)
    configure_parser(parser)
    parser.set_defaults(_run=run)
    return parser


def configure_parser(parser: argparse.ArgumentParser) -> None:
    d = Thresholds()
    parser.add_argument("bag", type=Path, help="rosbag2 directory (metadata.yaml + .mcap) or a lone .mcap file")
    parser.add_argument("--out", type=Path, default=None,
                        help="output directory (default: BAG/report, or STEM_report beside a .mcap file)")
    parser.add_argument("--align-deg", type=float, default=d.align_deg,
                        help=f"aligned below this misalignment angle, deg (default {d.align_deg:g})")
    parser.add_argument("--contact-force", type=float, default=d.contact_force,
                        help=f"|F_z| below this is no contact for the lever, N (default {d.contact_force:g})")
    parser.add_argument("--steady-window", type=float, default=d.steady_window,
                        help=f"steady state = mean over this last part of a phase, s (default {d.steady_window:g})")


def run(args: argparse.Namespace) -> int:
    for name in ("align_deg", "contact_force", "steady_window"):
        value = getattr(args, name)
        if not (math.isfinite(value) and value > 0):
            raise SystemExit(f"phri report: --{name.replace('_', '-')} must be a positive number, got {value}")
    th = Thresholds(contact_force=args.contact_force, align_deg=args.align_deg, steady_window=args.steady_window)
    try:
        report = make_report(args.bag, args.out, th)
    except (FileNotFoundError, ValueError) as exc:
        raise SystemExit(f"phri report: {exc}") from exc
    print(f"report: {report}")
    print(f"metrics: {report.parent / 'metrics.json'}")
    print("\n".join(summary_lines(json.loads((report.parent / "metrics.json").read_text()))))
    return 0


def summary_lines(metrics: dict[str, Any]) -> list[str]:
    """The headline numbers and the paper's claims, for a terminal."""
    after = metrics.get("after_alignment") or metrics["overall"]
    fe = after.get("force_error_truth") or after.get("force_error_filtered") or {}
    pe = after.get("position_error_commanded") or after.get("position_error") or {}
    lines = [f"after alignment: force error RMS {_fmt(fe.get('rms'))} N, max {_fmt(fe.get('max_abs'))} N; "
             f"position error max {_fmt(pe.get('max_abs'), 100)} cm; time to align "
             f"{_fmt(metrics['events']['time_to_align_s'])} s; peak contact force "
             f"{_fmt(metrics['events']['peak_contact_force_N'])} N"]
    for c in paper_results.claims_for(metrics.get("scenario")):
        value, ok = paper_results.evaluate(c, metrics)
        verdict = "n/a" if ok is None else ("pass" if ok else "FAIL")
        ours = "not measured" if value is None else f"{value:.4g} {c.unit}".strip()
        lines.append(f"  [{verdict:>4s}] {c.figure}: {c.quantity}: paper {c.paper_text()}, this run {ours}")
    if metrics["missing_topics"]:
        lines.append(f"missing topics: {', '.join(metrics['missing_topics'])}")
    return lines


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="phri report", description=DESCRIPTION)
    configure_parser(parser)
    return run(parser.parse_args(argv))


if __name__ == "__main__":
    raise SystemExit(main())
