"""Errors of the dataset package."""

from __future__ import annotations


class DatasetError(Exception):
    """Base error of the dataset package (bad input, unreadable source, bad output folder)."""


class SkipSource(DatasetError):
    """A source that cannot become a trial; the message is the reason recorded for it."""
