"""The construction scene: a table, the two cliffs and the blocks of SceneConfig, and the
Kinova Jaco arm with its three-finger hand (the MJCF that dm_control ships), under physics.

Layout (metres): the bridge is built in the plane x = 0 between the cliffs, exactly as in
the design simulator. The blocks start lying on the table in a staging row in front of the
cliffs (x = STAGING_X), long side along x, each of its own length (`SceneConfig.lengths`):
lying along x, the row's spacing in y does not depend on the lengths. The arm stands on the
table behind the staging row (x = ARM_BASE_X), facing the cliffs. Its six joints and three
fingers are driven by position actuators; the arm's links are gravity-compensated, as the
real arm's controller does. Blocks have free joints: nothing here is planar or teleported.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import mujoco
import numpy as np

from bridgecraft.config import SceneConfig
from bridgecraft.sim.scene import BLOCK_COLORS, CLIFF_DEPTH, cliff_centers, look_at_xyaxes

ARM_BASE_X = 0.62
STAGING_X = 0.32
STAGING_SPACING_Y = 0.15
# m in x beyond a staged block's end still looked at for it (a block knocked off its spot):
# with the paper's 0.12 m blocks, the region reaches one block length either side of the row.
STAGING_SLACK = 0.06
ROBOT_TIMESTEP = 0.002  # grasping needs finer steps than the design simulator
NOSLIP_ITERATIONS = 10  # MuJoCo's post-solver that removes the soft contacts' creep in a grasp
ARM_KP, ARM_DAMPING, ARM_FORCE = 300.0, 30.0, 40.0  # position actuators on the 6 arm joints
# The fingers squeeze with a bounded torque; finger 1 opposes fingers 2 and 3 together, so
# it gets their combined torque and the block stays centred between them.
FINGER_KP, FINGER_TORQUE = 40.0, (16.0, 8.0, 8.0)
FINGER_OPEN, FINGER_CLOSED = 0.6, 1.3  # finger joint targets (rad), within [0.15, 1.35]
PERCEPTION_CAMERA_POS = (STAGING_X, 0.0, 1.05)  # straight above the staging row
BRIDGE_CAMERA_POS = (0.0, 0.0, 1.05)  # straight above the bridge
PERCEPTION_FOVY = 45.0
PERCEPTION_SIZE = (480, 640)
VIDEO_EYE, VIDEO_TARGET = (1.25, -1.05, 0.85), (0.25, 0.0, 0.1)
ARM_PREFIX, HAND_PREFIX = "jaco/", "hand/"
# The arm's geoms live in their own group: the success rays look through it (only blocks make
# a bridge), while cameras and videos are told to show it (`visible_options`).
ROBOT_GEOM_GROUP = 3


def visible_options() -> mujoco.MjvOption:
    options = mujoco.MjvOption()
    options.geomgroup[ROBOT_GEOM_GROUP] = 1
    return options


def rays_ignore_robot() -> np.ndarray:
    groups = np.ones(mujoco.mjNGROUP, dtype=np.uint8)
    groups[ROBOT_GEOM_GROUP] = 0
    return groups


def kinova_dir() -> str:
    import dm_control

    return os.path.join(os.path.dirname(dm_control.__file__), "third_party", "kinova")


@dataclass(frozen=True)
class RobotIds:
    arm_joints: np.ndarray  # (6,) joint ids
    arm_qpos: np.ndarray  # (6,) qpos addresses
    arm_dofs: np.ndarray  # (6,) dof addresses
    finger_qpos: np.ndarray  # (3,)
    arm_actuators: np.ndarray  # (6,)
    finger_actuators: np.ndarray  # (3,)
    grip_site: int
    block_bodies: np.ndarray  # (N,)
    block_geoms: np.ndarray  # (N,)
    block_qpos: np.ndarray  # (N,) first qpos address of each block's free joint
    block_dofs: np.ndarray  # (N,)
    robot_bodies: np.ndarray  # every body of the arm and hand
    finger_geoms: np.ndarray  # geoms of the three fingers (knuckles and tips)
    cliff_geoms: tuple[int, int]
    table_geom: int


def staging_region(config: SceneConfig) -> tuple[np.ndarray, np.ndarray]:
    """(x, y) corners of the table area where staged blocks are looked for."""
    half_y = (config.num_blocks / 2 + 0.5) * STAGING_SPACING_Y
    # Up to 0.30 m blocks (0.17-0.47 m in x) this stays clear of the cliffs (|x| < 0.10).
    margin = max(config.lengths) / 2 + STAGING_SLACK
    return (np.array([STAGING_X - margin, -half_y]), np.array([STAGING_X + margin, half_y]))


def staging_positions(config: SceneConfig) -> np.ndarray:
    """(N, 3) centres of the blocks lying in the staging row."""
    count = config.num_blocks
    ys = (np.arange(count) - (count - 1) / 2) * STAGING_SPACING_Y
    return np.stack([np.full(count, STAGING_X), ys,
                     np.full(count, config.block_thickness / 2)], axis=1)


def staged_in_view(config: SceneConfig) -> list[int]:
    """The blocks whose staging spot the perception camera sees whole: their top faces lie
    inside its image. A row of more than 8 of the paper's blocks reaches beyond it."""
    focal = PERCEPTION_SIZE[0] / (2 * np.tan(np.radians(PERCEPTION_FOVY) / 2))  # pixels
    distance = PERCEPTION_CAMERA_POS[2] - config.block_thickness  # down to the top faces
    # The image's rows run along world x, its columns along world y (the camera's xyaxes).
    half_x = PERCEPTION_SIZE[0] / 2 / focal * distance
    half_y = PERCEPTION_SIZE[1] / 2 / focal * distance
    camera_x, camera_y, _ = PERCEPTION_CAMERA_POS
    return [block for block, ((x, y, _), length)
            in enumerate(zip(staging_positions(config), config.lengths))
            if abs(x - camera_x) + length / 2 <= half_x
            and abs(y - camera_y) + config.block_thickness / 2 <= half_y]


