"""The envelope of the FS flank under the motion: the meshing equation, the continuation of its
root curves, their branches, the cover (undercut) test and the conjugate zones; :func:`solver.solve`
is the conjugate stage's computation without I/O."""
