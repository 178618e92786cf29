"""Studies built on spectra: dispersion relations, critical (marginal) points, oblique modes."""
