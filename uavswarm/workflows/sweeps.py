"""A Hydra callback for sweeps (``-m``): each failed job is reported as it ends, on stderr and in
``<sweep dir>/failures.txt``, while the launcher goes on with the other jobs (a job's
configuration error is raised, not exited on, in a sweep: :func:`uavswarm.workflows.config.from_hydra`).
When the sweep ends, Hydra raises the first failure, so the sweep's exit status is not 0."""

from __future__ import annotations

import os
import sys

from hydra.core.utils import JobStatus
from hydra.experimental.callback import Callback

__all__ = ["FailureReport"]


class FailureReport(Callback):
    def on_job_end(self, config, job_return, **kwargs) -> None:
        if job_return.status != JobStatus.FAILED:
            return
        overrides = " ".join(job_return.overrides or [])
        line = (
            f"job {config.hydra.job.get('num', '?')} ({overrides}) failed: "
            f"{type(job_return._return_value).__name__}: {job_return._return_value}"
        )
        print(f"[sweep] {line}; the other jobs go on", file=sys.stderr)
        sweep_dir = config.hydra.sweep.dir
        try:
            os.makedirs(sweep_dir, exist_ok=True)
            with open(os.path.join(sweep_dir, "failures.txt"), "a") as f:
                f.write(line + "\n")
        except OSError:
            pass
