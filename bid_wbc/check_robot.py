"""Check a robot model: do Pinocchio and the MuJoCo plant describe the same physics?

``check_robot(name)`` loads ``robots/<name>/robot.toml`` (or a path), builds the MuJoCo model
from the same URDF (:func:`bid_wbc.sim.mujoco_model.build_mujoco_model`) and compares, at the
neutral and the ``[posture]`` configuration and at random configurations within the joint limits
(random base pose):

* total mass (sum of MuJoCo's body masses against Pinocchio's inertias),
* centre of mass (MuJoCo's ``subtree_com`` of the root body against ``pin.centerOfMass``),
* joint-space mass matrix (``mj_fullM`` against ``T^T crba T``, T mapping MuJoCo's velocity to
  Pinocchio's, :meth:`~bid_wbc.sim.mujoco_model.StateMap.velocity_matrix`).

Errors are relative: |mass difference| / mass, |CoM difference| / max(1 m, |CoM|) and
max |M difference| / max |M|.  All must be <= ``tolerance`` (1e-6).  The command
``bid-wbc check-robot ROBOT`` prints :meth:`CheckReport.lines` and exits 0 when they hold, 1 when
not, 2 when the robot cannot be loaded (missing package, URDF, frame ...: one line).
"""
from __future__ import annotations

import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import mujoco
import numpy as np
import pinocchio as pin

from .errors import BidError
from .robot import RobotModel, load_robot

TOLERANCE = 1e-6


@dataclass
class CheckReport:
    """Agreement figures of one robot (relative errors, see the module docstring)."""

    robot: str
    urdf: Path
    nq: int
    nv: int
    n_actuated: int
    mass_pinocchio: float
    mass_mujoco: float
    com_error: float
    mass_matrix_error: float
    configurations: int
    tolerance: float = TOLERANCE
    torque_limits: dict[str, float] = field(default_factory=dict)
    contact_points: tuple[int, int] = (0, 0)

    @property
    def mass_error(self) -> float:
        return abs(self.mass_mujoco - self.mass_pinocchio) / self.mass_pinocchio

    @property
    def ok(self) -> bool:
        return max(self.mass_error, self.com_error, self.mass_matrix_error) <= self.tolerance

    def lines(self) -> list[str]:
        finite = [v for v in self.torque_limits.values() if np.isfinite(v)]
        limits = (f"{min(finite):g} .. {max(finite):g} N m" if finite else "none")
        verdict = "OK" if self.ok else "FAILED"
        return [
            f"robot {self.robot}: {self.urdf}",
            f"  nq = {self.nq}, nv = {self.nv}, {self.n_actuated} actuated joints (torque limits "
            f"{limits}), contact points {self.contact_points[0]} + {self.contact_points[1]}",
            f"  mass: Pinocchio {self.mass_pinocchio:.8g} kg, MuJoCo {self.mass_mujoco:.8g} kg, "
            f"relative error {self.mass_error:.2e}",
            f"  CoM: largest relative error {self.com_error:.2e} over {self.configurations} "
            "configurations",
            f"  mass matrix: largest relative error {self.mass_matrix_error:.2e} over "
            f"{self.configurations} configurations",
            f"  {verdict} (tolerance {self.tolerance:g})",
        ]


def random_configuration(robot: RobotModel, rng: np.random.Generator,
                         height: float = 1.5) -> np.ndarray:
    """A configuration within the joint limits; a floating base anywhere in a 2 x 2 x 0.5 m box
    at ``height`` with a random orientation."""
    lower = robot.model.lowerPositionLimit.copy()
    upper = robot.model.upperPositionLimit.copy()
    # unbounded joints (e.g. continuous): any angle
    lower = np.where(np.isfinite(lower) & (np.abs(lower) < 1e10), lower, -np.pi)
    upper = np.where(np.isfinite(upper) & (np.abs(upper) < 1e10), upper, np.pi)
    if robot.root_joint != "fixed":
        lower[:3], upper[:3] = [-1.0, -1.0, height], [1.0, 1.0, height + 0.5]
    q = lower + rng.uniform(size=robot.nq) * (upper - lower)
    if robot.root_joint == "free_flyer":
        quat = rng.normal(size=4)
        q[3:7] = quat / np.linalg.norm(quat)
    return q


