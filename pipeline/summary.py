"""The one-screen summary printed at the end of ``make case=…``."""
from __future__ import annotations

import json
from pathlib import Path

from casefile.cli import case_or_exit, stage_parser


def _f(v) -> str:
    if v is None:
        return "–"
    return f"{v:.4g}" if isinstance(v, float) else str(v)


def render(results: Path, case) -> str:
    base = results / case.name
    cmp_path = base / "comparison.json"
    if not cmp_path.is_file():
        return f"{case.name}: no comparison.json yet (run the pipeline first)"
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


def main(argv=None) -> int:
    args = stage_parser("python -m pipeline.summary").parse_args(argv)
    case = case_or_exit(args.case)
    print(render(Path(args.out), case))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
