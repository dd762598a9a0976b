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
``phri bench``: where a 1 kHz step's time goes, measured the same way before and after a change.

One run, one machine, every number next to its floor (docs/bench.md says what each means):

1. ``model_floor``: Pinocchio's own cost for the terms the law needs at one state, called
   directly on the controller's model (the calls of ``RobotModel.evaluate``, without its copies);
   ``model_evaluate``: ``RobotModel.evaluate`` itself (:mod:`.parts`).
2. ``control_step``: ``HybridController.update`` replayed on the recorded inputs of a headless
   closed-loop run (the replay reproduces that run's torques exactly; only the steps that were
   engaged and in contact are timed); ratio to the model floor (:mod:`.parts`).
3. ``sim_step``: ``SimWorld.step`` in contact (contact force and sensor included), and PyBullet's
   bare ``stepSimulation`` of the same world as its floor; the ratio (:mod:`.parts`); with
   ``--surfaces`` also ``sim_surfaces``, the step rate on every scenario's surface.
4. ``headless``: real-time factor of ``run_scenario`` (sim and controller in one process).
5. ``ros_lockstep`` (:mod:`.ros`): the nodes of ``phri demo`` over DDS, lockstep, with and
   without the recorder: real-time factor from /clock, and its ratio to the headless one;
   ``ros_lockstep_sim_only`` (:mod:`.ros_nodes`), its floor: the sim node alone against a
   client that echoes every state with a command.
6. ``ros_realtime`` (:mod:`.ros`): the sim on the wall clock at 1 kHz: the fraction of
   /joint_states answered and the controller's receive-to-publish latency; ``ros_recorder``
   (:mod:`.ros_nodes`): recorder_node alone on seven topics at 1 kHz of wall time.
7. ``reference``: a fixed pure-Python and a fixed small-array numpy workload; every time is also
   given in units of them (``*_per_ref``), so runs on two machines can be compared.
8. cProfile of the control step (``bench_profile_control_<robot>.txt``) and of the controller
   node (``bench_profile_ros_<robot>.txt``), beside the JSON.
9. ``ablations`` (:mod:`.ablations`): each in-process optimisation off and on in the same run,
   in interleaved blocks (so a load change hits both).

Times are medians and 99th percentiles over thousands of iterations after a warm-up; nothing
here is a pass/fail threshold. :mod:`.common` holds what the parts share, :mod:`.summary` the
derived ratios and the table, :mod:`.cli` the command.
"""
