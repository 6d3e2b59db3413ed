"""The tuner's exceptions: a bad option, a refused checkpoint, and Ctrl-C."""

from __future__ import annotations


class TuningError(ValueError):
    """A clear, user-facing problem with a tuning run (bad option, checkpoint conflict)."""


class CheckpointError(TuningError):
    """The run directory's checkpoint cannot be used: an existing run without resume, a
    mismatch, a corrupt, edited or unverifiable checkpoint. Nothing was changed."""


class TuningInterrupted(KeyboardInterrupt):
    """Ctrl-C during ``tune``: the checkpoint of the last full generation is valid."""

    def __init__(self, message: str, resume_command: str, generation: int) -> None:
        super().__init__(message)
        self.message = message
        self.resume_command = resume_command
        self.generation = generation
