"""Stage demos@<task> (and val_demos@<task>): record demonstrations of one task by motion planning.

Reads params `demos` and `profile` (with `--split val`, also `val`: the held-out validation demos,
on their own seeds); writes data/demos/<task>/ (data/val/demos/<task>/): ManiSkill trajectory
.h5 + .json with env states, and episodes.json metadata.
"""

from hypertasr import stage


def main() -> None:
    p = stage.parser(__doc__)
    p.add_argument("--task", required=True, help="suite task name (see `tasks` in params)")
    p.add_argument("--split", choices=("train", "val"), default="train",
                   help="train: the training demos; val: the held-out validation demos (default: train)")
    p.add_argument("--out", default=None,
                   help="output folder (default: data/demos/<task>, or data/val/demos/<task>); the timing "
                        "record then goes beside it (<out>.timing/), not into the pipeline's runs/timing/stages/")
    args = p.parse_args()
    params = stage.load(args, task=args.task)
    # An --out run is not the pipeline's stage: its timing must not overwrite the DVC-tracked record.
    timing_root = stage.STAGE_TIMING_ROOT if args.out is None else f"{args.out.rstrip('/')}.timing"
    with stage.timed(f"{'val_' if args.split == 'val' else ''}demos@{args.task}", timing_root):
        # Imported once params are checked: bad input exits 2 before torch or the simulator loads.
        from hypertasr.pipeline.demos import run_demos

        root = "data/demos" if args.split == "train" else "data/val/demos"
        run_demos(params, args.task, args.out or f"{root}/{args.task}", args.split)


if __name__ == "__main__":
    stage.run(main)
