"""``conjugate.neutral`` is now :mod:`conjugate.geometry.neutral`; this name is kept for ``fem/``, which imports it (``fem/``'s layout
goes with its own issue). New code imports :mod:`conjugate.geometry.neutral`."""
from conjugate.geometry.neutral import *  # noqa: F401,F403
from conjugate.geometry.neutral import Ellipse, NeutralCurve  # noqa: F401