def _rgba(block: int) -> str:
    return " ".join(map(str, BLOCK_COLORS[block % len(BLOCK_COLORS)])) + " 1"


def _world_xml(config: SceneConfig, gap: float, center: float) -> str:
    friction = f'friction="{config.friction} 0.005 0.0001"'
    cliff_half = (CLIFF_DEPTH / 2, config.cliff_width / 2, config.cliff_height / 2)
    cliffs = "".join(
        f'<geom name="{name}" type="box" size="{cliff_half[0]} {cliff_half[1]} '
        f'{cliff_half[2]}" pos="0 {y} {cliff_half[2]}" rgba="0.92 0.92 0.9 1" {friction}/>'
        for name, y in zip(("cliff_left", "cliff_right"), cliff_centers(config, gap, center)))
    half_side = config.block_thickness / 2
    blocks = "".join(
        f'<body name="block{i}" pos="{x} {y} {z}"><freejoint name="block{i}"/>'
        f'<geom name="block{i}" type="box" size="{length / 2} {half_side} {half_side}" '
        f'density="{config.density}" rgba="{_rgba(i)}" '
        f'{friction}/></body>'
        for i, ((x, y, z), length) in enumerate(zip(staging_positions(config),
                                                     config.lengths)))
    cam_x, cam_y, cam_z = PERCEPTION_CAMERA_POS
    return f"""
<mujoco model="bridgecraft_robot">
  <option timestep="{ROBOT_TIMESTEP}" cone="elliptic" impratio="10"
          noslip_iterations="{NOSLIP_ITERATIONS}">
    <flag nativeccd="disable"/>
  </option>
  <visual><global offwidth="1280" offheight="960"/><quality shadowsize="2048"/></visual>
  <asset>
    <texture name="sky" type="skybox" builtin="gradient" width="256" height="256"
             rgb1="0.55 0.68 0.82" rgb2="0.12 0.16 0.22"/>
    <texture name="table" type="2d" builtin="checker" width="256" height="256"
             rgb1="0.62 0.52 0.40" rgb2="0.58 0.48 0.37"/>
    <material name="table" texture="table" texrepeat="8 8" reflectance="0.03"/>
  </asset>
  <worldbody>
    <light pos="0.3 -0.4 1.8" dir="0 0.2 -1" diffuse="0.8 0.8 0.8" castshadow="true"/>
    <light pos="-0.6 0.6 1.4" dir="0.3 -0.3 -1" diffuse="0.3 0.3 0.3" castshadow="false"/>
    <geom name="table" type="plane" size="1.5 1.5 0.05" material="table" {friction}/>
    {cliffs}
    {blocks}
    <camera name="perception" pos="{cam_x} {cam_y} {cam_z}" xyaxes="0 -1 0 1 0 0"
            fovy="{PERCEPTION_FOVY}"/>
    <camera name="bridge" pos="{' '.join(map(str, BRIDGE_CAMERA_POS))}" xyaxes="0 -1 0 1 0 0"
            fovy="{PERCEPTION_FOVY}"/>
    <camera name="overview" pos="{' '.join(map(str, VIDEO_EYE))}"
            xyaxes="{look_at_xyaxes(VIDEO_EYE, VIDEO_TARGET)}" fovy="45"/>
    <site name="arm_mount" pos="{ARM_BASE_X} 0 0"/>
  </worldbody>
</mujoco>
"""


