"""evaluate.py report end to end: two real (tiny) models on rendered demos, opened in headless Chromium."""

import csv
import json
import time
from pathlib import Path

import numpy as np
import pytest
import torch
from h2r.datasets.sequences import open_sequences
from h2r.datasets.video import write_video
from h2r.evaluation.judge import Judge, train_judge

import evaluate

CHROMIUM, DRIVER = Path("/usr/bin/chromium"), Path("/usr/bin/chromedriver")


@pytest.fixture(scope="module")
def judge_path(tmp_path_factory, tiny_dataset):
    judge = train_judge(tiny_dataset, steps=4, batch=8, progress=False)
    return judge.save(tmp_path_factory.mktemp("judge") / "judge.pt")


def report(*argv):
    return evaluate.main(["report", *map(str, argv), "--quiet"])


def open_in_chromium(index: Path) -> dict:
    """Load the page from disk in a real headless Chromium; what it shows of its images and videos."""
    assert CHROMIUM.is_file() and DRIVER.is_file(), \
        "Chromium is not installed: the set-up (make test) installs Debian's chromium and chromium-driver"
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    opts = webdriver.ChromeOptions()
    for a in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage"):
        opts.add_argument(a)
    opts.binary_location = str(CHROMIUM)
    driver = webdriver.Chrome(service=Service(str(DRIVER)), options=opts)
    try:
        driver.get(index.resolve().as_uri())
        deadline = time.time() + 30
        state = {}
        while time.time() < deadline:
            state = driver.execute_script("""
                return {images: [...document.images].map(i => [i.getAttribute('src'), i.complete, i.naturalWidth]),
                        videos: [...document.querySelectorAll('video')].map(v =>
                            [v.getAttribute('src'), v.readyState, v.error ? v.error.code : null, v.videoWidth]),
                        tables: document.querySelectorAll('table').length,
                        title: document.title};""")
            if all(v[1] >= 2 or v[2] is not None for v in state["videos"]) and all(i[1] for i in state["images"]):
                break
            time.sleep(0.3)
        return state
    finally:
        driver.quit()


def test_report_compares_a_joint_model_and_cyclegan_and_renders_in_chromium(
        tiny_joint, tiny_cyclegan, tiny_demos, judge_path, tmp_path):
    out = tmp_path / "report"
    assert report("--checkpoints", f"joint={tiny_joint}", f"cyclegan={tiny_cyclegan}", "--demos", tiny_demos,
                  "--out", out, "--judge", judge_path) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    joint, cg = metrics["models"]
    assert (joint["name"], cg["name"]) == ("joint", "cyclegan")
    for key in ("ee_error_cm", "ee_error_cm_p90", "joint_rmse_rad", "within_limits", "clear_of_table",
                "mean_abs_jerk_rad_s3", "l_real_distance", "ssim_G", "psnr_G", "l1_mask_G", "iou_G", "iou_J",
                "consistency_iou", "consistency_judge_iou", "judge_joint_rmse_rad", "judge_ee_error_cm", "kid",
                "flicker_G", "flicker_J", "flicker_render", "judge_to_trajectory_cm_median",
                "judge_render_to_trajectory_cm_median"):
        assert joint["metrics"][key] is not None and np.isfinite(joint["metrics"][key]), key
    # CycleGAN is scored on every image and judge metric; what needs a joint branch says why it is absent.
    for key in ("ssim_G", "iou_G", "consistency_judge_iou", "judge_ee_error_cm", "kid", "flicker_G"):
        assert cg["metrics"][key] is not None, key
    assert "ee_error_cm" not in cg["metrics"] and "no joint branch" in cg["absent"]["trajectory"]
    assert 0 <= joint["metrics"]["within_limits"] <= 1 and joint["metrics"]["ee_error_cm"] > 0
    test_frames = sum(len(s) for s in open_sequences(tiny_demos, split="test", random_frames=False))
    assert joint["metrics"]["frames"] == test_frames
    # The silhouette method on perfect translations (at 32 px, where the arm is a few pixels wide) beats an
    # untrained model's noise by far.
    assert metrics["reference_renders"]["iou_G"] > 3 * max(joint["metrics"]["iou_G"], cg["metrics"]["iou_G"])
    with open(out / "metrics.csv", newline="") as f:
        rows = list(csv.reader(f))
    assert [r[0] for r in rows[1:]] == ["joint", "cyclegan", "reference renders"]
    page = open_in_chromium(out / "index.html")
    assert page["title"] == "Artifact evaluation" and page["tables"] >= 2
    assert len(page["images"]) >= 4 and len(page["videos"]) >= 2
    broken = [i for i in page["images"] if not (i[1] and i[2] > 0)]
    assert not broken, f"broken images: {broken}"
    bad = [v for v in page["videos"] if v[2] is not None or v[1] < 2 or v[3] == 0]
    assert not bad, f"videos that do not play: {bad}"
    # Each joint model's video says its demo's own IoU of G(x) and how far the judge reads G(x) from the trajectory.
    html = (out / "index.html").read_text()
    assert html.count("G(x) IoU ") >= 2 and "cm from the trajectory" in html
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_pose_routes_sit_beside_the_joint_model_on_the_same_metrics(tiny_joint, tiny_demos, tiny_estimator,
                                                                     judge_path, tmp_path):
    out = tmp_path / "report"
    assert report("--checkpoints", f"joint={tiny_joint}", "--routes", "pose:synthetic:retarget",
                  "mp=pose:mediapipe:retarget", "--estimator-checkpoint", tiny_estimator, "--demos", tiny_demos,
                  "--out", out, "--judge", judge_path, "--videos", "1") == 0
    metrics = json.loads((out / "metrics.json").read_text())
    joint, synthetic, mp = metrics["models"]
    assert (synthetic["name"], mp["name"]) == ("pose_synthetic_retarget", "mp")
    assert synthetic["route"]["estimator"] == "synthetic" and mp["route"]["estimator"] == "mediapipe"
    for key in ("ee_error_cm", "ee_error_cm_median", "joint_rmse_rad", "within_limits", "clear_of_table",
                "mean_abs_jerk_rad_s3", "ssim_render", "iou_render", "flicker_render", "person_found"):
        for m in (synthetic, mp):
            assert m["metrics"][key] is not None and np.isfinite(m["metrics"][key]), (m["name"], key)
        if key != "person_found":
            assert joint["metrics"][key] is not None, key  # the same metric for the joint route
    # MediaPipe finds the rendered person and its own error against the truth is reported.
    assert mp["metrics"]["person_found"] > 0.5 and mp["metrics"]["estimator_hand_2d_px_median"] > 0
    assert "draws no robot image" in synthetic["absent"]["judge_error"]
    assert (out / "grid_mp.png").is_file() and (out / "grid_pose_synthetic_retarget.png").is_file()
    assert "pose route" in (out / "index.html").read_text()


