"""Plane-stress contact FEA of the assembled strain wave gear (``spec/fea_model.md``).

Layers, each a small module:

- :mod:`fem.material`    plane-stress Lamé parameters
- :mod:`fem.model`       a P2 vector model on a gmsh triangle mesh (bodies, facet groups)
- :mod:`fem.elasticity`  stiffness assembly (thickness = face width)
- :mod:`fem.surface`     facet quadrature on boundary curves (P2 traces)
- :mod:`fem.rigid`       analytic rigid masters: plane, circle, the cam (parallel curve of an ellipse)
- :mod:`fem.contact`     frictionless augmented-Lagrangian contact, rigid and deformable masters
- :mod:`fem.constraints` mean-rigid-motion rows, rigid ring, prescribed DOFs (u = T q + u_D)
- :mod:`fem.solver`      incremental Newton with line search, active set, Uzawa updates, cut-back
- :mod:`fem.recovery`    nodal stresses (L2 projection), von Mises, principal stresses
- :mod:`fem.gear_model`  the gear pair of the case: assembly and torque steps, metrics
- :mod:`fem.export`, :mod:`fem.plots`  VTU, summary.json, PNGs

Units: mm, N, MPa; torque inside the solver in N·mm.
"""