def build_robot_scene(config: SceneConfig, gap: float, center: float = 0.0):
    """Compile the construction scene; returns (model, RobotIds)."""
    world = mujoco.MjSpec.from_string(_world_xml(config, gap, center))
    arm = mujoco.MjSpec.from_file(os.path.join(kinova_dir(), "jaco_arm.xml"))
    hand = mujoco.MjSpec.from_file(os.path.join(kinova_dir(), "jaco_hand.xml"))
    arm.attach(hand, prefix=f"{HAND_PREFIX}", site=arm.site("wristsite"))
    world.attach(arm, prefix=ARM_PREFIX, site=world.site("arm_mount"))
    for body in world.bodies:
        if body.name.startswith(ARM_PREFIX):
            body.gravcomp = 1
    for geom in world.geoms:
        if geom.name.startswith(ARM_PREFIX) or geom.parent.name.startswith(ARM_PREFIX):
            geom.group = ROBOT_GEOM_GROUP
    for i in range(1, 7):
        _position_actuator(world, f"arm{i}", f"{ARM_PREFIX}joint_{i}", ARM_KP, ARM_DAMPING,
                           ARM_FORCE)
    for i, torque in enumerate(FINGER_TORQUE, start=1):
        actuator = _position_actuator(world, f"finger{i}",
                                      f"{ARM_PREFIX}{HAND_PREFIX}finger_{i}", FINGER_KP, 0.0,
                                      torque)
        actuator.ctrlrange = [0.15, 1.35]
        actuator.ctrllimited = True
    model = world.compile()
    return model, _ids(model, config)


def _position_actuator(spec, name, joint, kp, kv, force):
    actuator = spec.add_actuator(name=name, target=joint, trntype=mujoco.mjtTrn.mjTRN_JOINT)
    actuator.set_to_position(kp=kp, kv=kv)
    actuator.forcerange = [-force, force]
    actuator.forcelimited = True
    return actuator


def _ids(model: mujoco.MjModel, config: SceneConfig) -> RobotIds:
    obj = mujoco.mjtObj

    def ident(kind, name):
        index = mujoco.mj_name2id(model, kind, name)
        if index < 0:
            raise KeyError(f"{name} not in the robot scene")
        return index

    arm_joints = np.array([ident(obj.mjOBJ_JOINT, f"{ARM_PREFIX}joint_{i}") for i in range(1, 7)])
    finger_joints = np.array([ident(obj.mjOBJ_JOINT, f"{ARM_PREFIX}{HAND_PREFIX}finger_{i}")
                              for i in range(1, 4)])
    blocks = range(config.num_blocks)
    block_bodies = np.array([ident(obj.mjOBJ_BODY, f"block{i}") for i in blocks])
    block_joints = model.body_jntadr[block_bodies]
    base = ident(obj.mjOBJ_BODY, f"{ARM_PREFIX}b_base")
    robot_bodies = np.array([b for b in range(model.nbody)
                             if model.body_rootid[b] == model.body_rootid[base]])
    finger_bodies = {ident(obj.mjOBJ_BODY, f"{ARM_PREFIX}{HAND_PREFIX}b_finger{s}_{i}")
                     for i in range(1, 4) for s in ("", "_tip")}
    finger_geoms = np.array([g for g in range(model.ngeom) if model.geom_bodyid[g]
                             in finger_bodies])
    return RobotIds(
        arm_joints=arm_joints, arm_qpos=model.jnt_qposadr[arm_joints],
        arm_dofs=model.jnt_dofadr[arm_joints], finger_qpos=model.jnt_qposadr[finger_joints],
        arm_actuators=np.array([ident(obj.mjOBJ_ACTUATOR, f"arm{i}") for i in range(1, 7)]),
        finger_actuators=np.array([ident(obj.mjOBJ_ACTUATOR, f"finger{i}")
                                   for i in range(1, 4)]),
        grip_site=ident(obj.mjOBJ_SITE, f"{ARM_PREFIX}{HAND_PREFIX}pinchsite"),
        block_bodies=block_bodies,
        block_geoms=np.array([ident(obj.mjOBJ_GEOM, f"block{i}") for i in blocks]),
        block_qpos=model.jnt_qposadr[block_joints], block_dofs=model.jnt_dofadr[block_joints],
        robot_bodies=robot_bodies, finger_geoms=finger_geoms,
        cliff_geoms=(ident(obj.mjOBJ_GEOM, "cliff_left"), ident(obj.mjOBJ_GEOM, "cliff_right")),
        table_geom=ident(obj.mjOBJ_GEOM, "table"),
    )
