"""The Dask side of a sweep: the extra's check, the workers' environment, the client."""

import os

from wristdrake.sweeps.spec import SpecError, _first_line


def need_dask():
    """Import dask.distributed and pyarrow, or raise a one-line error naming the extra."""
    try:
        import distributed  # noqa: F401
        import pyarrow  # noqa: F401
        import pyarrow.parquet  # noqa: F401
    except ImportError as e:
        raise SpecError(
            f"wristdrake sweep needs dask[distributed] and pyarrow ({e.name} is "
            f"missing): pip install 'wristdrake[sweep]'"
        ) from None


def worker_environ():
    """The environment variables the local cluster starts its workers with.

    Dask's own (``distributed.nanny.pre-spawn-environ``): one thread for OpenMP and the
    BLAS libraries, which matters here: numpy's OpenBLAS otherwise keeps a second
    thread busy beside the run, and a run in a plain process took 1.7 times its time in
    a worker on 2 cores (measured with ``wristdrake bench``). Without Dask's
    ``MALLOC_TRIM_THRESHOLD_=65536``, which returns freed memory to the system at once:
    a run, which allocates many small arrays, was 10-30 % slower with it.
    """
    import dask
    import distributed  # noqa: F401  (its configuration)

    env = {
        k: v
        for k, v in dask.config.get("distributed.nanny.pre-spawn-environ", {}).items()
        if k != "MALLOC_TRIM_THRESHOLD_"
    }
    env["WRISTDRAKE_NOTES"] = "0"  # what a model leaves out is said once, by the sweep
    return env


def start_client(*, workers=None, scheduler=None):
    """A ``distributed.Client``: on ``scheduler`` (an address) or on a new LocalCluster.

    Args:
        workers: worker processes of the local cluster (default: the cores).
        scheduler: address of a running Dask scheduler (``tcp://host:port``).

    Returns:
        (client, cluster or None).
    """
    from distributed import Client, LocalCluster

    if scheduler is not None:
        try:
            return Client(scheduler, timeout="10s"), None
        except (OSError, TimeoutError, ValueError, TypeError) as e:  # a bad address: ValueError
            raise SpecError(
                f"--scheduler {scheduler!r}: cannot connect ({_first_line(e)}); give a "
                f"scheduler address such as tcp://127.0.0.1:8786"
            ) from None
    import dask

    n = workers if workers is not None else (os.cpu_count() or 1)
    env = worker_environ()
    # Dask's nannies put the workers' environment into this process's os.environ before
    # spawning them: put ours back after, so that a sweep leaves the caller's process
    # as it was (WRISTDRAKE_NOTES=0 silenced every later model note in it).
    before = {k: os.environ.get(k) for k in env}
    try:
        with dask.config.set({"distributed.nanny.pre-spawn-environ": env}):
            cluster = LocalCluster(
                n_workers=n,
                threads_per_worker=1,
                processes=True,
                host="127.0.0.1",
                dashboard_address="127.0.0.1:0",
                silence_logs=40,
            )
    finally:
        for k, v in before.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    return Client(cluster), cluster
