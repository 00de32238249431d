"""``conjugate.dca`` is now :mod:`conjugate.geometry.dca`; this name is kept for ``fem/``, which imports it (``fem/``'s layout
goes with its own issue). New code imports :mod:`conjugate.geometry.dca`."""
from conjugate.geometry.dca import *  # noqa: F401,F403
from conjugate.geometry.dca import DCAFlank  # noqa: F401
