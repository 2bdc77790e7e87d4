"""fcol_batch's job list on a Dask cluster: one task per job (or chunk), each a headless Blender run.

    .venv/bin/python -m dev.batch_cluster INPUT... --out DIR [fcol_batch options] \\
        --scheduler ADDRESS|local [--workers N] [--chunk K] [--blender /path/to/blender]

Everything but the options below goes to the batch (cli/batch.py) unchanged (inputs, --mode, --theme,
--record, --photo, --seed, --samples, --render, --engine, --resolution, --render-samples; --jobs is
accepted and ignored: the cluster's workers are the parallelism). The job list is expanded with
the batch's own collect_jobs, jobs whose keys all have an "ok" line in DIR/results.jsonl are skipped
(the batch's resume rule), and the pending jobs are written once to DIR/.cluster-jobs-<pid>.json.
Each Dask task then runs, as a subprocess,

    sys.executable cli/run.py fcol_batch - --out DIR ... --job-file FILE --worker I/N
    (or, with --blender B: B -b --factory-startup --python-exit-code 1 --python cli/run.py -- fcol_batch ...)

which is exactly how the batch's own --jobs hands a slice (jobs[I::N]) to a worker process. A crash
in Blender kills only that subprocess: its task reports the exit code, the other tasks go on, and
a rerun picks up whatever has no ok line. Every subprocess appends to the one DIR/results.jsonl
under the batch's exclusive lock (cli/filelock.py), one write + fsync per line, a key recorded ok once.

Why Dask (dask.distributed): pure Python and pip-installable, a LocalCluster starts in-process (for
tests and one big machine), and Client(address) connects to an existing scheduler started over
SSH, on Kubernetes or on an HPC queue (dask-jobqueue) with the same code. Ray would work too but is
a much heavier dependency. It is a tool-only dependency (requirements.txt), not shipped.

Assumptions: a shared filesystem: the repository, the scene/photo files and DIR are at the same
paths on every worker node (the job file and results.jsonl live in DIR; file locks must work on
it: NFSv4 / Lustre / GPFS do, some NFSv3 setups do not). The workers run the same Python (with bpy)
or have Blender at the --blender path.

Options:
  --scheduler ADDRESS|local  tcp://host:8786 of a running scheduler, or "local": a LocalCluster
                             (n_workers=--workers, threads_per_worker=1, processes=True) for the run
  --workers N                local only: the number of worker processes (default: 2)
  --chunk K                  jobs per task (default 1)
  --blender PATH             run Blender's binary on the nodes instead of this Python with bpy
  --connect-timeout S        seconds to reach the scheduler (default 10)
  --task-timeout S           kill a task's Blender run after S seconds (default: none)

Prints a summary (done, skipped, failed, scenes/min). Exit status: 0 every job ok, 1 some failed,
2 bad arguments, an unusable output folder or an unreachable scheduler. When every job is already
done it exits 0 without contacting the scheduler.
"""

from __future__ import annotations

import json
import os
import sys
import time
import uuid
from pathlib import Path

from . import ROOT  # importing dev loads the repository as the furniture_colorizer package
from furniture_colorizer.cli import args as cli_args  # noqa: E402
from furniture_colorizer.cli import batch  # noqa: E402
from furniture_colorizer.cli.results import ResultsFile  # noqa: E402

RUN_PY = ROOT / "cli" / "run.py"


def parse(argv):
    p = cli_args.Parser(prog="dev.batch_cluster", description=__doc__.split("\n\n")[0], add_help=False)
    p.add_argument("--scheduler", required=True)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--chunk", type=int, default=1)
    p.add_argument("--blender")
    p.add_argument("--connect-timeout", type=float, default=10.0)
    p.add_argument("--task-timeout", type=float)
    if any(a in ("-h", "--help") for a in argv):
        print(__doc__)
        raise SystemExit(0)
    own, rest = p.parse_known_args(argv)
    if own.workers < 1 or own.chunk < 1 or own.connect_timeout <= 0 or (own.task_timeout or 1) <= 0:
        p.error("--workers and --chunk must be at least 1, the timeouts positive")
    if own.blender:
        import shutil

        if shutil.which(own.blender) is None and not Path(own.blender).is_file():
            p.error(f"--blender {own.blender}: not found")
    args = batch.parser().parse_args(rest)  # exits 2 with the batch's message on a bad option
    return own, args


def task_command(own, args, job_file: Path, index: int, count: int) -> list[str]:
    rest = ["fcol_batch", *batch.worker_argv(args, job_file, index, count, parent_pipe=False)]
    if own.blender:
        return [own.blender, "-b", "--factory-startup", "--python-exit-code", "1", "--python", str(RUN_PY), "--",
                *rest]
    return [sys.executable, str(RUN_PY), *rest]