def test_videos_without_ground_truth_get_the_metrics_that_need_none(tiny_joint, tiny_demos, judge_path, tmp_path):
    videos = tmp_path / "videos"
    videos.mkdir()
    seq = open_sequences(tiny_demos, split="test", random_frames=False)[0]
    write_video(videos / "mine.mp4", [seq.frame(i) for i in range(len(seq))], fps=15)
    out = tmp_path / "report"
    assert report("--checkpoints", tiny_joint, "--demos", videos, "--out", out, "--judge", judge_path) == 0
    m = json.loads((out / "metrics.json").read_text())["models"][0]
    for key in ("within_limits", "mean_abs_dq_rad", "consistency_iou", "consistency_judge_iou", "kid", "flicker_G"):
        assert m["metrics"][key] is not None, key
    assert "ee_error_cm" not in m["metrics"] and "ssim_G" not in m["metrics"]
    assert "without ground truth" in m["absent"]["trajectory"] and "without ground truth" in m["absent"]["images"]
    assert "without ground truth" in (out / "index.html").read_text()


def test_a_one_frame_input_says_why_each_metric_is_missing(tiny_joint, tiny_demos, judge_path, tmp_path):
    """Issue 33 #10: a metric that needs more frames than the input has is None with its own reason in `absent`
    (and on the page), and metrics.csv leaves its cell empty rather than writing nan."""
    import cv2

    clip = tmp_path / "frames" / "clip"
    clip.mkdir(parents=True)
    seq = open_sequences(tiny_demos, split="test", random_frames=False)[0]
    cv2.imwrite(str(clip / "000000.png"), seq.frame(0)[:, :, ::-1])
    out = tmp_path / "report"
    assert report("--checkpoints", tiny_joint, "--demos", clip.parent, "--out", out, "--judge", judge_path) == 0
    m = json.loads((out / "metrics.json").read_text())["models"][0]
    missing = [k for k, v in m["metrics"].items() if v is None]
    assert {"flicker_G", "mean_abs_dq_rad", "mean_abs_jerk_rad_s3", "kid"} <= set(missing)
    assert "a demo of at least 4 frames, the longest has 1" in m["absent"]["mean_abs_jerk_rad_s3"]
    assert "at least 2 frames, the demos have 1" in m["absent"]["kid"]
    assert all(k in m["absent"] for k in missing), [k for k in missing if k not in m["absent"]]
    assert "nan" not in (out / "metrics.csv").read_text()
    assert "the longest has 1" in (out / "index.html").read_text()


