#!/bin/bash
# Issue 30 item 5: make demo's renders, trainings and report for a scene filmed from another camera (the look-at
# camera moved to the other side of the table, higher and narrower): both routes trained for it and scored on its own
# test demos; the report (with metrics.json) lands in $RUNS/report. About 45 minutes on 2 cores.
#     bash bench/other_camera.sh    (RUNS=runs/other DATA=data/other by default)
set -e
cd "$(dirname "$0")/.."
PY=.venv/bin/python
CAM="--camera.eye=[2.2,1.6,2.1] --camera.target=[0.5,0.0,0.9] --camera.fov_deg=50"
: "${RUNS:=runs/other}" "${DATA:=data/other}"
D=$DATA; R=$RUNS
s=$(date +%s); t() { echo "== $1: $(( $(date +%s) - s )) s"; }
$PY -m render robot --out $D/robot --frames 1200 --size 128 --workers 2 --seed 0 --motion.space=workspace --motion.episode_frames=20 $CAM --quiet; t robot
$PY -m render human-demos --out $D/human --demos 20 --random-frames 500 --size 128 --workers 2 --seed 0 $CAM --quiet; t human
$PY train.py --config configs/quick_joint_decoder.yaml --data.robot=$D/robot --out $R/jd --resume auto --quiet; t jd
$PY train.py --config configs/quick_joint.yaml --data.robot=$D/robot --data.human=$D/human --model.joint_decoder=$R/jd/checkpoints/final.pt --out $R/joint --resume auto --quiet; t joint
$PY -m render human-demos --out $D/pose_train --demos 150 --random-frames 8000 --reference=false --size 128 --workers 2 --seed 2 --config configs/render/pose_train.yaml $CAM --quiet; t pose_frames
$PY -m pose train --data $D/pose_train --out $R/estimator.pt --steps=1500 --quiet; t estimator
$PY -m render robot --out $D/judge --frames 4000 --size 128 --workers 2 --seed 1 --motion.space=workspace --motion.episode_frames=8 $CAM --quiet; t judge_frames
$PY evaluate.py judge --robot $D/judge --held-out $D/robot --workspace-crop --steps 3000 --out $R/judge.pt --quiet; t judge
$PY evaluate.py report --checkpoints $R/joint/checkpoints/final.pt --demos $D/human --judge $R/judge.pt --routes pose:synthetic:retarget --estimator-checkpoint $R/estimator.pt --out $R/report --quiet; t report
echo done
