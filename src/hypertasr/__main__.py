"""`python -m hypertasr {doctor, profile NAME, validate, demo-diff A B, push [TARGET ...]}`."""

from __future__ import annotations

import argparse
import sys

from hypertasr.errors import InputError


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="hypertasr", description=__doc__)
    sub = p.add_subparsers(dest="cmd", required=True)
    sub.add_parser("doctor", help="print versions and render one RGB-D frame")
    pp = sub.add_parser("profile", help="write params.yaml from a profile (default, toy, paper)")
    pp.add_argument("name")
    pv = sub.add_parser("validate", help="validate a params file")
    pv.add_argument("path", nargs="?", default="params.yaml")
    pd = sub.add_parser("demo-diff", help="first step at which two demo folders' env states differ")
    pd.add_argument("a", help="a data/demos/<task> folder")
    pd.add_argument("b", help="another one, of the same task and params")
    pu = sub.add_parser("push", help="dvc push --run-cache, plus the outputs of every run-cache "
                        "entry, so that another clone can restore each one (docs/cluster.md)")
    pu.add_argument("targets", nargs="*", help="stages whose outputs (and upstream's) to push; "
                    "default: every output dvc.lock names")
    pu.add_argument("-r", "--remote", help="a remote's name (default: the default remote)")
    pu.add_argument("-j", "--jobs", type=int, help="parallel transfers (DVC's default if unset)")
    args = p.parse_args(argv)
    # Each subcommand imports only what it needs (start-up time: `validate` starts no simulator).
    try:
        if args.cmd == "doctor":
            from hypertasr.doctor import doctor

            return doctor()
        if args.cmd == "demo-diff":
            from hypertasr.data.demo_diff import main as demo_diff

            return demo_diff(args.a, args.b)
        if args.cmd == "push":
            from dvc.exceptions import DvcException

            from hypertasr.runcache import push

            try:
                r = push(".", args.targets, args.remote, args.jobs)
            except DvcException as exc:  # not a DVC project, no remote, an unknown stage, ...
                print(f"error: {exc}", file=sys.stderr)
                return 2
            print(f"pushed {r.entries} run-cache entries; {r.objects} objects of their outputs were "
                  f"not on the remote yet; dropped {len(r.dropped)} whose outputs are gone locally")
            return 0
        from hypertasr.config import Params, from_dict, load_params
        from hypertasr.profiles import resolve_profile, write_params
        from hypertasr.stage import check_registries

        if args.cmd == "profile":
            check_registries(from_dict(Params, resolve_profile(args.name)))
            print(f"wrote {write_params(args.name)} (profile {args.name})")
        else:
            load_params(args.path, check_names=check_registries)
            print(f"{args.path}: ok")
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