def test_a_silhouette_model_is_reported_against_each_demos_median_scene(
        tiny_silhouette_joint, tiny_joint, tiny_demos, judge_path, tmp_path, capsys):
    """--background median: the silhouette J_E reads each demo against the median of its own frames, as
    `convert.py --background median` does; the report says so. A model whose J_E reads frames is scored as it is,
    with a note; with no silhouette model, or demos too short for a median, nothing is written."""
    from h2r.conversion.inference import Translator
    from h2r.datasets.transforms import MEDIAN_MIN_FRAMES, median_background
    from h2r.evaluation.artifacts import load_demos

    demos, _ = load_demos(tiny_demos, "test")
    assert all(len(d.frames) >= MEDIAN_MIN_FRAMES for d in demos)
    plain, median = tmp_path / "plain", tmp_path / "median"
    assert report("--checkpoints", f"sil={tiny_silhouette_joint}", "--demos", tiny_demos, "--out", plain, "--judge",
                  judge_path, "--videos", "0") == 0
    assert report("--checkpoints", f"sil={tiny_silhouette_joint}", f"rgb={tiny_joint}", "--demos", tiny_demos,
                  "--out", median, "--judge", judge_path, "--videos", "0", "--background", "median") == 0
    (p_sil,), (m_sil, m_rgb) = (json.loads((f / "metrics.json").read_text())["models"] for f in (plain, median))
    assert p_sil["empty_scene"] == "the checkpoint's render"
    assert m_sil["empty_scene"] == "the median of each demo's frames" and m_rgb["empty_scene"] is None
    # The report's trajectory is J_E's reading against each demo's median, not against the stored render.
    model = Translator.load(tiny_silhouette_joint, device="cpu")
    stored = np.concatenate([model.infer(d.frames, images=False)["joints"] for d in demos])
    own = []
    for d in demos:
        model.use_background(median_background(iter(d.frames), len(d.frames)))
        own.append(model.infer(d.frames, images=False)["joints"])
    assert not np.allclose(stored, np.concatenate(own), atol=1e-4)
    assert m_sil["metrics"]["ee_error_cm"] != p_sil["metrics"]["ee_error_cm"]
    page = (median / "index.html").read_text()
    assert "the median of each demo&#x27;s frames" in page or "the median of each demo's frames" in page
    assert "does not apply to rgb" in page
    # Refused, nothing written: no model that reads silhouettes; demos too short to estimate a scene from.
    assert report("--checkpoints", tiny_joint, "--demos", tiny_demos, "--out", tmp_path / "r1", "--judge",
                  judge_path, "--background", "median") == 2
    assert "reads silhouettes" in capsys.readouterr().err
    assert report("--checkpoints", tiny_silhouette_joint, "--demos", tiny_demos, "--out", tmp_path / "r2", "--judge",
                  judge_path, "--background", "median", "--max-frames", str(MEDIAN_MIN_FRAMES - 1)) == 2
    assert f"needs at least {MEDIAN_MIN_FRAMES}" in capsys.readouterr().err
    assert not (tmp_path / "r1").exists() and not (tmp_path / "r2").exists()


def test_bad_inputs_are_refused_before_a_report_is_written(tiny_joint, tiny_demos, judge_path, tmp_path, capsys):
    ckpt = torch.load(tiny_joint, weights_only=True)
    ckpt["robot"] = "ur5"
    other = tmp_path / "ur5.pt"
    torch.save(ckpt, other)
    out = tmp_path / "report"
    assert report("--checkpoints", tiny_joint, other, "--demos", tiny_demos, "--out", out, "--judge",
                  judge_path) == 2
    err = capsys.readouterr().err
    assert "one report compares models of one robot" in err and "ur5" in err
    empty = tmp_path / "empty"
    empty.mkdir()
    assert report("--checkpoints", tiny_joint, "--demos", empty, "--out", out, "--judge", judge_path) == 2
    assert "empty" in capsys.readouterr().err
    # A report that already exists is kept when a new one fails.
    (out).mkdir()
    (out / "index.html").write_text("the earlier report")
    assert report("--checkpoints", tiny_joint, "--demos", tmp_path / "missing", "--out", out) == 2
    assert (out / "index.html").read_text() == "the earlier report"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["empty", "report", "ur5.pt"]


