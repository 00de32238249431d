"""gmsh 2D meshes of the flexspline (FS), circular spline (CS) and cam (docs/meshing.md).

>>> from meshing import load
>>> mesh, info = load("results/dca160/precise/mesh/model.msh")      # doctest: +SKIP
>>> mesh.subdomains["fs"], mesh.boundaries["fs_flanks"]              # doctest: +SKIP

Modules: ``chain`` (exact pieces in the global frame), ``fs_geometry`` (FS ring: DCA flanks,
root fillets, tip/root circles, bore), ``cs_geometry`` (CS ring from one fitted tooth space),
``interference`` (FS–CS overlap at assembly), ``sizes`` (levels and keys), ``model`` (gmsh),
``loader`` (scikit-fem), ``quality``, ``plots``, ``build`` (one design end to end),
``source`` (the profile stage's cs_profile.json), ``bench``; CLI ``python -m meshing``.
"""
from .loader import load

__all__ = ["load"]
