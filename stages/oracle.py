"""Stage oracle: replay every demo's ground-truth keyposes through the eval executor.

It measures the executor, not a policy: each task must reach >= 95% success.
The oracle runs each demo on the demo's own seed, with a keypose budget of
max(`eval.max_keyposes`, keyposes in that demo): a few demos need more keyposes than
the policies' limit (pull_cube_tool's tool-pulling demos), and cutting their replay
short would measure the limit, not the executor.  Reads params `eval.max_keyposes`,
`eval.workers` and `eval.backend` (untracked: they change no result), `tasks`, `profile`, `keyposes.image_size`; data/demos and data/keyposes.
Writes runs/oracle/ (episodes.csv, metrics.json, config.json) and runs/timing/oracle.csv.
"""

from hypertasr import stage


def main() -> None:
    args = stage.parser(__doc__).parse_args()
    params = stage.load(args)
    with stage.timed("oracle"):
        # Imported once params are checked: bad input exits 2 before torch or the simulator loads.
        from hypertasr.pipeline.oracle import run_oracle

        run_oracle(params, "runs/oracle", "runs/timing/oracle.csv")


if __name__ == "__main__":
    stage.run(main)
