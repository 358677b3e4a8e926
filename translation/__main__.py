"""Commands on translation checkpoints.

    python -m translation join --renderer RUN_G/checkpoints/final.pt --joint-run JOINT/checkpoints/final.pt \
        [--joint-decoder J_D/checkpoints/final.pt] --out MODEL.pt

`join`: the joint route's model from a renderer stage trained alone (configs/quick_renderer.yaml with no
model.renderer_of: its G learnt beside the joint run, reading nothing of it) and the finished joint run: the stage's
G with every other network the joint run's, the checkpoint the stage writes when it starts from the joint run.
A joint run of J_E alone trained without J_D (no model.joint_decoder) takes the pre-trained J_D from
`--joint-decoder`. `make demo` trains the three in its two lanes at once (J_E and G in one, J_D in the other) and
joins them.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from h2r.checkpoints import CheckpointError
from h2r.datasets.format import DatasetFormatError, check_output_file
from h2r.translation.renderer_stage import join

from h2r import typed_config


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m translation", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="command", required=True)
    jn = sub.add_parser("join", help="a renderer stage trained alone + its joint run -> the route's model")
    jn.add_argument("--renderer", type=Path, required=True, help="the renderer stage's finished checkpoint")
    jn.add_argument("--joint-run", type=Path, required=True, help="the joint run's finished checkpoint")
    jn.add_argument("--joint-decoder", type=Path, default=None,
                    help="the pre-trained J_D, for a joint run of J_E alone trained without one (checked against "
                         "the joint run's own J_D where it has one)")
    jn.add_argument("--out", type=Path, required=True, help="the checkpoint to write")
    args = p.parse_args(argv)
    try:
        check_output_file(args.out, "--out")
        path = join(args.renderer, args.joint_run, args.out, args.joint_decoder)
    except (CheckpointError, DatasetFormatError, typed_config.ConfigError, OSError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
