"""Ray as the distributed engine: one task per stereo pair or render (`--executor ray`); no scheduler of ours.

Each task is a plain function of its arguments (pair index and settings, or a render description), so its
result does not depend on which worker ran it. A task whose worker process dies is retried by Ray
(``max_retries``); finished outputs are renamed into place by the task itself, so a retry or a rerun never
sees half an output. Each worker process picks its Mitsuba variant itself (CUDA when it has a GPU); tasks can
ask for a GPU with ``gpus_per_task`` (a Ray resource). Compiled kernels stay in each worker process (and in
Dr.Jit's on-disk cache), so only the first task of a worker pays for compilation.
"""

from __future__ import annotations

import itertools
import os
import signal
import sys
import threading
from collections.abc import Callable, Iterable, Iterator, Sequence
from typing import Any

from ..errors import RendererError

__all__ = ["run_tasks", "ray_available", "FAULT_ENV", "local_gpus", "check_gpus"]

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


def local_gpus() -> int:
    """How many CUDA GPUs this machine offers (0 without a CUDA driver); Dr.Jit's own probe, no Ray needed."""
    try:
        import drjit as dr  # deferred: only a --gpus check needs it
    except ImportError:  # pragma: no cover - drjit comes with mitsuba
        return 0
    try:
        if not dr.has_backend(dr.JitBackend.CUDA):
            return 0
    except Exception:  # a broken driver: no usable GPU
        return 0
    visible = os.environ.get("CUDA_VISIBLE_DEVICES")
    if visible is not None:
        return len([d for d in visible.split(",") if d.strip() and d.strip() != "-1"])
    return 1  # at least one; Ray counts them itself when it starts


def check_gpus(gpus_per_task: float, address: str | None = None, what: str = "--gpus") -> None:
    """Refuse, before any work, tasks that ask for GPUs a local cluster cannot have: Ray would queue them
    forever without a word. A remote cluster (``address``) is checked when joined (:func:`run_tasks`)."""
    if not gpus_per_task:
        return
    if address in (None, "local") and local_gpus() == 0:
        raise RendererError(f"{what} {gpus_per_task:g}: this machine has no CUDA GPU, so a local Ray cluster has none "
                            "and every task would wait forever; give --gpus 0, or --address of a cluster with GPUs")


def run_tasks(fn: Callable, arg_tuples: Iterable[tuple], *, address: str | None = None, workers: int | None = None,
              gpus_per_task: float = 0.0, max_retries: int = 3, stream: Any = None) -> Iterator[Any]:
    """Run ``fn(*args)`` for every tuple as Ray tasks; yield the results as they complete.

    ``address``: ``None`` or ``"local"`` starts a local cluster on this machine with ``workers`` CPUs (default:
    all); ``"auto"`` or ``HOST:PORT`` joins an existing one. ``arg_tuples`` is consumed lazily: at most a few
    tasks per CPU of the cluster are in flight, so a plan of 10^11 tasks starts at once in flat memory. Tasks
    asking for more GPUs than the cluster has are refused at once (Ray would queue them forever).
    """
    check_gpus(gpus_per_task, address)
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

        res = ray.cluster_resources()
        have_gpus = float(res.get("GPU", 0))
        if gpus_per_task and have_gpus < gpus_per_task:
            raise RendererError(f"--gpus {gpus_per_task:g}: the Ray cluster has {have_gpus:g} GPUs, so every task "
                                "would wait forever; give --gpus 0 or at most the cluster's GPUs")
        cpus = max(int(res.get("CPU", 0)), 1)
        remote = ray.remote(num_cpus=1, num_gpus=gpus_per_task, max_retries=max_retries)(run_one)
        todo = iter(arg_tuples)
        window = 4 * cpus  # tasks in flight: enough to keep every CPU busy, bounded whatever the plan's length
        pending = [remote.remote(*a) for a in itertools.islice(todo, window)]
        total = len(arg_tuples) if isinstance(arg_tuples, Sequence) else None
        print(f"ray: {total if total is not None else 'a stream of'} tasks on {cpus} CPUs", file=stream, flush=True)
        while pending:
            ready, pending = ray.wait(pending, num_returns=1)
            pending += [remote.remote(*a) for a in itertools.islice(todo, 1)]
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
