"""The tooth-profile design: from the FS tooth and the cam to the CS tooth space and its backlash.

Subpackages, in the order the data flows (``docs/architecture.md``):

- :mod:`conjugate.geometry`: plane curves, rotations, chains and their distance; the DCA FS tooth
  (flank, tip round, root fillet, tooth blank) and the cam's neutral curves;
- :mod:`conjugate.motion`: the FS tooth's pose in the CS frame (kinematics of both methods);
- :mod:`conjugate.envelope`: the meshing equation, its root curves and the conjugate zones;
- :mod:`conjugate.profile`: the CS flank's arc fit and the CS tooth space;
- :mod:`conjugate.backlash`: the no-load gap between FS teeth and CS tooth spaces;
- :mod:`conjugate.stages`: the conjugate, profile and backlash stages (files in, files out).

``python -m conjugate CASE --out ROOT`` runs the conjugate stage.
"""
