"""Errors of the model package."""

from __future__ import annotations


class ModelError(Exception):
    """Bad model input: missing checkpoint, mismatched columns, empty dataset, bad options."""
