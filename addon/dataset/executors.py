"""Where the views are rendered: worker processes on this machine (``run_local``) or a
Dask distributed cluster (``run_dask``). Each worker renders a slice of the jobs with
its own bpy, building the Blender scene once (``worker.render_views``)."""

import functools
import multiprocessing as mp
import os
import queue as queue_mod

from ..errors import SetupError
from .worker import render_views

POLL_S = 1.0                 # how often the parent checks that its workers are alive
SCHEDULER_TIMEOUT_S = 10     # a scheduler that does not answer in this time is unreachable


def _threads_per_worker(workers):
    return max(1, (os.cpu_count() or 1) // workers)


def run_local(cfg, out, jobs, workers, progress, task=render_views, unit="view", desc="rendering"):
    """``workers`` processes (spawned: each imports its own bpy), render threads shared.
    ``task(cfg, out, jobs, threads, on_done)`` renders a slice of the jobs, calling
    ``on_done(job id)`` after each (a dataset's views by default; ``dltlab rig`` passes its own)."""
    if not jobs:
        return
    from tqdm import tqdm

    workers = min(workers, len(jobs))
    threads = _threads_per_worker(workers)
    with tqdm(total=len(jobs), unit=unit, disable=not progress, desc=desc) as bar:
        if workers == 1:
            task(cfg, str(out), jobs, threads, on_done=lambda _: bar.update(1))
            return
        ctx = mp.get_context("spawn")
        done = ctx.Queue()
        procs = [ctx.Process(target=task, args=(cfg, str(out), jobs[k::workers], threads, done.put))
                 for k in range(workers)]
        for p in procs:
            p.start()
        try:
            got = 0
            while got < len(jobs):
                try:
                    done.get(timeout=POLL_S)
                except queue_mod.Empty:
                    if all(not p.is_alive() for p in procs):
                        break
                    continue
                got += 1
                bar.update(1)
        except BaseException:
            # interrupted (Ctrl-C) or failing: stop the workers, keep the views they finished
            for p in procs:
                p.terminate()
            raise
        finally:
            for p in procs:
                p.join()
    bad = [p.exitcode for p in procs if p.exitcode != 0]
    if bad:
        kept = ("the views they finished are kept: rerun with --resume"
                if getattr(task, "func", task) is render_views else "nothing was written")
        raise SetupError(f"{len(bad)} worker process(es) died (exit codes {bad}); {kept}")


def dataset_task(full_frame):
    """The task that renders a dataset's views (``worker.render_views``), whole frames or not."""
    return functools.partial(render_views, full_frame=True) if full_frame else render_views


def _dask_task(cfg, out, jobs, threads, full_frame=False):
    render_views(cfg, out, jobs, threads, full_frame=full_frame)
    return [j[0] for j in jobs]


def run_dask(cfg, out, jobs, workers, progress, scheduler, full_frame=False):
    """The same jobs on a Dask distributed cluster: ``scheduler`` is an address
    (tcp://host:port, workers sharing DIR's file system) or "local" for a LocalCluster of
    ``workers`` single-threaded worker processes. One task per worker's slice of views, so
    each worker builds its Blender scene once."""
    if not jobs:
        return
    try:
        from dask.distributed import Client, LocalCluster, as_completed
    except ImportError:
        raise SetupError("--scheduler needs Dask distributed: pip install 'dask[distributed]' "
                         "(make venv installs it)") from None
    from tqdm import tqdm

    cluster = None
    try:
        if scheduler == "local":
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                   dashboard_address=None)
            client = Client(cluster)
        else:
            client = Client(scheduler, timeout=SCHEDULER_TIMEOUT_S)
    except OSError as exc:
        raise SetupError(f"cannot reach the Dask scheduler {scheduler!r}: {exc}") from None
    try:
        n = max(1, min(len(jobs), len(client.scheduler_info()["workers"]) or workers))
        threads = _threads_per_worker(n) if scheduler == "local" else 0
        futures = [client.submit(_dask_task, cfg, str(out), jobs[k::n], threads, full_frame, pure=False)
                   for k in range(n)]
        with tqdm(total=len(jobs), unit="view", disable=not progress, desc="rendering (dask)") as bar:
            for fut in as_completed(futures):
                bar.update(len(fut.result()))
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
