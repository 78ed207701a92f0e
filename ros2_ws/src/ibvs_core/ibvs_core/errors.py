"""The product's one error hierarchy.

Every error that names a bad input (a malformed message, file, parameter, frame or number) derives from
:class:`IbvsInputError`. A node's start-up turns one into a single line on stderr and exit code 2; at run
time a node answers one with a zero command and a counted fault, never with a NaN joint command.
"""
from __future__ import annotations


class IbvsInputError(ValueError):
    """An input is malformed: wrong shape, NaN/inf, out of its domain, or of an unexpected layout."""
