"""Errors raised while building or using a circuit."""

from __future__ import annotations


class CircuitError(ValueError):
    """A circuit definition is invalid: unknown or duplicate name, size mismatch, bad weight."""
