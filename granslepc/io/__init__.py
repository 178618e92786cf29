"""Result files (netCDF/HDF5, CF conventions, provenance) and plots."""
