"""The package version (pyproject.toml reads it from here; a module of its own so that no module imports the
package root: tests/test_layout.py)."""
__version__ = "0.1.0"
