"""Settings of the PyBullet scenes: robot, table and block, camera, light, randomisation, motion.

Loaded from `configs/render/*.yaml` with `typed_config.load(RenderConfig, path, overrides)`. World frame:
z up, metres; the robot (or the person) stands at the origin facing +x, the table is in front of it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

from h2r.robot.joint_space import UR10_TASK_LIMITS

MAX_SIZE = 4096  # pixels per side: 48 MiB an RGB frame; TinyRenderer takes seconds per frame at this size
Vec2 = tuple[float, float]
Vec3 = tuple[float, float, float]
RGB = tuple[float, float, float]


@dataclass
class RobotConfig:
    name: str = "ur10"  # key of robot.assets.ROBOTS
    urdf: str | None = None  # a URDF of your own for that robot; None = the one in example-robot-data
    # Fraction of COLLADA triangles kept. 0.1 renders 4x faster than 1.0 with no visible change at 128-256 px
    # (measured in bench/render_speed.py; the small parts are never decimated).
    mesh_detail: float = 0.1
    base_position: Vec3 = (0.0, 0.0, 0.72)  # on a pedestal, flush with the table top
    base_yaw: float = 0.0
    joint_limits: list[Vec2] = field(default_factory=lambda: [tuple(r) for r in UR10_TASK_LIMITS])


@dataclass
class SceneConfig:
    table_center: Vec2 = (0.78, 0.0)
    table_size: Vec2 = (0.8, 1.3)  # x (depth), y (width)
    table_height: float = 0.72
    block_size: float = 0.05
    # Six environment settings, each a different block start location on the table (the paper used six).
    block_locations: list[Vec2] = field(
        default_factory=lambda: [(0.55, -0.35), (0.55, 0.0), (0.55, 0.35), (0.85, -0.35), (0.85, 0.0), (0.85, 0.35)]
    )
    block_color: RGB = (0.85, 0.15, 0.1)
    table_color: RGB = (0.62, 0.45, 0.3)
    floor_color: RGB = (0.55, 0.55, 0.58)
    background_color: RGB = (0.82, 0.84, 0.88)
    pedestal_color: RGB = (0.3, 0.3, 0.32)

    @property
    def block_rest_height(self) -> float:
        """The block's centre resting on the table top: where it is picked and put, and the lowest a grasp's TCP
        goes."""
        return self.table_height + self.block_size / 2


@dataclass
class CameraConfig:
    # Third person, across the table and to the side, about where one would film a person at the table.
    eye: Vec3 = (2.1, -1.8, 1.9)
    target: Vec3 = (0.4, 0.0, 1.0)
    up: Vec3 = (0.0, 0.0, 1.0)
    fov_deg: float = 55.0  # vertical field of view
    near: float = 0.1
    far: float = 8.0


@dataclass
class LightConfig:
    direction: Vec3 = (1.0, -0.6, 2.0)  # towards the light, world frame
    color: RGB = (1.0, 1.0, 1.0)
    distance: float = 4.0
    ambient: float = 0.55
    diffuse: float = 0.55
    specular: float = 0.15
    shadow: bool = False  # TinyRenderer shadows double the render time


@dataclass
class RandomizeConfig:
    """Domain randomisation, drawn once per episode. Zero turns a term off."""

    light_direction_deg: float = 0.0  # std of the light direction's rotation
    light_color: float = 0.0  # std of each channel's gain
    table_color: float = 0.0  # std per channel
    background_color: float = 0.0  # std per channel (background and floor)
    camera_position: float = 0.0  # std of the eye's offset, metres
    camera_target: float = 0.0  # std of the target's offset, metres


@dataclass
class MotionConfig:
    episode_frames: int = 40  # frames per random-motion sequence
    fps: float = 15.0  # frames are sampled along the trajectory at this rate
    max_joint_speed: float = 0.9  # rad/s peak of any joint on a segment
    max_step: float = 1.2  # rad, largest change of a joint between two waypoints
    min_segment_s: float = 0.6
    clearance: float = 0.01  # metres kept from the table, floor and pedestal
    max_tries: int = 400  # rejected samples before the config is declared unsatisfiable
    # Where the waypoints are drawn. "joint": uniformly within the joint limits (most of it in the air above the
    # pedestal). "workspace": the paper's "within the designated workspace": a TCP position uniform in
    # workspace_box (world x, y, z ranges: over the table, from just above it to 28 cm up, where a tabletop task's
    # hand works; 43 cm up before, which set the reader's mean TCP 10 cm above the hands'), the gripper pointing
    # down tilted by up to max_tilt_deg and turned by up to max_yaw_deg from the base-to-target direction, solved by
    # the closed-form IK nearest the previous waypoint (the reference's elbow-up, wrist-down branch from home).
    space: Literal["joint", "workspace"] = "joint"
    workspace_box: list[Vec2] = field(default_factory=lambda: [(0.35, 1.0), (-0.55, 0.55), (0.76, 1.0)])
    max_tilt_deg: float = 25.0
    max_yaw_deg: float = 45.0
    workspace_max_step: float = 2.0  # rad: a waypoint needing a larger change of any joint is drawn again


@dataclass
class HumanConfig:
    """The synthetic demonstrator (sim/human.py) and its pick-and-place demonstrations."""

    mesh_detail: float = 0.3  # fraction of the STL triangles kept
    stand_position: Vec2 = (0.0, 0.0)  # where the person stands (x, y): the robot base's place by default
    height_range: Vec2 = (1.60, 1.88)  # body height in metres, drawn per demo (equal bounds: no variation)
    randomize_appearance: bool = True  # skin, shirt, trousers, shoes, sleeves drawn per demo
    # Clothes of one colour (RGB in [0, 1]) for every demo instead of drawn ones: a person dressed unlike the drawn
    # demonstrators (whose trousers are dark blues), e.g. the third demo set of docs/results.md. None: drawn.
    shirt: Vec3 | None = None
    trousers: Vec3 | None = None
    ready_position: Vec3 = (0.42, -0.30, 0.95)  # the right hand before and after the task, above the table edge
    goal_x: Vec2 = (0.50, 0.95)  # goal region on the table (world x, y ranges), drawn per demo
    goal_y: Vec2 = (-0.45, 0.45)
    min_goal_distance: float = 0.2  # metres between the block's start and its goal
    approach_height: float = 0.10  # the hand comes down onto the block (and the goal) from this high above it
    carry_height: float = 0.15  # the block is lifted this high to be carried
    hand_speed: float = 1.1  # m/s, peak speed of the minimum-jerk hand path
    # Person-to-person variation, drawn per demo: ready position offset (std, metres) and speed factor range.
    ready_jitter: float = 0.03
    speed_range: Vec2 = (0.85, 1.15)
    min_segment_s: float = 0.3
    grasp_s: float = 0.27  # pause while the hand closes on the block
    release_s: float = 0.2
    fps: float = 15.0
    test_every: int = 5  # demo i is held out for testing when i % test_every == test_every - 1 (20%)
    random_episode_frames: int = 20  # random human motion: frames per sequence
    # Random motion draws hand targets in this box (x, y, z ranges) in front of the person.
    random_box: list[Vec2] = field(default_factory=lambda: [(0.15, 0.85), (-0.6, 0.35), (0.8, 1.45)])
    max_reference_step: float = 0.2  # rad: bound on any reference joint's change between consecutive frames


@dataclass
class RenderConfig:
    robot: RobotConfig = field(default_factory=RobotConfig)
    scene: SceneConfig = field(default_factory=SceneConfig)
    camera: CameraConfig = field(default_factory=CameraConfig)
    light: LightConfig = field(default_factory=LightConfig)
    randomize: RandomizeConfig = field(default_factory=RandomizeConfig)
    motion: MotionConfig = field(default_factory=MotionConfig)
    human: HumanConfig = field(default_factory=HumanConfig)
    size: int = 128  # square images, pixels
    shard_frames: int = 200  # frames per shard (a multiple of motion.episode_frames): the unit of resume

    def __post_init__(self) -> None:
        c = self.camera
        if not (math.isfinite(c.fov_deg) and 1 < c.fov_deg < 179):
            raise ValueError(f"camera.fov_deg must be the vertical field of view in degrees, above 1 and under 179, "
                             f"found {c.fov_deg}")
        if not (0 < c.near < c.far):
            raise ValueError(f"camera.near and camera.far must satisfy 0 < near < far, found {c.near} and {c.far}")
        for key, fps in (("motion.fps", self.motion.fps), ("human.fps", self.human.fps)):
            if not (math.isfinite(fps) and 1 <= fps <= 240):
                raise ValueError(f"{key} must be a frame rate from 1 to 240, found {fps}")
        for key, n in (("motion.episode_frames", self.motion.episode_frames),
                       ("human.random_episode_frames", self.human.random_episode_frames),
                       ("human.test_every", self.human.test_every), ("motion.max_tries", self.motion.max_tries)):
            if n < 1:
                raise ValueError(f"{key} must be at least 1, found {n}")
        if not 16 <= self.size <= MAX_SIZE:
            raise ValueError(f"size must be 16 to {MAX_SIZE} px (TinyRenderer renders on the CPU; a frame of "
                             f"{self.size} px would need {3 * self.size**2 / 2**30:.1f} GiB), found {self.size}")
        if self.shard_frames % self.motion.episode_frames:
            raise ValueError(
                f"shard_frames ({self.shard_frames}) must be a multiple of motion.episode_frames "
                f"({self.motion.episode_frames})"
            )
        for key in ("shirt", "trousers"):
            colour = getattr(self.human, key)
            if colour is not None and not (len(colour) == 3 and all(0 <= v <= 1 for v in colour)):
                raise ValueError(f"human.{key} must be a colour [r, g, b] with each in [0, 1], found {list(colour)}")
        if len(self.scene.block_locations) < 1:
            raise ValueError("scene.block_locations: expected at least one environment setting")
