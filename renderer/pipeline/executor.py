"""Ray as the distributed engine: one task per stereo pair or render (`--executor ray`); no scheduler of ours.

Each task is a plain function of its arguments (pair index and settings, or a render description), so its
result does not depend on which worker ran it. A task whose worker process dies is retried by Ray
(``max_retries``); finished outputs are renamed into place by the task itself, so a retry or a rerun never
sees half an output. Each worker process picks its Mitsuba variant itself (CUDA when it has a GPU); tasks can
ask for a GPU with ``gpus_per_task`` (a Ray resource). Compiled kernels stay in each worker process (and in
Dr.Jit's on-disk cache), so only the first task of a worker pays for compilation.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
from collections.abc import Callable, Iterator, Sequence
from typing import Any

from ..errors import RendererError

__all__ = ["run_tasks", "ray_available", "FAULT_ENV"]

#: Fault injection for tests: when this environment variable names an existing file, the first task to claim
#: it (by renaming it) has its worker process killed (SIGKILL) a moment after it starts.
FAULT_ENV = "LINCAM_FAULT_KILL_ONCE"


class _Task:
    """A picklable wrapper that applies the fault-injection hook, then runs ``fn``."""

    def __init__(self, fn: Callable, delay: float = 0.5) -> None:
        self.fn = fn
        self.delay = delay

    def __call__(self, *args: Any) -> Any:
        marker = os.environ.get(FAULT_ENV)
        if marker and os.path.exists(marker):
            try:
                os.rename(marker, marker + ".claimed")
            except OSError:
                pass
            else:
                threading.Timer(self.delay, lambda: os.kill(os.getpid(), signal.SIGKILL)).start()
        return self.fn(*args)


def ray_available() -> bool:
    try:
        import ray  # noqa: F401  # optional: the `ray` extra
    except ImportError:
        return False
    return True


def run_tasks(fn: Callable, arg_tuples: Sequence[tuple], *, address: str | None = None, workers: int | None = None,
              gpus_per_task: float = 0.0, max_retries: int = 3, stream: Any = None) -> Iterator[Any]:
    """Run ``fn(*args)`` for every tuple as Ray tasks; yield the results as they complete.

    ``address``: ``None`` or ``"local"`` starts a local cluster on this machine with ``workers`` CPUs (default:
    all); ``"auto"`` or ``HOST:PORT`` joins an existing one.
    """
    try:
        import ray  # optional: the `ray` extra
    except ImportError:
        raise RendererError("--executor ray: Ray is not installed (pip install 'lincam[ray]')") from None
    stream = stream or sys.stderr
    started = False
    if not ray.is_initialized():
        try:
            if address in (None, "local"):
                ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False, configure_logging=False)
            else:
                ray.init(address=address, log_to_driver=False)
        except (ConnectionError, ValueError, RuntimeError) as e:
            where = "a local Ray cluster" if address in (None, "local") else f"the Ray cluster at {address!r}"
            first = (str(e).strip().splitlines() or [type(e).__name__])[0][:300]
            raise RendererError(f"--address: cannot start or reach {where}: {first}") from None
        started = True
    try:
        task = _Task(fn)

        def run_one(*a: Any) -> Any:
            return task(*a)

        remote = ray.remote(num_cpus=1, num_gpus=gpus_per_task, max_retries=max_retries)(run_one)
        pending = [remote.remote(*a) for a in arg_tuples]
        print(f"ray: {len(pending)} tasks on {ray.cluster_resources().get('CPU', 0):.0f} CPUs", file=stream,
              flush=True)
        while pending:
            ready, pending = ray.wait(pending, num_returns=1)
            try:
                result = ray.get(ready[0])
            except ray.exceptions.RayTaskError as e:  # the task's own error, as if it had run here
                cause = getattr(e, "cause", None)
                if isinstance(cause, Exception):
                    raise cause from None
                raise RendererError(f"a Ray task failed: {str(e).strip().splitlines()[-1][:300]}") from None
            except ray.exceptions.RayError as e:  # a worker or node died more often than max_retries
                raise RendererError(f"a Ray task failed: {str(e).strip().splitlines()[0][:300]}") from None
            yield result
    finally:
        if started:
            ray.shutdown()
