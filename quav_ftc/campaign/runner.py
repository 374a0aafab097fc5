"""Running a campaign on Dask distributed: a LocalCluster on this machine by default, or an
existing cluster given by its scheduler address.

Runs are submitted as independent tasks, by default in batches of core runs simulated in lockstep
and in fork groups of fmu runs that share a prefix (:mod:`.batches`); each finished run (batch) is
appended to the results table the moment its future completes (see :mod:`.table`), so an
interrupted campaign keeps every finished run, and
``resume=True`` submits only the runs the table does not hold yet (a batch is planned from the
missing runs alone).

Workers need ``quav_ftc`` importable (the same version as the client): on this machine the
LocalCluster's worker processes import it from the client's environment; on a multi-machine
cluster install the package on every worker (see docs/campaign.md). Workers read no files: the
client builds each run's scenario and preset and sends them with the task.
"""

from __future__ import annotations

import json
import logging
import signal
from collections import Counter
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import dask
from distributed import Client, LocalCluster, as_completed
from tqdm import tqdm

from quav_ftc.campaign.batches import Batching, execute_batch, plan_batches
from quav_ftc.campaign.execute import BackendUnavailable, RunTask, execute_run, require_backend
from quav_ftc.campaign.lock import output_lock
from quav_ftc.campaign.rows import base_scenario, row_scenario, scale_input_gains
from quav_ftc.campaign.spec import CampaignSpec, parse_campaign
from quav_ftc.campaign.table import ResultsTable, read_table, recorded_ids
from quav_ftc.core.presets import get_preset
from quav_ftc.cosim.master import CoSimulation
from quav_ftc.system.archive import SSP_NAME, build_ssp

#: The campaign file shipped with the package (docs/campaign.md walks through it).
EXAMPLE_CAMPAIGN = Path(__file__).resolve().parent.parent / "data" / "campaigns" / "example.json"
TABLE_NAME = "results.csv"
SPEC_COPY_NAME = "campaign.json"


@dataclass(frozen=True)
class CampaignProgress:
    """What a call of :func:`run_campaign` did.

    Attributes
    ----------
    table : Path
        The results table.
    total : int
        Runs in the campaign.
    skipped : int
        Runs already in the table before this call (resume).
    done : int
        Runs this call recorded.
    statuses : dict
        Status -> count over the runs this call recorded.
    ssp : str or None
        The FMU system archive of the campaign's ``fmu`` runs (None without such runs).
    """
    table: Path
    total: int
    skipped: int
    done: int
    statuses: dict
    ssp: str | None = None

    @property
    def remaining(self) -> int:
        return self.total - self.skipped - self.done


def build_tasks(spec: CampaignSpec, ssp: str | None = None) -> list[RunTask]:
    """Every run of ``spec`` with its scenario and preset made concrete (on the client).

    ``ssp`` is the FMU system archive the ``fmu`` runs use (see :func:`fmu_archive`).

    Raises
    ------
    ValueError
        The base scenario or the preset is not usable, or the metric windows start after the
        runs end (message names the file and the element).
    """
    base = base_scenario(spec)
    try:
        preset = get_preset(spec.preset)
    except ValueError as exc:
        raise ValueError(f"{spec.source}: preset: {exc}") from None
    transient_end = spec.metric_settings.transient_end
    if transient_end >= base.duration:
        # every metric window would be empty while the success rate still counted the runs
        raise ValueError(f"{spec.source}: metrics.transient_end_s = {transient_end:g} is not before the end of "
                         f"the runs ({base.duration:g} s): every metric would be empty")
    return [RunTask(row=row, scenario=row_scenario(base, row, spec.name),
                    preset=scale_input_gains(preset, row["b0_scale"]), criterion=spec.success,
                    metric_settings=spec.metric_settings, divergence=spec.divergence,
                    ssp=ssp if row["backend"] == "fmu" else None)
            for row in spec.rows()]


def fmu_archive(spec: CampaignSpec, out_dir: Path) -> str:
    """The .ssp archive for ``fmu`` runs: the campaign's ``ssp``, else one built (once) into
    ``out_dir/fmu`` with quav_ftc.system.archive (kept for --resume and replays).

    Raises
    ------
    BackendUnavailable
        The named archive is missing, or building the FMUs failed.
    """
    if spec.ssp is not None:
        path = spec.resolve(spec.ssp)
        if not path.is_file():
            raise BackendUnavailable(f"{spec.source}: ssp: {path} does not exist (quav-ftc build writes one)")
        return str(path.resolve())

    built = out_dir / "fmu" / SSP_NAME
    if not built.is_file():
        try:
            build_ssp(out_dir / "fmu")
        except Exception as exc:  # compiler or packaging trouble: the campaign cannot use the backend
            raise BackendUnavailable(f"building the FMU system for backend 'fmu' into {out_dir / 'fmu'} "
                                     f"failed: {exc}") from exc
    return str(built.resolve())


