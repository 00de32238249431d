"""Parametric studies (Dask), the mesh convergence and refinement studies, the gear gallery and the
scale-invariance case."""
