"""The command line: parse, validate, call the library, report."""
from .commands import main

__all__ = ["main"]
