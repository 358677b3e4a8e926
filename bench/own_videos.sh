#!/bin/bash
# Issue 30 item 5 as a user would do it, after bench/other_camera.sh: the robot rendered from a camera file
# (bench/other_camera.yaml, that script's camera in the look-at form), J_D, and the joint route trained on a folder of
# plain videos (the other-camera scene's 16 train demo videos, copied out with no ground truth or random-motion
# sequences beside them); then scored on that scene's test demos and its seed-1 demos. About 30 minutes on 2 cores.
#     bash bench/own_videos.sh    (DATA=data/other RUNS=runs/own_videos by default; the judge: runs/other/judge.pt)
set -e
cd "$(dirname "$0")/.."
PY=.venv/bin/python
: "${RUNS:=runs/own_videos}" "${DATA:=data/other}"
s=$(date +%s); t() { echo "== $1: $(( $(date +%s) - s )) s"; }
mkdir -p $RUNS/videos
$PY -c "
import json, shutil, sys
root = sys.argv[1]
for d in json.load(open(f'{root}/human/dataset.json'))['splits']['train']:
    shutil.copy(f'{root}/human/demos/{d}/video.mp4', f'{sys.argv[2]}/{d}.mp4')" $DATA $RUNS/videos
$PY -m render robot --out $RUNS/robot --frames 1200 --size 128 --workers 2 --seed 0 --motion.space=workspace --motion.episode_frames=20 --camera bench/other_camera.yaml --quiet; t robot
$PY train.py --config configs/quick_joint_decoder.yaml --data.robot=$RUNS/robot --out $RUNS/jd --resume auto --quiet; t jd
$PY train.py --config configs/quick_joint.yaml --data.robot=$RUNS/robot --data.human=$RUNS/videos --model.joint_decoder=$RUNS/jd/checkpoints/final.pt --out $RUNS/joint --resume auto --quiet; t joint
$PY evaluate.py report --checkpoints own_videos=$RUNS/joint/checkpoints/final.pt --demos $DATA/human --judge runs/other/judge.pt --out $RUNS/report --quiet; t report
$PY evaluate.py report --checkpoints own_videos=$RUNS/joint/checkpoints/final.pt --demos $DATA/demos_seed1 --split all --judge runs/other/judge.pt --out $RUNS/report_seed1 --quiet; t report_seed1
echo done
