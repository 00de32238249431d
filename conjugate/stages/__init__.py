"""The stages of the design: each reads the case (and the earlier stages' files), calls the pure
functions of the other subpackages and writes its files. ``python -m conjugate`` (conjugate),
``python -m conjugate.stages.profile``, ``python -m conjugate.stages.backlash``."""
