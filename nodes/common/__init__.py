"""Shared helpers of every part: config loading, errors, topic names and message layouts,
names of walls/sensors/presets, provenance, progress bars, command-line plumbing (pure)."""
