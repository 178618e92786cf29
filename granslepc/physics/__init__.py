"""The physics: the kinetic-theory closure (Table 1), the governing equations and their symbolic linearization. No
PETSc, no MPI, no grids."""