def test_judge_round_trip(tiny_dataset, judge_path):
    judge = Judge.load(judge_path)
    images = np.zeros((3, 40, 40, 3), np.uint8)
    q, feats = judge.read(images)
    assert q.shape == (3, 6) and feats.shape[0] == 3
    lo, hi = np.array(judge.lower), np.array(judge.upper)
    assert np.all((q >= lo) & (q <= hi))
    assert "held_out_joint_rmse_rad" in judge.info


def test_a_workspace_crop_model_trains_converts_and_is_reported(tmp_path, tiny_dataset, tiny_demos, judge_path):
    """data.workspace_crop: J_D and the joint run cut the same box, the checkpoint records it, conversion cuts it
    again, and the report puts its images back into full frames; a J_D of the other view is refused."""
    from h2r.conversion.inference import Translator
    from h2r.translation import checkpoint as ckpt_io
    from h2r.translation.trainer import Trainer

    from tests.conftest import tiny_train_config

    crop = {"data": {"robot": str(tiny_dataset), "human": str(tiny_demos), "load_size": 32, "crop_size": 32,
                     "workspace_crop": True}}
    decoder = Trainer(tiny_train_config(tiny_dataset, mode="joint_decoder", **crop), tmp_path / "jd").run()
    box = ckpt_io.load(decoder)["preprocess"]["box"]
    assert len(box) == 3 and 0 < box[2] < 1
    joint = Trainer(tiny_train_config(tiny_dataset, tiny_demos, "joint", model={"joint_decoder": str(decoder)},
                                      **crop), tmp_path / "joint").run()
    model = Translator.load(joint)
    assert model.preprocess.box == tuple(box)
    frame = np.zeros((64, 64, 3), np.uint8)
    frame[int(box[0] * 64) - 1:, int(box[1] * 64) - 1:] = 255  # white from the box corner on: the cut sees only white
    assert float(model.preprocess(frame).min()) == 1.0
    out = tmp_path / "report"
    assert report("--checkpoints", joint, "--demos", tiny_demos, "--out", out, "--judge", judge_path) == 0
    m = json.loads((out / "metrics.json").read_text())["models"][0]["metrics"]
    assert np.isfinite(m["ee_error_cm_median"]) and np.isfinite(m["ssim_G"])
    with pytest.raises(ckpt_io.CheckpointError, match="data.workspace_crop must match"):
        plain_decoder = Trainer(tiny_train_config(tiny_dataset, mode="joint_decoder"), tmp_path / "jd2").run()
        Trainer(tiny_train_config(tiny_dataset, tiny_demos, "joint", model={"joint_decoder": str(plain_decoder)},
                                  **crop), tmp_path / "joint2")


def test_reader_options_train_and_round_trip(tmp_path, tiny_dataset, tiny_demos):
    """The reader R's options (bench/joint_ceiling.py) on tiny data: workspace box, silhouettes against the empty
    scene, shape augmentation, the TCP-space loss and DANN against person frames; the box and background survive a
    save and load, and the loaded judge reads what the trained one reads."""
    from h2r.datasets.format import dataset_scene
    from h2r.datasets.robot_frames import RobotFrames
    from h2r.datasets.transforms import Silhouette
    from h2r.robot.joint_space import JointSpace
    from h2r.robot.kinematics_torch import TcpKinematics
    from h2r.sim.camera import workspace_crop
    from h2r.sim.stage import RobotStage

    scene, _ = dataset_scene(tiny_dataset)
    with RobotStage(scene) as stage:
        empty, base, offset = stage.render_empty(), stage.base_pose(), stage.tcp_offset
        space = JointSpace.from_limits(stage.names, list(zip(*stage.task_limits, strict=True)))
    frames = RobotFrames(tiny_dataset, load_masks=False)
    robot = np.stack([frames.rgb(i) for i in range(4)])
    sil = Silhouette(empty)(robot[0])
    assert sil.dtype == np.uint8 and set(np.unique(sil)) <= {0, 255} and sil.any()  # the robot stands out
    assert not Silhouette(empty)(empty).any()
    person = np.stack([seq.frame(0) for seq in open_sequences(tiny_demos, split="train", random_frames=False)])
    box = workspace_crop(scene)
    judge = train_judge(tiny_dataset, steps=3, batch=4, progress=False, box=box, background=empty,
                        shape_augment=2, tcp=TcpKinematics(space, base, offset), tcp_weight=1.0,
                        domain_images=person, dann_weight=0.3)
    assert judge.info["dann_weight"] == 0.3 and judge.box == box
    loaded = Judge.load(judge.save(tmp_path / "r.pt"))
    assert loaded.box == box and np.array_equal(loaded.background, empty)
    assert np.allclose(loaded.read(robot)[0], judge.read(robot)[0])