def run_task(command: list[str], cwd: str, timeout: float | None) -> dict:
    """One Dask task: one headless Blender run on a slice of the jobs (self-contained: it is pickled)."""
    import socket
    import subprocess
    import time as _time

    start = _time.perf_counter()
    try:
        proc = subprocess.run(command, cwd=cwd, capture_output=True, text=True, timeout=timeout)
        code, tail = proc.returncode, (proc.stderr or "")[-2000:]
    except subprocess.TimeoutExpired as exc:
        err = exc.stderr.decode("utf-8", "replace") if isinstance(exc.stderr, bytes) else (exc.stderr or "")
        code, tail = None, err[-2000:] + f"\n(killed after {timeout} s)"
    except OSError as exc:
        code, tail = None, f"cannot start {command[0]}: {exc}"
    return {"returncode": code, "stderr": tail, "seconds": round(_time.perf_counter() - start, 2),
            "host": socket.gethostname()}


def connect(own):
    """(client, cluster or None); raises SystemExit(2) with a clear message."""
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError as exc:
        print(f"error: dask.distributed is not installed ({exc}); pip install 'dask[distributed]'", file=sys.stderr)
        raise SystemExit(2) from None
    if own.scheduler == "local":
        try:
            cluster = LocalCluster(n_workers=own.workers, threads_per_worker=1, processes=True,
                                   dashboard_address=None)
            return Client(cluster, timeout=own.connect_timeout), cluster
        except Exception as exc:  # noqa: BLE001
            print(f"error: cannot start a local Dask cluster: {exc}", file=sys.stderr)
            raise SystemExit(2) from None
    try:
        return Client(own.scheduler, timeout=own.connect_timeout), None
    except Exception as exc:  # noqa: BLE001 - OSError, TimeoutError, ValueError for a bad address
        print(f"error: cannot reach the Dask scheduler at {own.scheduler} within {own.connect_timeout:g} s "
              f"({type(exc).__name__}: {exc})", file=sys.stderr)
        raise SystemExit(2) from None


def ok_keys(args) -> set:
    """The keys done as asked (with --render, done with a render), as the batch counts them."""
    return batch.done_keys(args, ResultsFile(args.out))


def main(argv=None) -> int:
    own, args = parse(cli_args.script_args(sys.argv) if argv is None else argv)
    args.out = args.out.resolve()
    try:
        batch.check_out(args.out)
        jobs = batch.collect_jobs(args)
    except batch.JobError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if not jobs:
        print("error: no scenes found in the inputs", file=sys.stderr)
        return 2
    done_before = ok_keys(args)
    pending = [j for j in jobs if not all(k in done_before for k in j["keys"])]
    skipped = len(jobs) - len(pending)
    if not pending:
        print(f"[cluster] done 0, skipped {skipped}, failed 0 of {len(jobs)} jobs (nothing to do)", file=sys.stderr)
        return 0

    client, cluster = connect(own)
    job_file = args.out / f".cluster-jobs-{os.getpid()}.json"
    tmp = job_file.with_suffix(".tmp")
    tmp.write_text(json.dumps(pending))
    os.replace(tmp, job_file)
    count = max(1, -(-len(pending) // own.chunk))
    begin = time.perf_counter()
    crashed = []
    try:
        from dask.distributed import as_completed

        token = uuid.uuid4().hex[:8]
        futures = {client.submit(run_task, task_command(own, args, job_file, i, count), str(ROOT),
                                 own.task_timeout, key=f"fcol-batch-{token}-{i}", pure=False, retries=0): i
                   for i in range(count)}
        print(f"[cluster] {len(pending)} jobs in {count} tasks on {own.scheduler} "
              f"({len(client.scheduler_info().get('workers', {}))} workers); {skipped} already done",
              file=sys.stderr, flush=True)
        for n, future in enumerate(as_completed(futures), 1):
            i = futures[future]
            try:
                outcome = future.result()
            except Exception as exc:  # noqa: BLE001 - a lost worker (KilledWorker) and the like
                outcome = {"returncode": None, "stderr": f"{type(exc).__name__}: {exc}", "seconds": 0, "host": "?"}
            code = outcome["returncode"]
            if code not in (0, 1):
                crashed.append(i)
            note = "" if code == 0 else " | " + " / ".join(outcome["stderr"].strip().splitlines()[-3:])
            print(f"[cluster] task {n}/{count} (slice {i}/{count}) on {outcome['host']}: exit {code}, "
                  f"{outcome['seconds']} s{note}", file=sys.stderr, flush=True)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
        job_file.unlink(missing_ok=True)
    elapsed = time.perf_counter() - begin
    now_ok = ok_keys(args)
    done = sum(all(k in now_ok for k in j["keys"]) for j in pending)
    failed = len(pending) - done
    rate = done / elapsed * 60 if elapsed > 0 else 0.0
    print(f"[cluster] done {done}, skipped {skipped}, failed {failed} of {len(jobs)} jobs in {elapsed:.1f} s "
          f"({rate:.1f} scenes/min)" + (f"; {len(crashed)} task(s) crashed" if crashed else ""),
          file=sys.stderr, flush=True)
    return 0 if failed == 0 and not crashed else 1


if __name__ == "__main__":
    sys.exit(main())