def check_archive(ssp: str) -> None:
    """Instantiate and initialise the archive's FMUs once, so that a broken archive stops the
    campaign before its first run instead of failing every run (and --resume then skipping them).

    Raises
    ------
    BackendUnavailable
        The archive or one of its FMUs cannot be read, loaded or initialised; the reason is given.
    """
    try:
        with CoSimulation(ssp) as cosim:
            cosim.initialise()
    except Exception as exc:  # a zip, an FMU, a library: whatever it is, no fmu run can start
        raise BackendUnavailable(f"{ssp}: the FMU system cannot run: {exc}") from None


def prepare_output(spec: CampaignSpec, out_dir: Path, resume: bool) -> set[int]:
    """Create ``out_dir`` (keeping a copy of the campaign) and return the run ids already recorded.

    Raises
    ------
    ValueError
        ``out_dir`` holds results of another campaign, or results while ``resume`` is off.
    """
    out_dir = Path(out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise ValueError(f"{out_dir}: exists and is not a folder")
    out_dir.mkdir(parents=True, exist_ok=True)
    spec_copy, table = out_dir / SPEC_COPY_NAME, out_dir / TABLE_NAME
    done: set[int] = set()
    if table.exists():
        done = recorded_ids(read_table(table))
        if done and not resume:
            raise ValueError(f"{table}: already holds {len(done)} runs; pass --resume to continue "
                             "that campaign, or choose another --out")
        if spec_copy.exists():
            recorded = parse_campaign(json.loads(spec_copy.read_text()), source=str(spec_copy),
                                      base_dir=spec.base_dir)
            if recorded.fingerprint() != spec.fingerprint():
                raise ValueError(f"{spec_copy}: the results in {out_dir} are from a different "
                                 f"campaign than {spec.source} (their runs would not match); use "
                                 "another --out")
    spec_copy.write_text(json.dumps(spec.to_dict(), indent=2) + "\n")
    return done


def run_campaign(spec: CampaignSpec, out_dir: str | Path, *, scheduler: str | None = None,
                 workers: int = 2, resume: bool = False, limit: int | None = None,
                 progress: bool = True, batching: Batching | None = Batching()) -> CampaignProgress:
    """Run the campaign's missing runs on Dask and append each to ``out_dir/results.csv``.

    Parameters
    ----------
    spec : CampaignSpec
        The campaign.
    out_dir : str or Path
        Folder for the results table and a copy of the campaign.
    scheduler : str, optional
        Address of an existing Dask scheduler (``tcp://host:8786``). Without it a LocalCluster of
        ``workers`` single-threaded worker processes is started and stopped here.
    workers : int
        Worker processes of the LocalCluster (ignored with ``scheduler``).
    resume : bool
        Continue a table that already holds runs of this campaign (skipping them).
    limit : int, optional
        Run at most this many of the missing runs (in run-id order), e.g. to do a campaign in parts.
    progress : bool
        Show a progress bar on stderr.
    batching : Batching or None
        Simulate the core runs in lockstep batches, with forks, and the fmu runs that share a prefix in fork
        groups (the default; :mod:`.batches`), or, with None, each run alone. The table is the same either way
        (the fmu runs' bit for bit).

    Raises
    ------
    ValueError
        Unusable output folder, base scenario or preset; mismatching campaign on resume;
        another run into the same folder (:class:`~quav_ftc.campaign.lock.OutputBusy`).
    BackendUnavailable
        A run asks for a backend that is not available (checked before anything is written).
    """
    if workers < 1:
        raise ValueError(f"workers must be at least 1, got {workers}")
    if limit is not None and limit < 0:
        raise ValueError(f"limit must not be negative, got {limit}")
    out_dir = Path(out_dir)
    tasks = build_tasks(spec)
    backends = {task.row["backend"] for task in tasks}
    for backend in sorted(backends):
        require_backend(backend)
    with output_lock(out_dir):
        done = prepare_output(spec, out_dir, resume)
        ssp = fmu_archive(spec, out_dir) if "fmu" in backends else None
        if ssp is not None:
            check_archive(ssp)
            tasks = build_tasks(spec, ssp)
        pending = [task for task in tasks if task.row.run_id not in done]
        if limit is not None:
            pending = pending[:limit]
        statuses: Counter = Counter()
        table_path = out_dir / TABLE_NAME
        with ResultsTable(table_path) as table:
            if pending:
                with dask_client(scheduler, workers) as client:
                    execute_tasks(client, pending, table.append, statuses, progress=progress,
                                  label=spec.name, batching=batching)
    return CampaignProgress(table=table_path, total=len(tasks), skipped=len(done),
                            done=sum(statuses.values()), statuses=dict(statuses), ssp=ssp)


@contextmanager
def _workers_ignore_interrupts():
    """Start worker processes that ignore SIGINT (they inherit it), keeping this process's handler.

    A Ctrl-C reaches the whole process group: the client stops the cluster and the CLI reports
    "interrupted" in one line; the workers' own KeyboardInterrupt tracebacks (about 100 lines for
    two workers) would bury it.
    """
    try:
        previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    except ValueError:  # not the main thread: its handler is not ours to change
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


#: glibc's malloc settings for the local workers, in place of Dask's MALLOC_TRIM_THRESHOLD_=65536, which gives
#: freed memory back to the system at once: a batch allocates and frees the same arrays run after run (signals,
#: results, metrics), and memory given back is slow to get again where the host reclaims it (a virtual
#: machine's balloon: about 30 us per 4 KB page here, benchmarks/machine_limits.py). Arrays below 32 MiB come
#: from the heap and up to 1 GiB of it is kept: a batch of 50 s runs took 15-20 % less per run in a Dask worker
#: (docs/campaign.md).
WORKER_MALLOC_ENVIRON = {"MALLOC_TRIM_THRESHOLD_": str(2**30), "MALLOC_MMAP_THRESHOLD_": str(2**25)}


@contextmanager
def dask_client(scheduler: str | None = None, workers: int = 2):
    """A Dask client: on a new LocalCluster of ``workers`` single-threaded worker processes
    (closed on exit), or on the existing cluster at ``scheduler``.

    Raises
    ------
    ValueError
        The scheduler cannot be reached.
    """
    cluster = None
    if scheduler is None:
        # ":0": the scheduler's HTTP endpoint on a free port, so that clusters of other programs
        # on the default port 8787 neither clash nor warn.
        environ = {**dask.config.get("distributed.nanny.pre-spawn-environ", {}), **WORKER_MALLOC_ENVIRON}
        with _workers_ignore_interrupts(), dask.config.set({"distributed.nanny.pre-spawn-environ": environ}):
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                   dashboard_address=":0", silence_logs=logging.ERROR)
    try:
        client = Client(cluster) if cluster is not None else Client(scheduler, timeout="20s")
    except OSError as exc:
        if cluster is not None:
            cluster.close()
        raise ValueError(f"cannot reach the Dask scheduler at {scheduler}: {exc}") from exc
    try:
        yield client
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def execute_tasks(client, tasks: list[RunTask], record_sink, statuses: Counter | None = None, *,
                  progress: bool = False, label: str = "", batching: Batching | None = None) -> Counter:
    """Run ``tasks`` on ``client``'s cluster, handing each record to ``record_sink`` (e.g.
    :meth:`ResultsTable.append`) as soon as its run (its batch) finishes; returns the status counts.

    ``batching``: simulate the core runs in lockstep batches (:mod:`.batches`, the unit of work is then a
    batch); None: every run alone on the scalar simulator.
    """

    statuses = Counter() if statuses is None else statuses
    if batching is None:
        units = [[task] for task in tasks]
        futures = client.map(_execute_alone, units, pure=False)
    else:
        workers = max(1, sum(client.nthreads().values()))
        units = plan_batches(tasks, batching, workers)
        futures = client.map(execute_batch, units, pure=False, fork=batching.fork)
    by_key = {future.key: unit for future, unit in zip(futures, units)}
    with tqdm(total=len(tasks), desc=f"campaign {label}", unit="run", disable=not progress) as bar:
        for future in as_completed(futures):
            try:
                records = future.result()
            except Exception as exc:  # the worker died or the task could not be shipped
                records = [failed_record(task, exc) for task in by_key[future.key]]
            for record in records:
                record_sink(record)
                statuses[record["status"]] += 1
            bar.set_postfix(statuses, refresh=False)
            bar.update(len(records))
            future.release()
    return statuses


def _execute_alone(unit: list[RunTask]) -> list[dict]:
    """A unit of one run on the scalar path (:func:`execute_run`)."""
    return [execute_run(task) for task in unit]


def failed_record(task: RunTask, exc: BaseException) -> dict:
    """The table record of a run whose task never returned (e.g. its worker was killed)."""
    row = task.row
    return {"run_id": row.run_id, "sample": row.sample, "seed": row.seed, **row.values,
            "status": "failed", "reason": f"{type(exc).__name__}: {exc}", "success": 0}
