"""Batch sweeps: the tasks of a job (granslepc.jobs.spec) over MPI groups, each finished task journaled at once,
resumable, assembled into one HDF5 file (jobs.output.write_sweep).

One writer per output: rank 0 holds the lock OUT.lock (flock; host, pid and start time inside) for the whole
run; a second run on OUT is refused (JobError naming the holder) or, with ``wait=True``, waits for it.
The journal is the folder OUT.parts: job.toml (the job's text) and one task-NNNNNN.json per finished task,
each written atomically by its group's first rank. Each record carries its task (index, kind, params), the
sha256 of the job's text and the run that computed it (start time, host, ranks, code version, solver settings
and PETSc options). A job killed by the scheduler loses only its tasks in flight; ``resume=True`` checks every
record against its task (damaged or foreign records are moved to OUT.parts/rejected/ with a warning and
recomputed; records of another code version or other settings are refused unless ``accept_changes``), runs
the tasks without a sound record and assembles the same file as an uninterrupted run, whose provenance lists
every run that contributed. The journal is removed once OUT is written.
"""
from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import json
import logging
import os
import re
import shutil
import time
import traceback

import numpy as np

from .. import files, parallel
from ..flows import guesses, inverse
from ..flows.baseflow import NoSteadyFlow
from ..io import netcdf
from ..numerics import petsc
from ..studies import critical, dispersion, marginal_curve, oblique, onset
from ..version import __version__
from .output import write_sweep
from .spec import STATUS, Job, JobError, Task

log = logging.getLogger(__name__)



LOCK_POLL = 5.0    # seconds between two looks at a held lock (wait=True)
TASK_FILE = re.compile(r"task-(\d{6})\.json")


def journal_dir(output: str) -> str:
    return output + ".parts"


def lock_path(output: str) -> str:
    return output + ".lock"


def _task_path(output, index):
    return os.path.join(journal_dir(output), f"task-{index:06d}.json")


def _flow_of(job: Job, task: Task):
    p = task.params
    if "h" in p:
        return inverse.solve(job.material, p["h"], p["nubar"])
    from ..flows.baseflow import solve
    return solve(job.material, p["theta"], p["nu_wall"])


def _pairs(values):
    return [[float(v.real), float(v.imag)] for v in np.ravel(values)]


def _channel_modes(job: Job, task: Task, comm) -> dict:
    """A [channel] task's record: its flow, the modes nearest [channel] near (sigma, error, kind code of
    channel.KINDS), the two resolutions' sizes, and its status (not converged where a mode is unresolved)."""
    from ..stability import channel
    c = job.channel
    flow = _flow_of(job, task)
    problem = channel.ChannelProblem(flow, task.params["width"], c.kx, c.sidewalls, job.problem.gravity,
                                     job.problem.dissipation)
    result = channel.solve(problem, c.n_y, c.n_z, c.near, c.nev, dataclasses.replace(job.settings,
                                                                                   sigma_tol=c.sigma_tol), comm)
    modes = result.modes
    record = {"flow": flow.summary(), "sigma": _pairs([m.sigma for m in modes]), "error": [m.error for m in modes],
              "mode_kind": [channel.KINDS.index(m.kind) for m in modes], "resolutions": result.sizes,
              "status": "done"}
    unresolved = [m for m in modes if m.kind != "physical"]
    if not modes:
        record.update(status="not converged", message=f"no eigenvalue near {c.near} at n_y {c.n_y}, n_z {c.n_z}")
    elif unresolved:
        record.update(status="not converged", message=f"{len(unresolved)} of {len(modes)} mode(s) unresolved at "
                      f"n_y {c.n_y}, n_z {c.n_z}: errors {', '.join(f'{m.error:.2g}' for m in unresolved)} "
                      f"above sigma_tol {c.sigma_tol:g} max(|sigma|, {job.settings.sigma_floor:g})")
    return record


