"""Plane geometry of the gear: exact pieces (lines, arcs), rotations and circle constructions, chains
and the gap between two of them, the DCA FS tooth (flank, tip round, root fillet, blank) and the
cam's neutral curves. Lengths mm, angles rad. Imports nothing of casefile (whose checks use it)."""
