"""The design search: the evaluation of one design (the stages' functions without files), its
objective and constraints, the search driver and its report. ``python -m pipeline.optimise CASE``."""
