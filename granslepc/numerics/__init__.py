"""Grids, discretizations (finite differences, Chebyshev, multi-domain Chebyshev) and the eigensolvers; PETSc/SLEPc
reached only through numerics.petsc."""
