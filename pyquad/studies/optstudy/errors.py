"""The optimizer study's error."""

from __future__ import annotations


class StudyError(ValueError):
    """A study database that cannot be used: unreadable, not a study, made under another
    definition, holding a value that fails its check, or being written by another process
    (the message names the file and what is wrong)."""
