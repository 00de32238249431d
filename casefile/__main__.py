"""``python -m casefile show CASE`` | ``methods CASE`` | ``keys``.

- ``show CASE``: the resolved case as TOML, every default written out (``make show case=NAME``);
- ``methods CASE``: the case's ``conjugate.methods``, space-separated (the Makefile's FEA target);
- ``keys``: the case-key reference of ``docs/case_keys.md``.

A bad case prints its message and exits with status 2.
"""
from __future__ import annotations

import argparse


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m casefile", description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    for name in ("show", "methods"):
        sub.add_parser(name).add_argument("case", help="case file (TOML)")
    sub.add_parser("keys")
    args = ap.parse_args(argv)
    if args.cmd == "keys":
        from .keys import reference

        print(reference(), end="")
        return 0
    from .cli import case_or_exit
    from .write import to_toml

    case = case_or_exit(args.case)
    print(to_toml(case) if args.cmd == "show" else " ".join(case.conjugate.methods), end="" if args.cmd == "show"
          else "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
