"""Stage keyposes@<task>: keyframes, front-camera RGB-D and next-keypose samples of one task.

Reads params `keyposes` and `profile` and data/demos/<task>/; writes
data/keyposes/<task>/ (one .npy per sample field, plus meta.json).
"""

from hypertasr import stage


def main() -> None:
    p = stage.parser(__doc__)
    p.add_argument("--task", required=True, help="suite task name (see `tasks` in params)")
    p.add_argument("--demos", default=None, help="demos folder (default: data/demos/<task>)")
    p.add_argument("--out", default=None, help="output folder (default: data/keyposes/<task>)")
    args = p.parse_args()
    params = stage.load(args, task=args.task)
    # Imported once params are checked: bad input exits 2 before torch or the simulator loads.
    from hypertasr.pipeline.keyposes import run_keyposes

    run_keyposes(params, args.task, args.demos or f"data/demos/{args.task}", args.out or f"data/keyposes/{args.task}")


if __name__ == "__main__":
    stage.run(main)
