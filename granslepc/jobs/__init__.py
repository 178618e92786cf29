"""Sweep jobs: the job file, the journaled runner and its records."""
