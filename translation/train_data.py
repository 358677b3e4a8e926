"""What each training step sees: batches drawn reproducibly from the human and robot domains.

Batch `step` on rank `r` is a pure function of (seed, r, step): indices are drawn with replacement and crops
and flips from a generator seeded by those three numbers. A resumed run therefore sees exactly the batches an
uninterrupted one would, with no sampler state to save, and ranks never see the same draw.

Domains (DataConfig):
- X, human: `data.human` as sequences (`datasets.sequences`): a demos dataset's train split (plus its random
  frames), videos, or frame folders. Each draw is a frame x_t and its successor x_{t+1} (for L_seq). Or, for
  plain CycleGAN, any image folder `data.folder_a`.
- Y, robot: the joint-labelled frames of `data.robot` (their normalised joints feed J_D and the bank of L_real),
  or any image folder `data.folder_b` for plain CycleGAN.

When J_E reads silhouettes (`model.encoder_input: silhouette`), a batch also holds `human_enc` and
`human_next_enc`: the same frames' silhouettes against the empty scene, preprocessed with the same draw. With
`loss.lambda_robot_label`, it holds `label_robot` (robot frames for J_E, silhouettes or frames as J_E reads them)
and `label_joints`, a second robot draw of `loss.robot_label_batch` frames (silhouettes changed in shape here,
from the batch's own generator, so that resumed runs draw the same; a share `loss.robot_label_person` of them turned
into the person's static body with an arm drawn to the robot's TCP, translation/person_prior.py). With
`loss.lambda_robot_pair`, `pair_robot` and `pair_joints`: `loss.robot_pair_batch` more robot frames with their
joints, drawn after the rest.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from h2r.datasets import format as fmt
from h2r.datasets.format import dataset_scene
from h2r.datasets.human_demos import load_truth
from h2r.datasets.robot_frames import RobotFrames
from h2r.datasets.sequences import Sequence, image_files, open_sequences
from h2r.datasets.transforms import Preprocess, Silhouette, silhouette_augment
from h2r.robot.ur_ik import tcp_position
from h2r.sim.camera import Camera, workspace_crop, workspace_depth
from h2r.sim.config import RenderConfig
from h2r.sim.stage import RobotStage
from h2r.translation.person_prior import STATIC_MIN_FRAMES, PersonPrior, static_body, static_depth
from h2r.translation.train_config import TrainConfig


@dataclass(frozen=True)
class StageFacts:
    scene: RenderConfig
    empty: np.ndarray  # uint8 [H, W, 3]: the scene without robot or person
    base_pose: np.ndarray  # world_T_base_link
    tcp_offset: float


class DataError(ValueError):
    """Training data that is missing or does not fit the config."""


def _folder_sequence(path: str, what: str) -> Sequence:
    p = Path(path)
    if not p.is_dir():
        raise DataError(f"{what}: expected a folder of images, found nothing at {p}")
    files = image_files(p)
    if not files:
        raise DataError(f"{what}: expected images in {p}, found none")
    return Sequence(p.name, p, files)


class TrainingData:
    def __init__(self, cfg: TrainConfig, rank: int = 0, expected_joints: list[str] | None = None):
        self.cfg, self.rank = cfg, rank
        d = cfg.data
        box = None
        if d.workspace_crop:

            box = workspace_crop(dataset_scene(d.robot)[0])
        self.preprocess = Preprocess(d.load_size, d.crop_size, box)
        mode = cfg.model.mode
        self.silhouette: Silhouette | None = None
        labels = mode == "joint" and cfg.loss.lambda_robot_label > 0
        if not 0 <= cfg.loss.robot_label_person_twist <= 90:
            raise DataError(f"loss.robot_label_person_twist is the trunk's most turn in degrees, in [0, 90], found "
                            f"{cfg.loss.robot_label_person_twist}")
        if not 0 <= cfg.loss.robot_label_person <= 1:
            raise DataError(f"loss.robot_label_person is a share of frames in [0, 1], found "
                            f"{cfg.loss.robot_label_person}")
        if cfg.loss.robot_label_person > 0 and (not labels or cfg.model.encoder_input != "silhouette"):
            raise DataError("loss.robot_label_person changes J_E's labelled robot silhouettes: it needs model.mode: "
                            "joint, model.encoder_input: silhouette and loss.lambda_robot_label > 0")
        self.depth = mode == "joint" and cfg.model.encoder_depth  # J_E reads the silhouettes' depth
        if mode == "joint" and cfg.model.encoder_input == "silhouette":
            span = workspace_depth(self._robot_stage.scene) if self.depth else None
            self.silhouette = Silhouette(self._robot_stage.empty, cfg.model.silhouette_threshold, span)
        self.robot: RobotFrames | None = None
        self.robot_folder: Sequence | None = None
        if d.folder_b and mode == "cyclegan":
            self.robot_folder = _folder_sequence(d.folder_b, "data.folder_b")
        else:
            root = Path(d.robot)
            if not (root / fmt.MANIFEST).is_file():
                raise DataError(f"data.robot: expected a robot dataset (render it with `python -m render robot --out "
                                f"{root}`), found no {fmt.MANIFEST} in {root}")
            masks = labels and cfg.loss.robot_label_person > 0
            self.robot = RobotFrames(root, expected_joints=expected_joints, load_masks=masks)
        self.human: list[Sequence] = []
        if mode != "joint_decoder":
            if d.folder_a and mode == "cyclegan":
                self.human = [_folder_sequence(d.folder_a, "data.folder_a")]
            else:
                try:
                    self.human = open_sequences(d.human, split="train", random_frames=d.random_human)
                except (fmt.DatasetFormatError, ValueError) as exc:
                    raise DataError(f"data.human: {exc}") from exc
        if self.depth:
            self._check_depth()
        self.person, self._tcp = self._person_prior() if labels and cfg.loss.robot_label_person > 0 else (None, None)
        # (sequence, t) for every frame that has a successor; single-frame sequences pair a frame with itself.
        self.pairs = [(s, t) for s, seq in enumerate(self.human) for t in range(max(1, len(seq) - 1))]
        n_robot = len(self.robot) if self.robot is not None else len(self.robot_folder)
        self.robot_val, self.robot_train = np.zeros(0, np.int64), np.arange(n_robot)
        if mode == "joint_decoder" and d.val_fraction > 0:
            # Held out by episode: frames of one random-motion episode are a few centimetres apart, so a frame
            # split would score J_D on near-copies of its training frames and hide how it extrapolates.
            episode = self.robot.labels["episode"].astype(np.int64)
            episodes = np.unique(episode)
            order = np.random.default_rng(cfg.runtime.seed).permutation(episodes)
            n_val = int(round(d.val_fraction * len(episodes)))
            if len(episodes) > 1:
                n_val = min(max(n_val, 1), len(episodes) - 1)
                val = np.isin(episode, order[:n_val])
                self.robot_val, self.robot_train = np.flatnonzero(val), np.flatnonzero(~val)

    def _check_depth(self) -> None:
        """model.encoder_depth: the robot frames and every human sequence must come with their depth frames."""
        if self.robot is not None and not self.robot.has_depth:
            raise DataError(f"data.robot: model.encoder_depth reads the robot frames' depth, and {self.robot.root} was "
                            f"rendered without it (render it again with `python -m render robot ... --depth=true`)")
        lacking = [seq for seq in self.human if seq.depth_source is None]
        if lacking:
            raise DataError(f"data.human: model.encoder_depth reads the human frames' depth, and {len(lacking)} of "
                            f"{len(self.human)} sequences have none (first: {lacking[0].source}); render the demos "
                            f"with `python -m render human-demos ... --depth=true`")

    def _seq_depth(self, seq: Sequence, t: int) -> np.ndarray | None:
        return seq.depth(t) if self.depth else None

    def _person_prior(self):
        """loss.robot_label_person's drawer (the static body of every human video long enough to tell, and its
        depth where J_E reads depth; the scene camera at the robot frames' size) and each robot frame's TCP, world
        [N, 3] (where it draws the hand)."""

        bodies, depths = [], []
        for seq in self.human:
            if len(seq) < STATIC_MIN_FRAMES:
                continue
            sil = np.stack([self.silhouette(seq.frame(t), f"{seq.name} frame {t}", self._seq_depth(seq, t))[..., 0]
                            for t in range(len(seq))])
            bodies.append(static_body(sil))
            if self.depth:
                depths.append(static_depth(sil, seq.depth()))
        if not bodies:
            raise DataError(f"loss.robot_label_person: the person's static body needs a video of at least "
                            f"{STATIC_MIN_FRAMES} frames in data.human ({self.cfg.data.human}), found none")
        size = self.robot.size[0]
        st = self._robot_stage
        camera = Camera.from_config(st.scene.camera, size)
        tcp = tcp_position(np.asarray(self.robot.labels["joints_rad"], float), st.base_pose, st.tcp_offset)
        loss = self.cfg.loss
        return PersonPrior(bodies, camera, np.array([*st.scene.human.stand_position, 0.0]),
                           lean=loss.robot_label_person_trunk == "lean",
                           twist_max=np.radians(loss.robot_label_person_twist),
                           depths=depths if self.depth else None,
                           depth_range=self.silhouette.depth_range if self.depth else None), tcp

    @functools.cached_property
    def _robot_stage(self) -> StageFacts:
        """What the robot dataset's scene gives, read once from one PyBullet stage: the scene, its empty render, the
        robot's base pose and TCP offset."""
        scene = dataset_scene(self.cfg.data.robot)[0]
        with RobotStage(scene) as stage:
            return StageFacts(scene, stage.render_empty(), stage.base_pose(), stage.tcp_offset)

    @property
    def robot_background(self) -> torch.Tensor:
        """The robot dataset's scene without robot or person, [3, S, S] in [-1, 1], preprocessed as its frames are
        (what joint mode's G levers draw over and weigh against)."""
        return self.preprocess(self._robot_stage.empty)

    @property
    def robot_geometry(self) -> tuple[Camera, np.ndarray, float]:
        """The robot frames' camera (at their size), world_T_base_link and TCP offset: where the arm sketch draws."""
        st = self._robot_stage
        return Camera.from_config(st.scene.camera, self.robot.size[0]), st.base_pose, st.tcp_offset

    @property
    def joint_names(self) -> list[str]:
        return self.robot.joint_names if self.robot is not None else []

    @property
    def joint_limits(self) -> tuple[list[float], list[float]]:
        j = self.robot.manifest["joints"]
        return list(j["lower"]), list(j["upper"])

    @property
    def bank(self) -> torch.Tensor:
        """J_Ag: every recorded normalised joint vector of the robot dataset (all frames, train and val)."""
        return torch.from_numpy(self.robot.joint_bank)

    @property
    def bank_groups(self) -> torch.Tensor:
        """The episode of each bank vector (the bank is a set of trajectories)."""
        return torch.from_numpy(self.robot.labels["episode"].astype(np.int64))

    def _robot(self, i: int, rng: np.random.Generator) -> tuple[torch.Tensor, torch.Tensor | None]:
        if self.robot is None:
            return self.preprocess(self.robot_folder.frame(i), rng, self.cfg.data.flip_robot), None
        img = self.preprocess(self.robot.rgb(i), rng, flip=False)  # never flip joint-labelled frames
        return img, torch.from_numpy(self.robot.labels["joints_norm"][i].astype(np.float32))

    def _views(self, frame: np.ndarray, rng: np.random.Generator | None, flip: bool, source: str,
               out: dict[str, list], key: str, depth: np.ndarray | None = None) -> None:
        """`frame` preprocessed into out[key], and its silhouette (with `depth`, where J_E reads it) with the same
        draw into out[key + '_enc'] when J_E reads silhouettes."""
        state = rng.bit_generator.state if rng is not None else None
        out[key].append(self.preprocess(frame, rng, flip))
        if self.silhouette is not None:
            if rng is not None:
                rng.bit_generator.state = state
            out[key + "_enc"].append(self.preprocess(self.silhouette(frame, source, depth), rng, flip))

    def label_frame(self, i: int, rng: np.random.Generator, as_person: bool | None = None) -> torch.Tensor:
        """Robot frame `i` as J_E's label term reads it, preprocessed: its silhouette (or its colours), drawn as the
        person by the prior (translation/person_prior.py) when `as_person`, or, when None, in a share
        loss.robot_label_person of draws from `rng`. The batch's shape augmentation comes after, in `batch`."""
        rgb = self.robot.rgb(i)
        depth = self.robot.depth(i) if self.depth else None
        frame = self.silhouette(rgb, f"robot frame {i}", depth) if self.silhouette is not None else rgb
        if as_person is None:
            as_person = self.person is not None and rng.random() < self.cfg.loss.robot_label_person
        if as_person:
            if self.person is None:
                raise ValueError("label_frame: this data has no person prior (loss.robot_label_person is 0)")
            mask = self.robot.mask(i) if self.robot.load_masks else None
            frame = self.person.frame(frame, mask, self._tcp[i], rng)
        return self.preprocess(frame, rng, flip=False)

    def batch(self, step: int, size: int | None = None) -> dict[str, torch.Tensor]:
        size = size or self.cfg.optim.batch_size
        rng = np.random.default_rng([self.cfg.runtime.seed, self.rank, step])
        out: dict[str, list] = {k: [] for k in ("robot", "joints", "human", "human_next", "human_enc",
                                                "human_next_enc", "label_robot", "label_joints", "pair_robot",
                                                "pair_joints")}
        for i in rng.choice(self.robot_train, size):
            img, j = self._robot(int(i), rng)
            out["robot"].append(img)
            if j is not None:
                out["joints"].append(j)
        flip = self.cfg.data.flip_human
        for k in (rng.integers(len(self.pairs), size=size) if self.pairs else []):
            s, t = self.pairs[k]
            seq = self.human[s]
            # One draw for both frames of a pair: the same crop and flip, so L_seq compares like with like.
            state = rng.bit_generator.state
            self._views(seq.frame(t), rng, flip, f"{seq.name} frame {t}", out, "human", self._seq_depth(seq, t))
            rng.bit_generator.state = state
            t_next = min(t + 1, len(seq) - 1)
            self._views(seq.frame(t_next), rng, flip, f"{seq.name} frame {t_next}", out, "human_next",
                        self._seq_depth(seq, t_next))
        renderer = self.cfg.model.renderer  # the renderer stage trains G alone: no labels for J_E
        if self.cfg.model.mode == "joint" and self.cfg.loss.lambda_robot_label > 0 and not renderer:
            for i in rng.choice(self.robot_train, self.cfg.loss.robot_label_batch):
                out["label_robot"].append(self.label_frame(int(i), rng))
                out["label_joints"].append(torch.from_numpy(self.robot.labels["joints_norm"][i].astype(np.float32)))
        if self.cfg.model.mode == "joint" and (self.cfg.loss.lambda_robot_pair > 0 or renderer):
            for i in rng.choice(self.robot_train, self.cfg.loss.robot_pair_batch):
                img, j = self._robot(int(i), rng)
                out["pair_robot"].append(img)
                out["pair_joints"].append(j)
        batch = {k: torch.stack(v) for k, v in out.items() if v}
        if self.silhouette is not None and "label_robot" in batch:
            batch["label_robot"] = silhouette_augment(batch["label_robot"], self.cfg.loss.robot_label_augment, rng)
        return batch

    def held_out_pairs(self, count: int = 64) -> dict[str, torch.Tensor] | None:
        """joint mode's monitor: `count` consecutive-frame pairs spread over the test-split demos of a demos
        dataset, with their reference joints (ground truth, read for this monitor only; training never sees it).
        None when `data.human` is not a demos dataset with test demos."""

        root = Path(self.cfg.data.human)
        if self.cfg.model.mode != "joint" or not (root / fmt.MANIFEST).is_file():
            return None
        seqs = [s for s in open_sequences(root, split="test", random_frames=False) if len(s) > 1]
        if not seqs:
            return None
        pairs = [(s, t) for s in seqs for t in range(len(s) - 1)]
        pick = np.linspace(0, len(pairs) - 1, min(count, len(pairs))).round().astype(int)
        out: dict[str, list] = {"human": [], "human_next": [], "human_enc": [], "human_next_enc": [], "reference": []}
        truths = {}
        for k in pick:
            seq, t = pairs[k]
            if self.depth and seq.depth_source is None:
                return None  # test demos rendered without depth: no monitor for a J_E that reads depth
            self._views(seq.frame(t), None, False, f"{seq.name} frame {t}", out, "human", self._seq_depth(seq, t))
            self._views(seq.frame(t + 1), None, False, f"{seq.name} frame {t + 1}", out, "human_next",
                        self._seq_depth(seq, t + 1))
            if seq.name not in truths:
                truths[seq.name] = load_truth(root, seq.name)["robot_joints_norm"]
            out["reference"].append(torch.as_tensor(truths[seq.name][t], dtype=torch.float32))
        return {k: torch.stack(v) for k, v in out.items() if v}

    def validation_batches(self, count: int, size: int) -> list[dict[str, torch.Tensor]]:
        """Held-out robot frames (joint_decoder), centre-cropped, unflipped: fixed across the run."""
        batches = []
        idx = self.robot_val[: count * size]
        for start in range(0, len(idx), size):
            items = [self._robot(int(i), None) for i in idx[start:start + size]]
            batches.append({"robot": torch.stack([a for a, _ in items]), "joints": torch.stack([b for _, b in items])})
        return batches
