"""granslepc: linear stability of rapid granular chute flows (Forterre & Pouliquen, JFM 2002) with PETSc/SLEPc."""
__version__ = "0.1.0"
