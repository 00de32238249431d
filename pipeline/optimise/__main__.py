"""``python -m pipeline.optimise CASE``: the design search (:mod:`pipeline.optimise.search`)."""
from pipeline.optimise.search import main

if __name__ == "__main__":
    raise SystemExit(main())