def execute(job: Job, task: Task, comm) -> dict:
    """The record of one task (plain JSON data); failures are recorded, never raised."""
    start = time.perf_counter()
    record = {"index": task.index, "kind": task.kind, "params": task.params}
    try:
        if task.kind == "flow":
            flow = _flow_of(job, task)
            record["flow"] = flow.summary()
            if job.kx is None:
                d = dispersion.compute(flow, job.k, nev=job.nev, problem=job.problem, settings=job.settings,
                                       comm=comm)
                best = d.most_dangerous
            else:
                d = oblique.compute(flow, job.kx, job.k, job.problem, nev=job.nev, settings=job.settings,
                                    comm=comm)
                best = {**d.most_dangerous, "transverse": d.transverse}
            record.update(sigma=_pairs(d.sigma), error=d.error.ravel().tolist(),
                          mode_kind=dispersion.codes(d.kind).ravel().tolist(),
                          n=d.n.ravel().tolist(), most_dangerous=best)
            why = dispersion.unresolved(d)
            record["status"] = "not converged" if why else "done"
            if why:
                record["message"] = why
        elif task.kind == "channel":
            record.update(_channel_modes(job, task, comm))
        elif task.kind == "follow":
            curve = marginal_curve.follow(job.material, task.params["start"], task.params["h"], job.problem,
                                          nev=job.marginal_nev, check=job.marginal_check, settings=job.settings,
                                          comm=comm)
            record["curve"] = curve
            lost = [r["lost"] for r in curve if "lost" in r]
            record["status"] = "done" if len(curve) > len(lost) else "not converged"
            if lost:
                record["message"] = f"lost at h = {curve[-1]['h']:g}: {lost[0]}"
        elif task.kind == "onset":
            hs, window, n_scan, nev = job.onset
            o = onset.onset(job.material_of(task), task.params["h"], job.problem, nev=nev, n_scan=n_scan,
                            window=window, settings=job.settings, comm=comm)
            record["onset"] = o.to_dict()   # its own key: the onset's "kind" is its mode's
            record["status"] = {"no steady flow": "no steady flow", "unresolved": "not converged"}.get(o.verdict,
                                                                                                      "done")
            if o.unrated:
                record["message"] = critical.unrated_text(o.unrated) + (
                    ": below the lowest unstable theta found, the onset is not established" if o.verdict ==
                    "unresolved" else ": above the onset, which stands")
        else:
            c = critical.along_thickness(job.material, task.params["h"], job.problem, nev=job.critical_nev,
                                         n_scan=job.n_scan, window=job.nubar_window, settings=job.settings,
                                         comm=comm)
            record.update(c.summary())
            record["status"] = "no steady flow" if c.verdict == "no steady flow" else \
                "not converged" if c.unrated else "done"
            if c.unrated:
                record["message"] = critical.unrated_text(c.unrated) + ": G unknown there, a margin beside them may be missed"
    except NoSteadyFlow as exc:
        record.update(status="no steady flow", message=str(exc))
    except Exception as exc:   # recorded for this task; the sweep goes on
        log.error("task %d failed: %s", task.index, exc)
        record.update(status="failed", message=f"{type(exc).__name__}: {exc}",
                      traceback=traceback.format_exc(limit=8))
    record["seconds"] = time.perf_counter() - start
    return record


def _plain(value):
    """value as the journal stores it (JSON: tuples become lists, non-finite numbers None)."""
    return json.loads(json.dumps(netcdf.finite(value), default=str))


def job_hash(job: Job) -> str:
    return hashlib.sha256(job.text.encode()).hexdigest()


def _this_run(job: Job, lock: dict, ranks: int, petsc_options: dict) -> dict:
    """What identifies the run in each record it writes: start time, host, pid, ranks, code version and
    the settings its results depend on (the job's solver and problem, PETSc options)."""
    return _plain({"started": lock["started"], "host": lock["host"], "pid": lock["pid"], "ranks": ranks,
                   "version": {"granslepc": __version__, "git_commit": netcdf.git_commit()},
                   "settings": {"solver": dataclasses.asdict(job.settings),
                                "problem": dataclasses.asdict(job.problem), "petsc_options": petsc_options}})


def _write_record(output, task, record, digest, run):
    text = json.dumps(netcdf.finite({**record, "job_sha256": digest, "run": run}), default=str)
    files.atomic_write(_task_path(output, task.index), text.encode())


def _check(job: Job, path: str, digest: str):
    """(the record of the journal file `path`, None), or (None, why it is rejected)."""
    index = int(TASK_FILE.fullmatch(os.path.basename(path)).group(1))
    try:
        with open(path, "rb") as fh:
            record = json.loads(fh.read().decode())
    except (OSError, ValueError) as exc:   # unreadable, not UTF-8, not JSON (truncated, empty, garbled)
        return None, f"damaged ({type(exc).__name__}: {exc})"
    if not isinstance(record, dict) or not {"index", "kind", "params", "status"} <= set(record):
        return None, "damaged (not a task record)"
    tasks = job.tasks
    if record["index"] != index or index >= len(tasks):
        return None, f"foreign (the record of task {record['index']!r} of a job of {len(tasks)} tasks)"
    task = tasks[index]
    if record["kind"] != task.kind or record["params"] != _plain(task.params):
        return None, (f"foreign (a {record['kind']} task at {record['params']}, not this job's {task.kind} task "
                      f"at {_plain(task.params)})")
    if record.get("job_sha256", digest) != digest:
        return None, "foreign (computed for another job file)"
    return record, None


