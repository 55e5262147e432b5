"""Two-foot hopping in place with the 50 kg biped robots/biped3d in a Drake diagram of its own.

    python examples/drake_biped3d.py [--duration 6] [--no-meshcat] [--realtime 1.0]
                                     [--save ticks.npz]

Needs the drake extra (``pip install -e '.[drake]'``).  The diagram: a discrete MultibodyPlant
of the URDF (``bid_wbc.sim.drake_model.add_robot``: the sole spheres, the ground, one actuator
per joint), the BID controller as a LeafSystem (``bid_wbc.drake.BidWbcController``: the
``biped3d_hop`` template and whole-body QP of ``bid-wbc run --engine drake``, updated once per
1 ms control period), Drake's MeshcatVisualizer when a Meshcat can be started (skipped with
``--no-meshcat``; the recording is published for replay in the browser, and the script waits
for Enter before it ends the server when run from a terminal) and a Simulator.

Prints the CoM apex of each hop (the template asks for 1.1 m), the torso tilt and the slip of
the feet, and exits 0 when the robot hopped to the end, 1 when it fell.  ``--save FILE`` writes
every tick (t, q, com_pos, phase, tau) to a numpy ``.npz``: the controller is the one of
``bid-wbc run --robot biped3d --engine drake --controller biped3d_hop --speed 0,0``, and its
torques are that run's log's ``tau`` bit for bit (tests/test_drake.py compares them).
"""
from __future__ import annotations

import argparse
import math
import sys

import numpy as np
import pinocchio as pin

from bid_wbc.robot import load_robot
from bid_wbc.run import RunOptions
from bid_wbc.scenario import JoystickSchedule, Scenario

ROBOT, CONTROLLER = "biped3d", "biped3d_hop"


def build(duration: float, meshcat: bool):
    """The diagram, its controller and plant, and the Meshcat visualizer (or None)."""
    from pydrake.systems.framework import DiagramBuilder

    from bid_wbc.drake import BidWbcController
    from bid_wbc.sim.drake_model import add_robot

    builder = DiagramBuilder()
    robot = add_robot(builder, load_robot(ROBOT), visual=meshcat)
    scenario = Scenario(duration=duration, joystick=JoystickSchedule.constant(0.0, 0.0, 0.0),
                        name="hop")
    controller = builder.AddSystem(BidWbcController(
        robot.plant, CONTROLLER, scenario, RunOptions(robot=ROBOT), record=True))
    controller.connect(builder)
    visualizer = None
    if meshcat:
        visualizer = add_meshcat(builder, robot.scene_graph)
    return builder.Build(), controller, robot.plant, visualizer


def add_meshcat(builder, scene_graph):
    """Drake's MeshcatVisualizer on a new Meshcat (its URL printed), or None when no Meshcat
    can be started here."""
    try:
        from pydrake.geometry import MeshcatVisualizer, StartMeshcat

        meshcat = StartMeshcat()
    except Exception as exc:  # no free port, no network stack: run without the view
        print(f"no Meshcat ({exc}); running without the view")
        return None
    print(f"Meshcat: {meshcat.web_url()}", flush=True)
    return MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat)


def apexes(history) -> list[float]:
    """The CoM height at the top of each flight that follows a stance [m]."""
    phase = np.array([tick.phase for tick in history])
    z = np.array([tick.com_pos[2] for tick in history])
    out = []
    for a in np.flatnonzero((phase[1:] == 0) & (phase[:-1] == 1)) + 1:
        landing = np.flatnonzero(phase[a:] == 1)
        if len(landing):  # a whole flight: its top
            out.append(float(z[a:a + landing[0]].max()))
    return out


def tilt_deg(q: np.ndarray) -> float:
    """The torso's tilt from upright [deg] (Pinocchio's base quaternion x y z w)."""
    qx, qy = q[3], q[4]
    return math.degrees(math.acos(min(1.0, max(-1.0, 1.0 - 2.0 * (qx * qx + qy * qy)))))


def slips(history, feet_of) -> list[float]:
    """Largest horizontal travel of each sole centre during each stance [m]."""
    out, start = [], None
    for k, tick in enumerate(history + [None]):
        stance = tick is not None and tick.phase == 1
        if stance and start is None:
            start = k
        elif not stance and start is not None:
            xy = np.array([feet_of(history[i].q)[:, :2] for i in range(start + 5, k)])
            if len(xy):
                out.append(float(np.linalg.norm(xy - xy[0], axis=2).max()))
            start = None
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=6.0, help="simulated time [s] (6)")
    parser.add_argument("--no-meshcat", action="store_true", help="do not start Meshcat")
    parser.add_argument("--realtime", type=float, default=0.0,
                        help="target real-time rate (0: as fast as possible)")
    parser.add_argument("--save", metavar="FILE", help="write every tick to FILE (.npz)")
    args = parser.parse_args(argv)
    from pydrake.systems.analysis import Simulator

    diagram, controller, plant, visualizer = build(args.duration, not args.no_meshcat)
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    plant.SetPositionsAndVelocities(plant_context, controller.initial_state())
    simulator.set_target_realtime_rate(args.realtime)
    if visualizer is not None:
        visualizer.StartRecording()
    simulator.Initialize()
    # the last tick is computed half a plant step before its time; stop on the last step
    end = round(args.duration / controller.dt) * controller.dt - 0.5 * plant.time_step()
    chunk = 0.1
    t = 0.0
    while t < end and controller.fell is None:
        t = min(end, t + chunk)
        simulator.AdvanceTo(t)
    if visualizer is not None:
        visualizer.StopRecording()
        visualizer.PublishRecording()

    history = controller.history
    heights = apexes(history)
    tilt = max(tilt_deg(tick.q) for tick in history)
    robot = controller.robot

    def feet_of(q):
        data = robot.new_data()
        pin.framesForwardKinematics(robot.model, data, q)
        return np.array([data.oMf[robot.frame_id(f)].translation for f in robot.foot_frames])

    slip = max(slips(history, feet_of), default=0.0)
    status = "fell" if controller.fell is not None else "ok"
    print(f"{status}: {CONTROLLER} on {ROBOT} in a Drake diagram, {controller.ticks} ticks "
          f"({controller.ticks * controller.dt:.2f} s), {len(heights)} hops"
          + (f" -- {controller.fell}" if controller.fell else ""))
    print("apex heights [m]: " + " ".join(f"{h:.3f}" for h in heights))
    print(f"torso tilt [deg]: max {tilt:.1f}; foot slip in stance [mm]: max {1000 * slip:.2f}")
    if args.save:
        np.savez(args.save, **{name: np.array([getattr(tick, name) for tick in history])
                              for name in ("t", "q", "com_pos", "phase", "tau")})
    controller.close()  # release the QP objects before the interpreter exits
    if visualizer is not None and sys.stdin.isatty():
        input("the run is recorded in the Meshcat page (replay there); Enter ends the server ")
    return 0 if status == "ok" else 1


if __name__ == "__main__":
    sys.exit(main())
