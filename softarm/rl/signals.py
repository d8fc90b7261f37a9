"""How SIGTERM and SIGINT stop a training: at the end of the update in progress, checkpointed."""

from __future__ import annotations

import signal
import threading
from pathlib import Path
from typing import Any


class TrainingInterrupted(Exception):
    """SIGTERM or SIGINT stopped the run after ``update`` updates, all of them checkpointed."""

    def __init__(self, signum: int, update: int, checkpoint: Path | None) -> None:
        self.signum, self.update, self.checkpoint = signum, update, checkpoint
        where = f"checkpoint {checkpoint}" if checkpoint else "nothing to checkpoint"
        super().__init__(
            f"stopped by {signal.Signals(signum).name} after update {update} ({where}); the same command resumes it"
        )


class StopSignals:
    """SIGTERM/SIGINT only set :attr:`signum`, so the update in progress finishes and its state is
    checkpointed (Slurm sends SIGTERM to every process of a job, SIGKILL KillWait seconds later).
    A second SIGINT (Ctrl-C twice) stops at once, without a checkpoint; a second SIGTERM does not:
    at a Slurm time limit the trainer gets one from slurmd and another from srun milliseconds later."""

    SIGNALS = (signal.SIGTERM, signal.SIGINT)

    def __init__(self) -> None:
        self.signum: int | None = None
        self._previous: dict[int, Any] = {}

    def _handle(self, signum: int, frame: Any) -> None:
        if self.signum is not None:
            if signum == signal.SIGINT:
                raise SystemExit(128 + signum)
            return
        self.signum = signum

    def __enter__(self) -> StopSignals:
        if threading.current_thread() is threading.main_thread():
            self._previous = {s: signal.signal(s, self._handle) for s in self.SIGNALS}
        return self

    def __exit__(self, *exc: object) -> None:
        for s, handler in self._previous.items():
            signal.signal(s, handler)
