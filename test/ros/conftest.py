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
Shared fixtures for the ROS tests (real DDS, separate processes).

Use them like this::

    @pytest.mark.ros
    def test_something(ros_process, ros_client):
        sim = ros_process("sim_bridge_node", "-p", "lockstep:=true")   # after --ros-args
        got = []
        ros_client.node.create_subscription(JointState, "/joint_states", got.append, 100)
        assert ros_client.spin_until(lambda: got, timeout=30.0), sim.failure_report()

* ``ros_env``: this test's environment, also put into ``os.environ``: a ROS_DOMAIN_ID in 1..200
  derived from the test id (and the pytest process id, so two concurrent runs of the same test
  do not share a domain), ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, ROS_LOG_DIR in tmp_path,
  PHRI_CONFIG_DIR = this source tree's config/ (tests test the tree's config, not an installed
  one), unbuffered, uncoloured output.
* ``ros_process(executable, *ros_args, args=())``: starts ``.venv/bin/<executable> [args]
  --ros-args <ros_args>`` with that environment, stdout/stderr to files in tmp_path; at teardown
  SIGINT, then SIGKILL after 10 s, then Fast DDS shared-memory files of dead processes are removed.
* ``rclpy_context``: an initialised rclpy Context (no signal handlers) for the test-side client.
* ``ros_client``: a :class:`RosClient` (node + EventsExecutor) on that context with
  ``spin_until(predicate, timeout)``, ``call(client, request, timeout)`` and ``wait_for(...)``.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
import fcntl
import os
from pathlib import Path
import random
import signal
import subprocess
import sys
import time
from typing import Any

from phri_controller.ros_common.environment import ros_environment
import pytest

REPO = Path(__file__).resolve().parents[2]
BIN = Path(sys.executable).parent
SHM_DIR = Path('/dev/shm')
SHM_MIN_AGE = 5.0  # s: never touch lock files this young (a process may be creating them)


def domain_id_for(test_id: str, salt: int) -> int:
    """Return a ROS_DOMAIN_ID in 1..200, fixed for (test id, salt)."""
    return random.Random(f'{test_id}#{salt}').randint(1, 200)


def _lock_is_free(path: Path) -> bool:
    try:
        with open(path, 'ab') as fd:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            fcntl.flock(fd, fcntl.LOCK_UN)
        return True
    except OSError:
        return False


def clean_dead_fastdds_shm(shm_dir: Path = SHM_DIR, min_age: float = SHM_MIN_AGE) -> list[Path]:
    """
    Remove Fast DDS shared-memory files whose owner processes are gone.

    This is what ``fastdds shm clean`` does: a segment or port ``X`` has a lock file
    ``X_el``/``X_sl`` that a live owner keeps flock()ed; if the lock can be taken, ``X``, its lock
    file and its ``sem.X_mutex`` are removed.

    Returns the removed paths.
    """
    removed: list[Path] = []
    now = time.time()
    try:
        names = [p for p in shm_dir.iterdir() if p.name.startswith(('fastrtps_', 'fastdds_'))]
    except OSError:
        return removed
    for lock in names:
        if not lock.name.endswith(('_el', '_sl')):
            continue
        try:
            if now - lock.stat().st_mtime < min_age or not _lock_is_free(lock):
                continue
        except OSError:
            continue
        base = lock.name[:-3]
        for path in (shm_dir / base, lock, shm_dir / f'sem.{base}_mutex'):
            try:
                path.unlink()
                removed.append(path)
            except OSError:
                pass
    return removed