def check_robot(robot: str | Path | RobotModel, configurations: int = 10, seed: int = 0,
                tolerance: float = TOLERANCE) -> CheckReport:
    """Compare Pinocchio's and MuJoCo's mass, CoM and mass matrix (see the module docstring).

    Raises:
        ConfigError: the robot cannot be loaded or MuJoCo cannot build it.
    """
    from .sim.mujoco_model import StateMap, build_mujoco_model

    robot = robot if isinstance(robot, RobotModel) else load_robot(robot)
    model, _ = build_mujoco_model(robot, robot.mujoco.timestep)
    state_map = StateMap(robot, model)
    rng = np.random.default_rng(seed)
    pin_data = robot.new_data()
    data = mujoco.MjData(model)
    root = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, robot.root_link)
    qs = [robot.neutral(), robot.posture.copy()]
    qs += [random_configuration(robot, rng) for _ in range(max(0, configurations - 2))]
    com_error = mass_matrix_error = 0.0
    mass_mj = np.zeros((model.nv, model.nv))
    for q in qs:
        v = rng.normal(size=robot.nv)
        mujoco.mj_resetData(model, data)
        state_map.to_mujoco(q, v, data.qpos, data.qvel)
        mujoco.mj_forward(model, data)
        com_pin = np.array(pin.centerOfMass(robot.model, pin_data, q))
        com_mj = data.subtree_com[max(root, 0) if robot.root_joint != "fixed" else 0]
        com_error = max(com_error, float(np.linalg.norm(com_mj - com_pin)
                                         / max(1.0, np.linalg.norm(com_pin))))
        mujoco.mj_fullM(model, data, mass_mj)
        mass_pin = pin.crba(robot.model, pin_data, q)
        mass_pin = np.triu(mass_pin) + np.triu(mass_pin, 1).T
        transform = state_map.velocity_matrix(data.qpos)
        difference = transform.T @ mass_pin @ transform - mass_mj
        mass_matrix_error = max(mass_matrix_error,
                                float(np.abs(difference).max() / np.abs(mass_mj).max()))
    return CheckReport(
        robot=robot.name, urdf=robot.urdf_path, nq=robot.nq, nv=robot.nv,
        n_actuated=robot.n_actuated, mass_pinocchio=robot.mass,
        mass_mujoco=float(model.body_mass.sum()), com_error=com_error,
        mass_matrix_error=mass_matrix_error, configurations=len(qs), tolerance=tolerance,
        torque_limits=dict(zip(robot.actuated_joints, map(float, robot.torque_limits))),
        contact_points=tuple(len(p) for p in robot.contact_points))  # type: ignore[arg-type]


def run(robot: str, configurations: int = 10, seed: int = 0,
        out: Callable[[str], None] = print, err: Callable[[str], None] | None = None) -> int:
    """``bid-wbc check-robot ROBOT``: print the figures; exit code 0 (agree), 1 (disagree) or 2
    (the robot cannot be loaded: one line on ``err``, default stderr)."""
    err = err or (lambda line: print(line, file=sys.stderr))
    try:
        report = check_robot(robot, configurations=configurations, seed=seed)
    except BidError as exc:
        err(f"bid-wbc check-robot: {exc}")
        return 2
    for line in report.lines():
        out(line)
    return 0 if report.ok else 1


def main(argv: list[str] | None = None) -> int:
    """``python -m bid_wbc.check_robot ROBOT [--configurations N] [--seed S]``."""
    import argparse

    parser = argparse.ArgumentParser(prog="bid-wbc check-robot", description=__doc__.splitlines()[0])
    parser.add_argument("robot", help="robot name (robots/<name>/robot.toml) or a robot.toml path")
    parser.add_argument("--configurations", type=int, default=10,
                        help="configurations compared (neutral, posture, then random)")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    return run(args.robot, args.configurations, args.seed)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
