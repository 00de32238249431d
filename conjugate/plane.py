"""``conjugate.plane`` is now :mod:`conjugate.geometry.plane`; this name is kept for ``fem/``, which imports it (``fem/``'s layout
goes with its own issue). New code imports :mod:`conjugate.geometry.plane`."""
from conjugate.geometry.plane import *  # noqa: F401,F403
from conjugate.geometry.plane import rot  # noqa: F401
