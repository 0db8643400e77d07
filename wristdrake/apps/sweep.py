"""``wristdrake sweep``: many runs over the workspace on Dask (:mod:`wristdrake.sweeps`)."""

import os
import sys

from wristdrake.apps.cli import Progress, number
from wristdrake.scenarios.package_paths import add_package_path_argument
from wristdrake.sweeps.cluster import need_dask, start_client
from wristdrake.sweeps.engine import prepare_out, run_sweep
from wristdrake.sweeps.spec import SpecError, load_spec, say_model_notes


def add_arguments(parser):
    """Arguments of ``wristdrake sweep``."""
    parser.add_argument("spec", help="sweep spec YAML file")
    parser.add_argument(
        "--out",
        required=True,
        help="output folder (new, empty or, with --resume, holding this spec's results)",
    )
    parser.add_argument(
        "--workers",
        type=number(int),
        default=None,
        help="worker processes of the local cluster (default: the cores)",
    )
    parser.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="run on an existing Dask cluster (tcp://host:port)",
    )
    parser.add_argument(
        "--resume",
        action="store_true",
        help="continue the sweep in --out, skipping the runs it holds",
    )
    parser.add_argument(
        "--limit",
        type=number(int),
        default=None,
        metavar="N",
        help="run only the first N samples (every controller each)",
    )
    add_package_path_argument(parser)


def run(args):
    """``wristdrake sweep``: run the spec, write results.parquet, summary.md and maps."""
    need_dask()
    if args.workers is not None and args.workers < 1:
        raise SpecError(f"--workers must be at least 1, got {args.workers!r}")
    cores = os.cpu_count() or 1
    if args.workers is not None and args.workers > 4 * cores:
        raise SpecError(
            f"--workers {args.workers} is more than 4 x this machine's {cores} "
            f"cores; for more workers start a cluster and pass --scheduler"
        )
    if args.workers is not None and args.scheduler is not None:
        raise SpecError(
            "--workers is for the local cluster; with --scheduler the cluster's "
            "workers run the sweep"
        )
    if args.limit is not None and args.limit < 1:
        raise SpecError(f"--limit must be at least 1, got {args.limit!r}")
    spec = load_spec(args.spec, package_paths=args.package_path)
    say_model_notes(spec)
    prepare_out(spec, args.out, resume=args.resume, create=False)  # before any cluster
    client, cluster = start_client(workers=args.workers, scheduler=args.scheduler)
    try:
        print(f"Dask dashboard: {client.dashboard_link}", flush=True)
        result = run_sweep(
            spec, args.out, client, resume=True, limit=args.limit, progress=Progress(lines=10)
        )
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    # What results.parquet holds (with --resume after a longer --limit, more than
    # this call's limit).
    skipped = result.held - result.executed
    print(
        f"{result.held} runs ({result.executed} run now, {skipped} already in "
        f"{args.out}), {result.errors} with an error, {result.wall_s:.1f} s; wrote "
        + ", ".join(str(p) for p in result.files)
    )
    if result.unfinished:
        print(
            f"wristdrake: {result.unfinished} runs did not finish ({result.failure}); "
            f"run the same command with --resume to retry them",
            file=sys.stderr,
        )
        return 1
    return 0