def _journaled(job: Job, output: str, indices=None) -> dict:
    """index -> record of the sound journal files (those of `indices`, or all); the damaged and foreign ones
    are moved to OUT.parts/rejected/ with a warning naming them."""
    folder = journal_dir(output)
    names = sorted(n for n in os.listdir(folder) if TASK_FILE.fullmatch(n)) if os.path.isdir(folder) else []
    if indices is not None:
        names = [n for n in names if int(TASK_FILE.fullmatch(n).group(1)) in set(indices)]
    digest, out = job_hash(job), {}
    for name in names:
        path = os.path.join(folder, name)
        record, why = _check(job, path, digest)
        if record is not None:
            out[record["index"]] = record
            continue
        rejected = os.path.join(folder, "rejected")
        os.makedirs(rejected, exist_ok=True)
        target = os.path.join(rejected, name)
        count = 0
        while os.path.lexists(target):
            count += 1
            target = os.path.join(rejected, f"{name}.{count}")
        os.replace(path, target)
        log.warning("journal record %s is %s: moved to %s, its task runs again", path, why, target)
    return out


def _differences(then, now) -> list:
    if not isinstance(then, dict):
        return [f"unknown (a record without it; now {now})"]
    return [f"{key} {then.get(key)!r} (now {now.get(key)!r})" for key in sorted(set(then) | set(now))
            if then.get(key) != now.get(key)]


def _refuse_changes(records, run: dict, accept: bool, folder: str) -> None:
    """JobError where records were computed by another code version or with other settings (unless accept:
    then a warning; the provenance records their runs)."""
    changed, said = [], []
    for record in records:
        then = record.get("run") or {}
        lines = [f"{key}: {line}" for key in ("version", "settings") if then.get(key) != run[key]
                 for line in _differences(then.get(key), run[key])]
        if lines:
            changed.append(record["index"])
            said.extend(line for line in lines if line not in said)
    if not changed:
        return
    what = (f"{len(changed)} record(s) of the journal {folder!r} were computed with another code version or other "
            f"settings: {'; '.join(said)}")
    if not accept:
        raise JobError(f"{what}. Resume with the same version and settings, or --resume --accept-changes to "
                       "keep them (recorded in the file's provenance)")
    log.warning("%s: kept (--accept-changes)", what)


def _remove_stale(output: str, since: float) -> None:
    """Remove the temporary files of killed writes of OUT and of its journal older than `since` (the lock)."""
    places = ((os.path.dirname(os.path.abspath(output)), files.temporaries(output)), (journal_dir(output), "."))
    for folder, prefix in places:
        for name in sorted(os.listdir(folder)) if os.path.isdir(folder) else ():
            path = os.path.join(folder, name)
            if name.startswith(prefix) and files.TEMP_MARK in name and os.lstat(path).st_mtime < since:
                os.unlink(path)
                log.warning("removed %s, the temporary file of a killed write", path)


def prepare(job: Job, output: str, resume: bool, run: dict, accept_changes: bool = False, since: float | None = None):
    """Check the output and the journal (rank 0, under the lock taken at `since`); (the tasks still to run,
    index -> record of the sound journaled tasks)."""
    folder = journal_dir(output)
    if accept_changes and not resume:
        raise JobError("--accept-changes goes with --resume: it keeps journaled tasks computed with other settings")
    _remove_stale(output, time.time() if since is None else since)
    if not resume and (os.path.exists(output) or os.path.exists(folder)):
        raise JobError(f"{output!r} or its journal {folder!r} exists: --resume completes it, or remove it")
    if resume and os.path.exists(output) and not os.path.exists(folder):
        raise JobError(f"{output!r} is complete (no journal {folder!r} to resume)")
    spec = os.path.join(folder, "job.toml")
    if resume and os.path.isdir(folder):
        if not os.path.exists(spec):
            log.warning("the journal %r has no job.toml: rebuilt from this job file; its records are checked "
                        "against this job (sha256 %s)", folder, job_hash(job))
        else:
            with open(spec, "rb") as fh:
                if fh.read() != job.text.encode():
                    raise JobError(f"the journal {folder!r} belongs to another job file: resume with the same file")
    files.atomic_write(spec, job.text.encode())
    done = _journaled(job, output)
    _refuse_changes(done.values(), run, accept_changes, folder)
    return [t for t in job.tasks if t.index not in done], done


