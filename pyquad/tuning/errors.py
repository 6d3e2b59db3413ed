"""The tuner's two exceptions: a bad option or checkpoint, and Ctrl-C."""

from __future__ import annotations


class TuningError(ValueError):
    """A clear, user-facing problem with a tuning run (bad option, checkpoint conflict)."""


class TuningInterrupted(KeyboardInterrupt):
    """Ctrl-C during ``tune``: the checkpoint of the last full generation is valid."""

    def __init__(self, message: str, resume_command: str, generation: int) -> None:
        super().__init__(message)
        self.message = message
        self.resume_command = resume_command
        self.generation = generation