@pytest.fixture
def ros_env(
    request: pytest.FixtureRequest, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> dict[str, str]:
    log_dir = tmp_path / 'ros_log'
    log_dir.mkdir()
    base = {k: v for k, v in os.environ.items() if k != 'ROS_AUTOMATIC_DISCOVERY_RANGE'}
    settings = ros_environment(
        log_dir, domain_id=domain_id_for(request.node.nodeid, os.getpid()), base=base
    )
    settings.update(
        {
            'PHRI_CONFIG_DIR': str(REPO / 'config'),
            'PYTHONUNBUFFERED': '1',
            'RCUTILS_COLORIZED_OUTPUT': '0',
        }
    )
    for key, value in settings.items():
        monkeypatch.setenv(key, value)
    monkeypatch.delenv('ROS_LOCALHOST_ONLY', raising=False)
    return dict(os.environ)


class RosProcess:
    """A started ROS executable; its output goes to ``stdout_path`` / ``stderr_path``."""

    def __init__(self, argv: list[str], env: dict[str, str], out_dir: Path, label: str) -> None:
        self.argv = argv
        self.stdout_path = out_dir / f'{label}.stdout'
        self.stderr_path = out_dir / f'{label}.stderr'
        with open(self.stdout_path, 'wb') as out, open(self.stderr_path, 'wb') as err:
            self.proc = subprocess.Popen(
                argv,
                env=env,
                stdout=out,
                stderr=err,
                stdin=subprocess.DEVNULL,
                start_new_session=True,
            )
        self.killed = False

    @property
    def pid(self) -> int:
        return self.proc.pid

    def alive(self) -> bool:
        return self.proc.poll() is None

    def stdout(self) -> str:
        return self.stdout_path.read_text(errors='replace')

    def stderr(self) -> str:
        return self.stderr_path.read_text(errors='replace')

    def wait_exit(self, timeout: float) -> int:
        """
        Return the exit code.

        Raises subprocess.TimeoutExpired if still running after ``timeout``.
        """
        return self.proc.wait(timeout=timeout)

    def failure_report(self) -> str:
        state = 'running' if self.alive() else f'exited with {self.proc.returncode}'
        return (
            f'{" ".join(self.argv)} ({state})\n--- stdout ---\n{self.stdout()[-4000:]}'
            f'\n--- stderr ---\n{self.stderr()[-4000:]}'
        )

    def stop(self, grace: float = 10.0) -> int:
        """SIGINT, then SIGKILL after ``grace`` s; returns the exit code."""
        if self.alive():
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(timeout=grace)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.killed = True
                self.proc.wait(timeout=grace)
        return self.proc.returncode


@pytest.fixture
def ros_process(ros_env: dict[str, str], tmp_path: Path) -> Iterator[Callable[..., RosProcess]]:
    started: list[RosProcess] = []

    def start(executable: str, *ros_args: str, args: Sequence[str] = ()) -> RosProcess:
        path = BIN / executable
        if not path.exists():
            raise FileNotFoundError(f'{path} not found: is the package installed in {BIN.parent}?')
        argv = [str(path), *args]
        if ros_args:
            argv += ['--ros-args', *ros_args]
        proc = RosProcess(argv, ros_env, tmp_path, f'{executable}-{len(started)}')
        started.append(proc)
        return proc

    yield start
    for proc in started:
        proc.stop()
    if any(proc.killed for proc in started):
        clean_dead_fastdds_shm(min_age=0.0)


@pytest.fixture
def rclpy_context(ros_env: dict[str, str]) -> Iterator[Any]:
    import rclpy
    from rclpy.context import Context
    from rclpy.signals import SignalHandlerOptions

    context = Context()
    rclpy.init(args=[], context=context, signal_handler_options=SignalHandlerOptions.NO)
    try:
        yield context
    finally:
        if context.ok():
            rclpy.shutdown(context=context)


class RosClient:
    """The test side of a ROS test: one node, one EventsExecutor, bounded waits."""

    def __init__(self, context: Any, name: str = 'test_client') -> None:
        import rclpy
        from rclpy.experimental import EventsExecutor

        self.node = rclpy.create_node(name, context=context)
        self.executor = EventsExecutor(context=context)
        self.executor.add_node(self.node)

    def spin_until(self, predicate: Callable[[], Any], timeout: float) -> bool:
        """
        Dispatch callbacks until ``predicate()`` is truthy or ``timeout`` s pass.

        Returns True for the predicate, False for the timeout.
        """
        deadline = time.monotonic() + timeout
        while not predicate():
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                return bool(predicate())
            self.executor.spin_once(timeout_sec=min(remaining, 0.05))
        return True

    def call(self, client: Any, request: Any, timeout: float = 10.0) -> Any:
        """Call a service once it is available; the response, or AssertionError on timeout."""
        assert self.spin_until(client.service_is_ready, timeout), (
            f'service {client.srv_name} not available'
        )
        future = client.call_async(request)
        assert self.spin_until(future.done, timeout), f'service {client.srv_name} did not answer'
        return future.result()

    @staticmethod
    def inputs_catching_up(refusal: str) -> bool:
        """
        Whether an engage refusal is for inputs the controller is still catching up on.

        Stale or not yet received (InputSupervisor.engage): just after start-up on a loaded machine
        the newest /wrist_ft can lag the joint state by a few hundred ms of sim time, which the
        supervisor rightly refuses and which passes by itself.
        """
        return refusal.startswith('cannot engage contact control')

    def engage(
        self,
        client: Any,
        advance: Callable[[], None],
        *,
        attempts: int = 20,
        retry_if: Callable[[str], bool] = lambda message: True,
    ) -> None:
        """
        Call ``engage`` true until accepted, as a user would; AssertionError with the last refusal.

        Between attempts ``advance()`` lets sim time run; a refusal for which ``retry_if`` of
        its message is false fails at once. At most ``attempts`` calls.
        """
        from std_srvs.srv import SetBool

        for _ in range(attempts):
            response = self.call(client, SetBool.Request(data=True), timeout=30.0)
            if response.success or not retry_if(response.message):
                break
            advance()
        assert response.success, f'engage refused: {response.message}'

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()


@pytest.fixture
def ros_client(rclpy_context: Any) -> Iterator[RosClient]:
    client = RosClient(rclpy_context)
    try:
        yield client
    finally:
        client.close()
