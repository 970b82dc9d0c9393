"""Stage demos@<task>: record demonstrations of one task by motion planning.

Reads params `demos` and `profile`; writes data/demos/<task>/ (ManiSkill
trajectory .h5 + .json with env states, and episodes.json metadata).
"""

from hypertasr import stage


def main() -> None:
    p = stage.parser(__doc__)
    p.add_argument("--task", required=True, help="suite task name (see `tasks` in params)")
    p.add_argument("--out", default=None, help="output folder (default: data/demos/<task>)")
    args = p.parse_args()
    params = stage.load(args, task=args.task)
    # Imported once params are checked: bad input exits 2 before torch or the simulator loads.
    from hypertasr.pipeline.demos import run_demos

    run_demos(params, args.task, args.out or f"data/demos/{args.task}")


if __name__ == "__main__":
    stage.run(main)
