"""Stage keyposes@<task> (and val_keyposes@<task>): keyframes, front-camera RGB-D and next-keypose
samples of one task.

Reads params `keyposes` and `profile` and data/demos/<task>/ (`--split val`: data/val/demos/<task>/);
writes data/keyposes/<task>/ (data/val/keyposes/<task>/): one .npy per sample field, plus meta.json.
"""

from hypertasr import stage


def main() -> None:
    p = stage.parser(__doc__)
    p.add_argument("--task", required=True, help="suite task name (see `tasks` in params)")
    p.add_argument("--split", choices=("train", "val"), default="train",
                   help="train: the training demos; val: the held-out validation demos (default: train)")
    p.add_argument("--demos", default=None, help="demos folder (default: data/demos/<task>, or data/val/demos/<task>)")
    p.add_argument("--out", default=None,
                   help="output folder (default: data/keyposes/<task>, or data/val/keyposes/<task>); the timing "
                        "record then goes beside it (<out>.timing/), not into the pipeline's runs/timing/stages/")
    args = p.parse_args()
    params = stage.load(args, task=args.task)
    # An --out run is not the pipeline's stage: its timing must not overwrite the DVC-tracked record.
    timing_root = stage.STAGE_TIMING_ROOT if args.out is None else f"{args.out.rstrip('/')}.timing"
    with stage.timed(f"{'val_' if args.split == 'val' else ''}keyposes@{args.task}", timing_root):
        # Imported once params are checked: bad input exits 2 before torch or the simulator loads.
        from hypertasr.pipeline.keyposes import run_keyposes

        root = "data" if args.split == "train" else "data/val"
        run_keyposes(params, args.task, args.demos or f"{root}/demos/{args.task}",
                     args.out or f"{root}/keyposes/{args.task}")


if __name__ == "__main__":
    stage.run(main)
