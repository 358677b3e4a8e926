"""The training config: nested dataclasses read from `configs/*.yaml` with `--section.key=value` overrides.

Defaults are the reference CycleGAN's (junyanz/pytorch-CycleGAN-and-pix2pix) where it has one, and the
paper's (unpaired demo translation with joint grounding) for the joint branch. Every size is configurable, so
that small configs run on a CPU in minutes; `configs/` holds quick and paper-scale files for each mode.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

MODES = ("cyclegan", "joint_decoder", "joint")


@dataclass
class DataConfig:
    robot: str = "data/demo/robot"  # joint-labelled robot frames (`python -m render robot`): domain Y + joint bank
    human: str = "data/demo/human"  # domain X: a human-demos dataset, a video, or a folder of videos/frame folders
    random_human: bool = True  # add a demos dataset's random-motion frames to X (the paper's 500 random images)
    folder_a: str = ""  # plain CycleGAN: any image folder as X (the reference's trainA/); overrides `human`
    folder_b: str = ""  # plain CycleGAN: any image folder as Y (trainB/); overrides `robot`
    load_size: int = 128  # frames are centre-cropped square and resized to this
    # Cut every frame (both domains) to the fixed square around the table workspace instead of the centred square
    # (sim.camera.workspace_crop, from the robot dataset's camera and table); recorded in the checkpoint's
    # preprocessing, so conversion and the report cut the same box.
    workspace_crop: bool = False
    crop_size: int = 128  # then cropped to this (random crop in training when smaller than load_size)
    flip_human: bool = False  # random horizontal flips of X; off by default: a mirrored scene is not the robot's
    flip_robot: bool = False  # allowed only for unlabelled Y (cyclegan on folders): a flip breaks joint labels
    val_fraction: float = 0.2  # joint_decoder: share of robot episodes held out (the paper's 80/20 split)


@dataclass
class ModelConfig:
    mode: Literal["cyclegan", "joint_decoder", "joint"] = "cyclegan"  # the reference; configs/ pick the mode
    ngf: int = 64  # generator filters in the first layer
    n_blocks: int = 9  # residual blocks in each generator (the reference's resnet_9blocks)
    # joint mode's G (human -> robot) alone, where 0 keeps ngf / n_blocks: its first layer's filters and its residual
    # blocks. configs/quick_renderer.yaml draws the renderer stage's fresh G smaller than F (docs/results.md).
    g_ngf: int = 0
    g_blocks: int = 0
    ndf: int = 64  # discriminator filters in the first layer
    n_layers_d: int = 3  # PatchGAN layers: 3 gives 70x70 patches
    norm: Literal["instance", "batch", "none"] = "instance"
    dropout: float = 0.0  # in the generators' residual blocks (the reference's default: none)
    joint_ngf: int = 32  # J_E / J_D filters at full resolution (doubling per halving, capped below)
    joint_max_channels: int = 256
    encoder_hidden: list[int] = field(default_factory=lambda: [256, 64])  # J_E's fully connected head
    decoder_hidden: list[int] = field(default_factory=lambda: [64, 256])  # J_D's fully connected stem
    joint_decoder: str = ""  # joint mode: checkpoint of a `joint_decoder` run that provides the pre-trained J_D
    finetune_decoder: bool = False  # joint mode: let L_diff update J_D too (the paper keeps it as pre-trained)
    # What J_E reads: the frame (rgb, the paper), or its silhouette against the empty scene (silhouette: white where
    # the frame differs from the scene without robot or person by more than silhouette_threshold in some channel;
    # datasets.transforms.Silhouette). The empty scene is rendered from the robot dataset's scene and stored in the
    # checkpoint, so conversion computes the same silhouettes. G, F and the discriminators always see the frame.
    encoder_input: Literal["rgb", "silhouette"] = "rgb"
    silhouette_threshold: int = 24
    # With encoder_input: silhouette, J_E reads the silhouette's depth too, in its input's third channel (near bright,
    # normalised over the workspace's depth range: sim.camera.workspace_depth; datasets.transforms.depth_code): the
    # robot frames and the human videos need their depth frames (render ... --depth=true; convert.py --depth), and
    # the person prior draws its body and arm with theirs. One silhouette shows where the hand is in the image, not how
    # far along its ray (docs/results.md).
    encoder_depth: bool = False
    # joint mode, G's own levers (both off: the paper's G, a plain CycleGAN generator). generator_condition: joints
    # makes G read J(x) = J_D(J_E(x)) beside x (6 input channels, J(x) without gradient; a robot frame y as G's input,
    # in the identity and y -> F -> G terms, comes with J_D of y's own joints), so that G knows where the arm is.
    # generator_composite: G draws colour and coverage, laid over the robot domain's empty scene (rendered from the
    # robot dataset's scene and kept in G's weights): out = a * rgb + (1 - a) * empty, so that the scene cannot
    # move and whatever G draws is the robot.
    # generator_condition: sketch gives G, instead of J(x), the robot's kinematic skeleton at J_E(x) drawn in the robot
    # camera's view (translation/arm_sketch.py; for a robot frame, at its own joints): where every link is, sharp,
    # where J_D's regression blurs the thin links.
    generator_condition: Literal["none", "joints", "sketch"] = "none"
    generator_composite: bool = False
    # joint mode, the renderer stage (configs/quick_renderer.yaml): the checkpoint of a finished joint run of the same
    # model and data. This run starts from all of its networks and trains G alone, on robot frames as pairs (each
    # drawn from its own condition beside a human frame: loss.robot_pair_batch of them a step, L1 weighted where the
    # arm is by loss.diff_arm_weight; no GAN, cycle or L_diff); J_E, J_D, F and the discriminators stay the joint
    # run's. Its checkpoint is that joint run with a G that draws the robot where the trajectory puts it: the route's
    # model. renderer_init: G starts from the joint run's G, or fresh.
    # `renderer: true` with renderer_of empty is the renderer stage trained alone, without its joint run: with a fresh
    # G that draws from the arm sketch (no D_Y), G's training reads nothing of the joint run, so it can run beside it;
    # its checkpoints hold an untrained J_E until `python -m translation join` puts its G into the finished joint run
    # (the same checkpoint the stage started from the joint run writes). renderer_of implies renderer.
    renderer: bool = False
    renderer_of: str = ""
    renderer_init: Literal["joint_run", "fresh"] = "joint_run"
    # joint mode, J_E alone (translation/encoder_stage.py): a step is J_E's, on the robot labels; G, F and the
    # discriminators stay as drawn. Allowed only where J_E's one teacher is the robot labels (L_diff into G alone, no
    # joint cycle, L_real or L_seq: configs/quick_joint.yaml), where the CycleGAN beside it changes nothing of J_E: its
    # J_E is the full run's up to rounding, at a third of the time. `make demo` trains it and joins the renderer
    # stage's G to it (the route reads J_E, J_D and G; the checkpoint lists F and the discriminators as untrained).
    # J_E reads nothing of J_D, so J_E alone needs no model.joint_decoder: without one, J_D is listed as untrained
    # too, and `python -m translation join --joint-decoder` puts the pre-trained J_D in (make demo trains J_D in the
    # other lane, beside J_E).
    encoder_alone: bool = False

    @property
    def g_size(self) -> tuple[int, int]:
        """Joint mode's G (human -> robot): its first layer's filters and its residual blocks."""
        return self.g_ngf or self.ngf, self.g_blocks or self.n_blocks

    @property
    def renderer_alone(self) -> bool:
        """The renderer stage trained without its joint run (model.renderer, no renderer_of): G alone."""
        return self.renderer and not self.renderer_of


@dataclass
class LossConfig:
    gan_mode: Literal["lsgan", "vanilla"] = "lsgan"
    lambda_cycle: float = 10.0  # per direction (the reference's lambda_A = lambda_B = 10)
    lambda_identity: float = 0.5  # times lambda_cycle, as in the reference
    lambda_diff: float = 1.0  # L_diff (Eq. 6) in the generators' loss L_full (Eq. 9)
    lambda_joint_cycle: float = 0.0  # |F(J(x)) - x|: the cycle of Eq. 3 through J instead of G (our addition)
    # L_diff's gradient: G and J_E (the paper), J_E only (G as the teacher), or G only (J as the teacher: for a J_E
    # that learns from the robot frames' labels, so that J(x) grounds G(x) and G cannot pull J_E off them)
    diff_into: Literal["both", "encoder", "generator"] = "both"
    # L_diff weighted where the arm is (our addition; 0 = the paper's plain mean square): a pixel where J(x) or G(x)
    # stands out of the robot domain's empty scene (by more than 12 of 255, the report's silhouette) counts
    # 1 + diff_arm_weight times, so that the arm's few pixels, not the scene's many, decide L_diff.
    diff_arm_weight: float = 0.0
    # The robot frames' own labels (not in the paper, 0 = the paper's form): each step J_E also learns the joints of
    # robot_label_batch robot frames read directly (L1 on normalised joints), the supervised reader R of
    # bench/joint_ceiling.py inside the joint model. With encoder_input: silhouette the frames are silhouettes changed
    # in shape (thickened by up to robot_label_augment px, patches cut out: datasets.transforms.silhouette_augment);
    # with rgb, photometrically jittered. This trains J_E only.
    lambda_robot_label: float = 0.0
    robot_label_batch: int = 16
    robot_label_augment: int = 2
    # With encoder_input: silhouette, this share of those robot silhouettes is made to look like the person
    # (translation/person_prior.py): the robot erased (render mask), the static body of one of data.human's unlabelled
    # videos laid in, and an arm of a person's proportions drawn from a shoulder to the robot's TCP; the label stays
    # the robot's joints. Needs the robot dataset's masks, and the person standing where the scene says.
    robot_label_person: float = 0.0
    # How that person's trunk stands: "upright" (the static body as it is) or "lean" (the static body's upper half
    # turned about the hips, leant in towards the TCP as far as an arm of the person's proportions needs, up to 45
    # degrees: near hands move the arm alone, far ones make the person lean in, as people do).
    robot_label_person_trunk: Literal["upright", "lean"] = "upright"
    # With lean: the most (degrees) the trunk also turns about the vertical to bring the reaching shoulder towards the
    # hand, as a reaching person twists (0: no turn). The elbow goes half-way, up to 15 cm lower.
    robot_label_person_twist: float = 0.0
    # The robot frames as pairs for G (our addition; 0 = off): each step G also draws, from the batch's human frame x
    # and the robot frame y's own condition (its arm sketch, or J(y)), the frame y itself: |G(x, c(y)) - y|, L1
    # weighted where the arm is by 1 + diff_arm_weight. x does not show y's pose, so G can only meet it by drawing
    # the robot where the condition says: the supervision that L_diff's J(x) gives blurred.
    # Needs model.generator_condition.
    lambda_robot_pair: float = 0.0
    # How many robot frames the term draws each step, beside the batch's own (0: the batch's own alone); the human
    # frames beside them are the batch's, repeated.
    robot_pair_batch: int = 0
    # The renderer stage (model.renderer_of) only: G's drawn pairs also judged by D_Y (the joint run's robot
    # discriminator, trained beside G: the robot frames real, the drawings fake), at this weight beside their L1, as
    # pix2pix trains (its L1 weighs 100 to the GAN's 1). 0: the L1 alone.
    renderer_gan: float = 0.0
    lambda_real: float = 1.0  # L_real (Eq. 7) in the encoder's loss L_JE (Eq. 10)
    lambda_seq: float = 1.0  # L_seq (Eq. 8) in L_JE
    squared_joint_distance: bool = True  # L_real / L_seq as mean squared joint difference, not the plain L2 norm
    real_tolerance: float = 1.0  # L_real is zero within this many bank spacings of the bank (0: the plain minimum)
    seq_tolerance: float = 1.0  # L_seq is zero for steps up to this many robot frame steps (0: the plain distance)
    decoder_gan: float = 0.0  # joint_decoder: weight of D_Y's adversarial loss on J_D(j) (the paper's Eq. 1 option)
    # joint_decoder: Eq. 5's mean square weighted where the arm is, as loss.diff_arm_weight weighs L_diff (0: the
    # paper's plain mean square, under which J_D draws the arm's thin light links faint against the scene)
    decoder_arm_weight: float = 0.0
    pool_size: int = 50  # image pool of each discriminator (0: no pool)


@dataclass
class OptimConfig:
    steps: int = 200_000  # total training steps (the reference: 200 epochs of its datasets)
    decay_steps: int = 100_000  # the learning rate decays linearly to 0 over the last this-many steps
    batch_size: int = 1
    lr: float = 2e-4
    beta1: float = 0.5
    beta2: float = 0.999
    encoder_lr: float = 2e-4  # J_E's own Adam (L_JE is back-propagated separately into J_E)


@dataclass
class LogConfig:
    every: int = 50  # scalars to TensorBoard (and the progress bar) every this-many steps
    image_every: int = 1000  # image grids every this-many steps
    checkpoint_every: int = 5000
    keep_checkpoints: int = 3  # older step checkpoints are deleted; `final.pt` is kept
    val_every: int = 500  # joint_decoder: held-out L2 every this-many steps
    val_batches: int = 8
    tensorboard: bool = True
    progress: bool = True


@dataclass
class RuntimeConfig:
    device: str = "auto"  # auto: CUDA when available, else CPU
    # bf16 autocast: auto (bf16 where the device runs it natively: a CPU with AMX or AVX512-BF16, CUDA with bf16;
    # fp32 elsewhere), true or false. Weights and optimiser state stay fp32 (compute/precision.py).
    bf16: bool | Literal["auto"] = "auto"
    # NHWC memory format for the convolutions: auto (NHWC in bf16 and on CUDA, NCHW in fp32 on a CPU, where it costs
    # the generators; compute/precision.py), true or false.
    channels_last: bool | Literal["auto"] = "auto"
    compile: bool = False  # torch.compile (inductor) each network for training; eager, with a warning, when the
    #                        machine has no C++ compiler. Pays at 128 px and up; see docs/results.md
    seed: int = 0
    threads: int = 0  # torch intra-op threads on CPU (0: H2R_THREADS, else the cores this process may use)


@dataclass
class TrainConfig:
    data: DataConfig = field(default_factory=DataConfig)
    model: ModelConfig = field(default_factory=ModelConfig)
    loss: LossConfig = field(default_factory=LossConfig)
    optim: OptimConfig = field(default_factory=OptimConfig)
    log: LogConfig = field(default_factory=LogConfig)
    runtime: RuntimeConfig = field(default_factory=RuntimeConfig)

    def __post_init__(self):
        o = self.optim
        for name in ("steps", "batch_size"):
            if getattr(o, name) < 1:
                raise ValueError(f"optim.{name} must be at least 1, found {getattr(o, name)}")
        if o.decay_steps < 0:
            raise ValueError(f"optim.decay_steps must be 0 or more, found {o.decay_steps}")
        for name in ("lr", "encoder_lr"):
            if not math.isfinite(getattr(o, name)) or getattr(o, name) <= 0:
                raise ValueError(f"optim.{name} must be a finite number above 0, found {getattr(o, name)}")
        for name in ("beta1", "beta2"):
            if not 0 <= getattr(o, name) < 1:
                raise ValueError(f"optim.{name} must lie in [0, 1), found {getattr(o, name)}")
        if self.runtime.threads < 0:
            raise ValueError(f"runtime.threads must be 0 (the cores this process may use) or more, found "
                             f"{self.runtime.threads}")
        if self.data.crop_size > self.data.load_size:
            raise ValueError(f"data.crop_size ({self.data.crop_size}) must not exceed data.load_size "
                             f"({self.data.load_size})")
        if self.optim.decay_steps > self.optim.steps:
            raise ValueError(f"optim.decay_steps ({self.optim.decay_steps}) must not exceed optim.steps "
                             f"({self.optim.steps})")
        if self.model.renderer_of:
            self.model.renderer = True
        if self.model.mode == "joint" and not (self.model.joint_decoder or self.model.renderer
                                                or self.model.encoder_alone):
            raise ValueError("model.joint_decoder: joint mode needs the checkpoint of a joint_decoder run "
                             "(train one with configs/quick_joint_decoder.yaml)")
        if self.data.flip_robot and self.model.mode != "cyclegan":
            raise ValueError("data.flip_robot: flipping joint-labelled robot images would break their labels")
        if self.model.encoder_depth and (self.model.mode != "joint" or self.model.encoder_input != "silhouette"):
            raise ValueError(f"model.encoder_depth puts the silhouette's depth beside it: it needs model.mode: joint "
                             f"and model.encoder_input: silhouette, found {self.model.mode} and "
                             f"{self.model.encoder_input}")
        m = self.model
        for name, default in (("g_ngf", "ngf"), ("g_blocks", "n_blocks")):
            if getattr(m, name) < 0 or (getattr(m, name) and m.mode != "joint"):
                raise ValueError(f"model.{name} sizes joint mode's G (0: model.{default}): it needs 0 or more and "
                                 f"model.mode: joint, found {getattr(m, name)} and {m.mode}")
        if self.loss.decoder_arm_weight and self.model.mode != "joint_decoder":
            raise ValueError(f"loss.decoder_arm_weight weighs J_D's pre-training (model.mode: joint_decoder), found "
                             f"model.mode: {self.model.mode}")
        if self.model.mode != "joint" and (m.generator_condition != "none" or m.generator_composite
                                           or self.loss.diff_arm_weight):
            raise ValueError(f"model.generator_condition, model.generator_composite and loss.diff_arm_weight are "
                             f"levers of joint mode's G (they need J_D and the robot scene), found model.mode: "
                             f"{self.model.mode}")
        if self.loss.lambda_robot_pair and m.generator_condition == "none":
            raise ValueError("loss.lambda_robot_pair draws robot frames from their own condition: it needs "
                             "model.generator_condition (joints or sketch), found none")
        if m.renderer and (m.mode != "joint" or m.generator_condition == "none"
                           or self.loss.robot_pair_batch < 1):
            raise ValueError(f"model.renderer_of trains a joint model's G on robot pairs: it needs model.mode: joint, "
                             f"model.generator_condition (joints or sketch) and loss.robot_pair_batch of 1 or more, "
                             f"found {m.mode}, {m.generator_condition} and {self.loss.robot_pair_batch}")
        if self.loss.robot_pair_batch < 0:
            raise ValueError(f"loss.robot_pair_batch must be 0 or more, found {self.loss.robot_pair_batch}")
        if self.loss.renderer_gan and not m.renderer_of:
            raise ValueError("loss.renderer_gan weighs the renderer stage's GAN term against the joint run's D_Y: it "
                             "needs model.renderer_of")
        if m.renderer_alone and (m.renderer_init != "fresh" or m.generator_condition != "sketch"):
            raise ValueError(f"model.renderer without model.renderer_of trains G alone, before its joint run exists: "
                             f"it needs model.renderer_init: fresh and model.generator_condition: sketch (nothing of "
                             f"the joint run), found {m.renderer_init} and {m.generator_condition}; or give "
                             f"model.renderer_of")
        if m.encoder_alone:
            c = self.loss
            wrong = [f"loss.{k}={getattr(c, k)}" for k in ("lambda_real", "lambda_seq", "lambda_joint_cycle")
                     if getattr(c, k) > 0]
            if c.lambda_diff > 0 and c.diff_into != "generator":
                wrong.append(f"loss.diff_into={c.diff_into} (L_diff reaches J_E)")
            if m.mode != "joint" or c.lambda_robot_label <= 0:
                wrong.append(f"model.mode={m.mode}, loss.lambda_robot_label={c.lambda_robot_label} (no labels)")
            if m.renderer:
                wrong.append("model.renderer=True (a renderer stage trains G alone)")
            if wrong:
                raise ValueError(f"model.encoder_alone trains J_E alone, the full run's J_E only where its one teacher "
                                 f"is the robot labels; this config's J_E has others ({', '.join(wrong)}): train the "
                                 f"full run (model.encoder_alone: false)")
        for key in ("diff_arm_weight", "decoder_arm_weight", "lambda_robot_pair", "renderer_gan"):
            if not math.isfinite(getattr(self.loss, key)) or getattr(self.loss, key) < 0:
                raise ValueError(f"loss.{key} must be a finite number, 0 or more, found {getattr(self.loss, key)}")


# Keys earlier versions wrote into every run's config and checkpoint, since removed with the options no config used.
# A recorded config that holds one at its old default reads as it did; one that used it is refused, by name.
RETIRED = {("model", "encoder_members"): 1, ("loss", "lambda_label"): 0.0, ("loss", "robot_label_mask"): False,
           ("loss", "robot_label_person_elbow"): "midpoint", ("loss", "robot_label_person_moving"): 0.0,
           ("loss", "robot_label_person_torso"): "flat"}


def without_retired(data: dict, where: str) -> dict:
    """A recorded config (a checkpoint's, a run's) with the retired keys at their old defaults taken out."""
    out = {k: dict(v) if isinstance(v, dict) else v for k, v in data.items()}
    for (section, key), default in RETIRED.items():
        if key in out.get(section, {}):
            value = out[section].pop(key)
            if value != default:
                raise ValueError(f"{where}: {section}.{key} is {value!r}, an option this version no longer has (it "
                                 f"was removed unused; only {default!r} reads as before)")
    return out
