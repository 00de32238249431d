"""``python -m casefile show CASE`` | ``methods CASE`` | ``name CASE`` | ``keys``.

- ``show CASE``: the resolved case as TOML, every default written out, the [dca] lengths in mm and
  (comments) in module units (``make show case=NAME``);
- ``methods CASE``: the case's ``conjugate.methods``, space-separated (the Makefile's FEA target);
- ``name CASE``: the case's ``name`` (its results go to ``results/<name>/``; the Makefile's, for a
  case file kept anywhere); only the file and its name are checked;
- ``keys``: the case-key reference of ``docs/case_keys.md``.

A bad case prints its message and exits with status 2.
"""
from __future__ import annotations

import argparse


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m casefile", description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    for name in ("show", "methods", "name"):
        sub.add_parser(name).add_argument("case", help="case file (TOML)")
    sub.add_parser("keys")
    args = ap.parse_args(argv)
    if args.cmd == "keys":
        from .keys import reference

        print(reference(), end="")
        return 0
    from .cli import case_or_exit, exit_on_case_error

    if args.cmd == "name":
        from .load import case_name

        with exit_on_case_error():
            print(case_name(args.case))
        return 0
    case = case_or_exit(args.case)
    if args.cmd == "show":
        from .write import show_text

        print(show_text(case), end="")
    else:
        print(" ".join(case.conjugate.methods))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
