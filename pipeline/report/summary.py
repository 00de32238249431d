"""The one-screen summary printed at the end of ``make case=…``."""
from __future__ import annotations

import json
import sys
from pathlib import Path

from casefile.cli import case_or_exit, stage_parser


def _f(v) -> str:
    if v is None:
        return "–"
    return f"{v:.4g}" if isinstance(v, float) else str(v)


def render(results: Path, case) -> str | None:
    """The summary of ``results/<case>/comparison.json``; None if it is missing (see :func:`main`)."""
    base = results / case.name
    cmp_path = base / "comparison.json"
    if not cmp_path.is_file():
        return None
    cmp = json.loads(cmp_path.read_text())
    w = max(len(r["label"]) for r in cmp["rows"])
    out = [f"== {case.name}: approximate vs precise design  (case hash {cmp['provenance']['case_hash']})",
           f"{'':{w}}  {'approximate':>12}  {'precise':>12}  {'paper a/p':>16}"]
    for r in cmp["rows"]:
        paper = (f"{_f(r['paper_approximate'])}/{_f(r['paper_precise'])}"
                 if r["paper_approximate"] is not None else "")
        out.append(f"{r['label']:{w}}  {_f(r['approximate']):>12}  {_f(r['precise']):>12}  {paper:>16}")
    out.append("")
    out.append(f"outputs: {base}/comparison.md, comparison.png; per design: "
               f"{base}/{{approximate,precise}}/ (conjugate.json, cs_profile.json, backlash.json, "
               f"mesh/, fea/summary.json, fea/*.vtu)")
    return "\n".join(out)


def make_case_arg(path: str, name: str) -> str:
    """What ``make case=…`` takes for a case file: its name for the repository's ``cases/<name>.toml``,
    else the path."""
    cases = Path(__file__).resolve().parents[2] / "cases"
    return name if Path(path).resolve() == cases / f"{name}.toml" else path


def main(argv=None) -> int:
    args = stage_parser("python -m pipeline.report.summary").parse_args(argv)
    case = case_or_exit(args.case)
    text = render(Path(args.out), case)
    if text is None:
        from casefile.cli import missing_input

        print(f"error: {missing_input(Path(args.out) / case.name / 'comparison.json', 'compare')}; run the "
              f"whole pipeline first (make case={make_case_arg(args.case, case.name)})",
              file=sys.stderr)
        return 2
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