def _contributors(records: dict, run: dict) -> list:
    """Every run that contributed to `records` (with the indices of its tasks), and this one (which wrote the
    file), by start time."""
    runs = {}
    for index, record in sorted(records.items()):
        who = record.get("run") or {"started": "unknown (a record without its run)"}
        runs.setdefault(json.dumps(who, sort_keys=True), {**who, "tasks": []})["tasks"].append(index)
    runs.setdefault(json.dumps(run, sort_keys=True), {**run, "tasks": []})
    return sorted(runs.values(), key=lambda r: str(r.get("started")))


def _locked(output: str, wait: bool, held: contextlib.ExitStack) -> dict:
    os.makedirs(os.path.dirname(os.path.abspath(output)), exist_ok=True)
    try:
        return held.enter_context(files.lock(lock_path(output), wait=wait, poll=LOCK_POLL))
    except files.Locked as exc:
        raise JobError(f"another run is writing {output!r}: {exc} (--wait waits for it to end)") from None


def run(job: Job, output: str, comm=None, ranks_per_task: int = 1, resume: bool = False,
        provenance: dict | None = None, wait: bool = False, accept_changes: bool = False) -> dict | None:
    """Run the job's remaining tasks over the ranks of `comm` and write OUT (rank 0, which holds OUT's lock
    throughout); rank 0 returns the counts of the tasks' statuses, the other ranks None."""
    provenance = provenance or {}
    size = comm.Get_size() if comm is not None else 1
    kept = {}

    def start():
        lock = _locked(output, wait, held)
        this = _this_run(job, lock, size, provenance.get("petsc_options", {}))
        todo, done = prepare(job, output, resume, this, accept_changes, since=lock["since"])
        kept.update(done)
        return todo, this

    with contextlib.ExitStack() as held:
        todo, this = parallel.on_root(start, comm)
        # the inverse map's guess table of each material, built by all ranks together (in task order: the same on
        # every rank)
        for material in dict.fromkeys(job.material_of(task) for task in todo if "h" in task.params):
            guesses.share_table(material, comm)
        todo = sorted(todo, key=_expected_cost, reverse=True)
        log.info("%d task(s) of %d to run", len(todo), len(job.tasks))
        digest = job_hash(job)
        parallel.dynamic(lambda task, group: execute(job, task, petsc.communicator(group)), todo, comm, ranks_per_task,
                      on_done=lambda task, record: _write_record(output, task, record, digest, this), label="sweep")
        if comm is not None and comm.Get_rank() != 0:
            return None
        records = {**kept, **_journaled(job, output, [t.index for t in todo])}
        _warn_failures(records)
        try:
            write_sweep(output, job, records, {**provenance, "runs": _contributors(records, this)})
        except OSError as exc:
            if exc.errno in files.DISK_FULL:
                raise OSError(exc.errno, f"{exc.strerror}; the journal {journal_dir(output)} is intact: free "
                                         "space and run again with --resume") from None
            raise
        shutil.rmtree(journal_dir(output))
    return {status: sum(r["status"] == status for r in records.values()) for status in STATUS}


def _warn_failures(records: dict, shown: int = 3) -> None:
    """One warning with the count of failed tasks and their first `shown` distinct messages."""
    failed = [r.get("message", "") for r in records.values() if r["status"] == "failed"]
    if failed:
        log.warning("%d of %d task(s) failed: %s", len(failed), len(records),
                    " | ".join(list(dict.fromkeys(failed))[:shown]))


def _expected_cost(task: Task) -> float:
    """A rough cost order, to hand out the longest tasks first (the job then ends with short ones): a
    critical search (or an onset) costs tens of dispersion relations, and thicker flows cost more; a followed
    branch costs about two dispersion relations per thickness."""
    if task.kind == "follow":
        return 2.0 * len(task.params["h"]) * task.params["start"]["h"]
    return (100.0 if task.kind in ("critical", "onset") else 1.0) * task.params.get("h", 10.0)
