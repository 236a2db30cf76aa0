"""The robot arm of the 3-D scene: the 7-DoF KUKA LBR iiwa of ``pybullet_data`` with a two-finger
gripper drawn here, posed by inverse kinematics so that its fingertips reach a point.

Posing is kinematic and memoised: the joint angles are a function of the target alone (always
solved from the same rest pose), so a move drawn twice, or backwards, shows the same arm.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from app.render.bullet import p, pybullet_data
from app.render.props import PARKED, Colour, Prop

ARM_URDF = "kuka_iiwa/model.urdf"
EE_LINK = 6  # lbr_iiwa_link_7, the flange
N_JOINTS = 7
IK_ROUNDS = 12
#: Joint angles the inverse kinematics starts from: shoulder forward, elbow high, wrist down.
REST_POSE = (0.0, 0.35, 0.0, -1.75, 0.0, 1.0, 0.0)
#: The arm's look: dark joints, light links, a black gripper with light fingers.
ARM_RGBA: dict[str, Colour] = {"dark": (0.50, 0.52, 0.56, 1.0),
                               "light": (0.88, 0.89, 0.90, 1.0),
                               "gripper": (0.14, 0.14, 0.16, 1.0),
                               "finger": (0.62, 0.64, 0.67, 1.0),
                               "pad": (0.10, 0.10, 0.11, 1.0)}

# The gripper, in metres at full scale: flange to fingertips, and the parts in between.
GRIPPER_LENGTH = 0.20
FINGER_LENGTH = 0.075
FINGER_HALF = (0.005, 0.009, FINGER_LENGTH / 2)  # thickness across the grip, width, length
PALM_HALF = (0.04, 0.016, 0.02)  # long side along the fingers' spread


class Arm:
    """The arm and its gripper in one physics client (the scene's; it is passed to every
    call).

    Parameters
    ----------
    client : int
        The physics client.
    base : sequence of float
        Where the arm's base stands on the table (x, y; z = 0).
    facing : float
        Yaw (radians) of the base: the direction the arm reaches out to.
    scale : float
        Size of the gripper relative to full scale (it shrinks with the cells of large
        layouts; the arm keeps its size to keep its reach).
    yaw : float
        Yaw (radians) of the gripper about the vertical: the fingers spread along
        (cos yaw, sin yaw).
    """

    def __init__(self, client: int, base: Sequence[float], facing: float, scale: float = 1.0,
                 yaw: float = 0.0) -> None:
        self.client, self.scale = client, scale
        p.setAdditionalSearchPath(pybullet_data.getDataPath(), physicsClientId=client)
        self.robot = p.loadURDF(ARM_URDF, basePosition=(float(base[0]), float(base[1]), 0.0),
                                baseOrientation=p.getQuaternionFromEuler((0.0, 0.0, facing)),
                                useFixedBase=True, physicsClientId=client)
        self._base = p.getBasePositionAndOrientation(self.robot, physicsClientId=client)
        for link in range(-1, N_JOINTS):
            colour = ARM_RGBA["dark" if link in (-1, 1, 3, 5) else "light"]
            p.changeVisualShape(self.robot, link, rgbaColor=colour, physicsClientId=client)
        # Pointing down (half a turn about x), then turned by ``yaw`` about the vertical.
        self.orientation = p.multiplyTransforms(
            (0, 0, 0), p.getQuaternionFromEuler((0.0, 0.0, yaw)),
            (0, 0, 0), p.getQuaternionFromEuler((math.pi, 0.0, 0.0)))[1]
        s = scale
        fx, fy, fz = (v * s for v in FINGER_HALF)
        self.palm = Prop(client, "gripper")
        # Flange coupling, the gripper's body, then the palm the fingers slide in.
        self.palm.cylinder(0.036 * s, 0.03 * s, (0, 0, 0.015 * s), ARM_RGBA["gripper"])
        self.palm.cylinder(0.03 * s, 0.05 * s, (0, 0, 0.055 * s), ARM_RGBA["dark"])
        palm_z = (GRIPPER_LENGTH - FINGER_LENGTH) * s - PALM_HALF[2] * s
        self.palm.box([v * s for v in PALM_HALF], (0, 0, palm_z), ARM_RGBA["gripper"]).build()
        self.fingers = [Prop(client, "gripper").box((fx, fy, fz), (0, 0, 0), ARM_RGBA["finger"])
                        .box((fx * 0.4, fy * 0.9, fz * 0.7), (-sign * fx, 0, fz * 0.2),
                             ARM_RGBA["pad"]).build()
                        for sign in (1, -1)]
        self._finger_z = (GRIPPER_LENGTH - FINGER_LENGTH / 2) * s
        self._finger_x = fx
        self._solutions: dict[tuple[float, float, float], tuple[float, ...]] = {}
        self.error = 0.0
        self.visible = True

    @property
    def props(self) -> list[Prop]:
        """The gripper's props (the arm itself is a multi-link body, :attr:`robot`)."""
        return [self.palm, *self.fingers]

    def points(self) -> np.ndarray:
        """Corners of boxes that hold the arm and its gripper in their current pose (world)."""
        boxes = [p.getAABB(self.robot, link, physicsClientId=self.client)
                 for link in range(-1, N_JOINTS)]
        pos = np.array(self.palm.pose[0])
        reach = 0.07 * self.scale
        boxes.append((pos - reach, pos + reach))
        for finger in self.fingers:
            centre = np.array(finger.pose[0])
            boxes.append((centre - reach, centre + reach))
        return np.array([(box[0][0] if i & 1 else box[1][0], box[0][1] if i & 2 else box[1][1],
                          box[0][2] if i & 4 else box[1][2]) for box in boxes for i in range(8)])

    @property
    def bodies(self) -> frozenset[int]:
        """Every body of the arm and its gripper."""
        return frozenset([self.robot, *self.palm.bodies,
                          *(b for finger in self.fingers for b in finger.bodies)])

    def pose(self, tip: Sequence[float], opening: float) -> None:
        """Put the fingertips' midpoint at ``tip`` (world), the gripper pointing down and the
        fingers ``opening`` metres apart (inner faces)."""
        self.unpark()
        flange = np.array([tip[0], tip[1], tip[2] + GRIPPER_LENGTH * self.scale], dtype=float)
        key = tuple(np.round(flange, 5))
        joints = self._solutions.get(key)
        if joints is None:
            joints = self._solve(flange)
            self._solutions[key] = joints
        for j in range(N_JOINTS):
            p.resetJointState(self.robot, j, joints[j], physicsClientId=self.client)
        state = p.getLinkState(self.robot, EE_LINK, computeForwardKinematics=True,
                               physicsClientId=self.client)
        pos, orn = state[4], state[5]
        self.error = float(np.linalg.norm(np.subtract(pos, flange)))
        self.palm.place(pos, orn)
        for sign, finger in zip((1, -1), self.fingers, strict=True):
            local = (sign * (opening / 2 + self._finger_x), 0.0, self._finger_z)
            finger_pos, _ = p.multiplyTransforms(pos, orn, local, (0, 0, 0, 1))
            finger.place(finger_pos, orn)

    def _solve(self, flange: np.ndarray) -> tuple[float, ...]:
        client, robot = self.client, self.robot
        for j in range(N_JOINTS):
            p.resetJointState(robot, j, REST_POSE[j], physicsClientId=client)
        # One call can stop short; a few more, each from the last answer, converge everywhere
        # on the table. (PyBullet's null-space variant, with joint limits and rest poses, fails
        # to reach the cells near the base, so it is not used.)
        joints: Sequence[float] = REST_POSE
        for _ in range(IK_ROUNDS):
            joints = p.calculateInverseKinematics(
                robot, EE_LINK, flange.tolist(), self.orientation, maxNumIterations=100,
                residualThreshold=1e-6, physicsClientId=client)
            for j in range(N_JOINTS):
                p.resetJointState(robot, j, joints[j], physicsClientId=client)
            pos = p.getLinkState(robot, EE_LINK, computeForwardKinematics=True,
                                 physicsClientId=client)[4]
            if np.linalg.norm(np.subtract(pos, flange)) < 2e-4:
                break
        return tuple(float(v) for v in joints[:N_JOINTS])

    def park(self) -> None:
        """Take the arm out of sight."""
        if not self.visible:
            return
        self.visible = False
        p.resetBasePositionAndOrientation(self.robot, PARKED, (0, 0, 0, 1),
                                          physicsClientId=self.client)
        self.palm.park()
        for finger in self.fingers:
            finger.park()

    def unpark(self) -> None:
        """Put the arm back on its base (in its last pose)."""
        if self.visible:
            return
        self.visible = True
        p.resetBasePositionAndOrientation(self.robot, *self._base, physicsClientId=self.client)
        self.palm.unpark()
        for finger in self.fingers:
            finger.unpark()
