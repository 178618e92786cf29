"""Batch jobs under faults (issue 22): one writer per output (a lock naming its holder, --wait, a stale lock
taken over), a journal that checks itself (damaged and foreign records moved aside and recomputed, changed
settings or versions refused unless accepted, a lost job.toml rebuilt, stale temporaries removed), outputs
refused before computing (devices, folders, fifos, trailing slashes, names too long), a full disk, the umask,
SIGHUP, SIGQUIT and SIGKILL during the final write; one rank of a real 2-rank sweep killed at random times, then
resumed to the uninterrupted file.

The tasks are computed by `fake_execute`, whose numbers are a function of each task's parameters: fast, and a
record placed at another task's grid point changes the file."""
import errno
import json
import logging
import os
import random
import re
import secrets
import signal
import socket
import subprocess
import sys
import textwrap
import threading
import time

import numpy as np
import pytest

from conftest import POINT_B, clean_env, mpirun, signal_one_rank
from granslepc import files
from granslepc.cli import commands
from granslepc.io import netcdf, results
from granslepc.jobs import runner
from test_sweep import JOB

TESTS = os.path.dirname(os.path.abspath(__file__))
GRID = JOB.replace("theta = [", "theta = [21.0, ").replace("nu_wall = [", "nu_wall = [0.03, 0.04, ")   # 2 x 4
VARIABLES = ("sigma", "error", "kind", "n", "status", "message", "theta_deg", "nu_wall_value", "k_max",
             "growth_max", "frequency_max")


def fake_execute(work, task, comm):
    """A record of batch.execute's form whose numbers depend on the task's parameters."""
    theta, nu = task.params["theta"], task.params["nu_wall"]
    size = len(work.k) * work.nev
    sigma = (theta * 1e-3 + nu) * np.arange(1, size + 1) + 1j * theta * 1e-2
    return {"index": task.index, "kind": task.kind, "params": task.params,
            "flow": {"theta_deg": theta, "nu_wall": nu, "h": theta / 2, "nubar": 2 * nu},
            "sigma": runner._pairs(sigma), "error": [1e-9 * theta] * size, "mode_kind": [0] * size, "n": [400] * size,
            "most_dangerous": {"k": float(work.k[0]), "re": nu, "im": theta}, "status": "done", "seconds": 0.0}


@pytest.fixture
def computed(monkeypatch):
    """batch.execute replaced by fake_execute; the list of the task indices computed."""
    done = []

    def execute(work, task, comm):
        done.append(task.index)
        return fake_execute(work, task, comm)
    monkeypatch.setattr(runner, "execute", execute)
    return done


@pytest.fixture
def sweep(tmp_path, computed):
    """(job path, run(output, *options) -> exit code) over the 2 x 4 grid."""
    path = tmp_path / "job.toml"
    path.write_text(GRID)
    return path, lambda out, *options: commands.main(["sweep", str(path), "-o", str(out), "--quiet", *options])


@pytest.fixture
def whole(sweep, tmp_path, computed):
    """The file of an uninterrupted run."""
    out = tmp_path / "whole.h5"
    assert sweep[1](out) == 0 and sorted(computed) == list(range(8))
    computed.clear()
    return out


def assert_same(a, b):
    with results.open(str(a)) as x, results.open(str(b)) as y:
        for name in VARIABLES:
            assert x[name].values.tolist() == y[name].values.tolist() or \
                np.array_equal(x[name].values, y[name].values, equal_nan=True), name


def journal_of_a_failed_write(sweep, out, monkeypatch, capsys):
    """Run the job to a full disk at the final write: exit 1, one line; the journal holds every task."""
    real = files._write_all

    def full(fd, data):
        if bytes(data[:4]) == b"\x89HDF":
            os.write(fd, bytes(data[:1000]))
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        real(fd, data)
    monkeypatch.setattr(files, "_write_all", full)
    capsys.readouterr()
    assert sweep[1](out) == 1
    monkeypatch.setattr(files, "_write_all", real)
    return capsys.readouterr().err


def test_a_full_disk_is_one_line_the_journal_intact_and_resume_completes(sweep, whole, tmp_path, monkeypatch,
                                                                         capsys, computed):
    out = tmp_path / "out.h5"
    err = journal_of_a_failed_write(sweep, out, monkeypatch, capsys)
    assert re.sub(r"\(\d+ bytes\)", "(N bytes)", err) == (
        f"granslepc: error: No space left on device: cannot write {out} (N bytes); the journal {out}.parts is intact: "
        "free space and run again with --resume\n"), err
    assert not out.exists() and not [n for n in os.listdir(tmp_path) if ".tmp-" in n or n.endswith(".lock")]
    parts = runner.journal_dir(str(out))
    assert sorted(n for n in os.listdir(parts) if n.startswith("task-")) == [f"task-{i:06d}.json" for i in range(8)]
    computed.clear()
    assert sweep[1](out, "--resume") == 0 and computed == [] and not os.path.exists(parts)
    assert_same(out, whole)


def test_damaged_and_foreign_records_are_moved_aside_and_recomputed(sweep, whole, tmp_path, monkeypatch, capsys,
                                                                    computed, caplog):
    out = tmp_path / "out.h5"
    journal_of_a_failed_write(sweep, out, monkeypatch, capsys)
    parts = runner.journal_dir(str(out))
    path = [os.path.join(parts, f"task-{i:06d}.json") for i in range(8)]
    text = [open(p).read() for p in path]
    record = [json.loads(t) for t in text]
    open(path[0], "w").write(text[0][:len(text[0]) // 2])                        # truncated
    open(path[1], "w").close()                                                   # empty
    open(path[2], "wb").write(b"\xff\xfe garbled \x00")                          # not text
    open(path[3], "w").write(text[4])                                            # another task's record
    record[5]["params"]["nu_wall"] = 0.05                                        # another grid point
    open(path[5], "w").write(json.dumps(record[5]))
    record[6]["job_sha256"] = "0" * 64                                           # another job file
    open(path[6], "w").write(json.dumps(record[6]))
    os.unlink(path[7])                                                           # never finished
    computed.clear()
    with caplog.at_level(logging.WARNING, logger="granslepc"):
        assert sweep[1](out, "--resume") == 0
    assert sorted(computed) == [0, 1, 2, 3, 5, 6, 7]
    warned = [r.getMessage() for r in caplog.records if "moved to" in r.getMessage()]
    for i, why in ((0, "damaged (JSONDecodeError"), (1, "damaged (JSONDecodeError"), (2, "damaged (UnicodeDecodeError"),
                   (3, "foreign (the record of task 4"), (5, "foreign (a flow task at"),
                   (6, "foreign (computed for another job file)")):
        assert any(m.startswith(f"journal record {path[i]} is {why}") for m in warned), (i, warned)
    assert len(warned) == 6
    assert_same(out, whole)
    with results.open(str(out)) as ds:
        runs = json.loads(ds.attrs["runs"])
    assert [r["tasks"] for r in runs] == [[4], [0, 1, 2, 3, 5, 6, 7]]
    assert all(r["host"] == socket.gethostname() and r["ranks"] == 1 and r["version"]["granslepc"] for r in runs)


def test_rejected_records_are_kept_in_the_journal(sweep, tmp_path, monkeypatch, capsys, computed):
    """What --resume moves aside stays under OUT.parts/rejected/ (until the job completes)."""
    out = tmp_path / "out.h5"
    journal_of_a_failed_write(sweep, out, monkeypatch, capsys)
    parts = runner.journal_dir(str(out))
    open(os.path.join(parts, "task-000002.json"), "w").write("{")
    def interrupted(*args):
        raise KeyboardInterrupt
    monkeypatch.setattr(runner, "write_sweep", interrupted)
    assert sweep[1](out, "--resume") == 130 and computed[-1:] == [2]
    assert os.listdir(os.path.join(parts, "rejected")) == ["task-000002.json"]
    assert open(os.path.join(parts, "rejected", "task-000002.json")).read() == "{"


@pytest.mark.parametrize("change, said", [
    ("version", "version: git_commit"), ("settings", "settings: petsc_options {'eps_tol': '1e-06'} (now {})")])
def test_a_resume_with_another_version_or_settings_is_refused_unless_accepted(sweep, whole, tmp_path, monkeypatch,
                                                                              capsys, computed, change, said):
    out = tmp_path / "out.h5"
    journal_of_a_failed_write(sweep, out, monkeypatch, capsys)
    parts = runner.journal_dir(str(out))
    first = os.path.join(parts, "task-000000.json")
    for name in os.listdir(parts):   # records 1-7 were computed by "another run" of this very code
        if name.startswith("task-") and name != "task-000000.json":
            os.unlink(os.path.join(parts, name))
    if change == "version":
        monkeypatch.setattr(netcdf, "git_commit", lambda: "0123abcd")
    else:
        record = json.loads(open(first).read())
        record["run"]["settings"]["petsc_options"] = {"eps_tol": "1e-06"}
        open(first, "w").write(json.dumps(record))
    computed.clear()
    assert sweep[1](out, "--resume") == 2 and computed == []
    err = capsys.readouterr().err
    assert "1 record(s) of the journal" in err and said in err and "--accept-changes" in err, err
    assert not os.path.exists(runner.lock_path(str(out))) and os.path.exists(first)
    assert sweep[1](out, "--accept-changes") == 2 and "goes with --resume" in capsys.readouterr().err
    assert sweep[1](out, "--resume", "--accept-changes") == 0 and sorted(computed) == list(range(1, 8))
    assert_same(out, whole)
    with results.open(str(out)) as ds:
        runs = json.loads(ds.attrs["runs"])
    assert [r["tasks"] for r in runs] == [[0], list(range(1, 8))] and runs[0] != runs[1]
    key = "version" if change == "version" else "settings"
    assert runs[0][key] != runs[1][key] and {k: v for k, v in runs[0].items() if k not in (key, "tasks", "started")} \
        == {k: v for k, v in runs[1].items() if k not in (key, "tasks", "started")}


def test_a_journal_without_job_toml_is_rebuilt_and_stale_temporaries_removed(sweep, whole, tmp_path, monkeypatch,
                                                                             capsys, computed, caplog):
    out = tmp_path / "out.h5"
    journal_of_a_failed_write(sweep, out, monkeypatch, capsys)
    parts = runner.journal_dir(str(out))
    os.unlink(os.path.join(parts, "job.toml"))
    os.unlink(os.path.join(parts, "task-000003.json"))
    past = time.time() - 3600
    stale = [tmp_path / ".out.h5.tmp-abcd1234", os.path.join(parts, ".task-000003.json.tmp-x1y2z3w4"),
             os.path.join(parts, ".job.toml.tmp-x1y2z3w4")]
    other = tmp_path / ".whole.h5.tmp-abcd1234"   # another output's
    for p in stale + [other]:
        open(p, "wb").write(b"\0" * 4096)
        os.utime(p, (past, past))
    computed.clear()
    with caplog.at_level(logging.WARNING, logger="granslepc"):
        assert sweep[1](out, "--resume") == 0
    assert computed == [3] and other.exists() and not any(os.path.exists(p) for p in stale)
    said = " ".join(r.getMessage() for r in caplog.records)
    assert "has no job.toml: rebuilt" in said and said.count("the temporary file of a killed write") == 3
    assert_same(out, whole)


def _holder(job_path, out, release):
    """A sweep in a subprocess that holds OUT's lock until the file `release` exists."""
    script = textwrap.dedent(f"""
        import os, sys, time
        sys.path.insert(0, {TESTS!r})
        import test_batch_faults as t
        from granslepc.jobs import runner as batch; from granslepc.cli import commands as cli
        def held(work, task, comm):
            while not os.path.exists({str(release)!r}):
                time.sleep(0.05)
            return t.fake_execute(work, task, comm)
        batch.execute = held
        sys.exit(cli.main(["sweep", {str(job_path)!r}, "-o", {str(out)!r}, "--quiet"]))
    """)
    (release.parent / "holder.py").write_text(script)   # a file: under -c, PETSc would take "-c" for an option
    proc = subprocess.Popen([sys.executable, str(release.parent / "holder.py")], env={**clean_env(), "PYTHONPATH": os.path.dirname(TESTS)},
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    lock, deadline = runner.lock_path(str(out)), time.time() + 120
    while time.time() < deadline and proc.poll() is None:
        if os.path.exists(lock) and os.path.getsize(lock) > 0:
            return proc
        time.sleep(0.05)
    pytest.fail(f"the first sweep took no lock: {proc.communicate()[1]}")


@pytest.mark.slow
def test_a_second_writer_is_refused_naming_the_holder_or_waits(sweep, whole, tmp_path, monkeypatch, capsys,
                                                               computed, caplog):
    out, release = tmp_path / "out.h5", tmp_path / "release"
    first = _holder(sweep[0], out, release)
    try:
        for options in ((), ("--resume",)):
            capsys.readouterr()
            assert sweep[1](out, *options) == 2
            err = capsys.readouterr().err
            assert f"held by pid {first.pid} on host {socket.gethostname()}" in err and "--wait" in err, err
        assert computed == [] and first.poll() is None
        monkeypatch.setattr(runner, "LOCK_POLL", 0.1)
        threading.Timer(1.0, release.touch).start()
        assert sweep[1](out, "--resume", "--wait") == 2   # the first completed the file meanwhile
        assert "is complete" in capsys.readouterr().err
        waiting = [r for r in caplog.records if r.getMessage().startswith("waiting for")]
        assert len(waiting) == 1 and waiting[0].levelname == "WARNING", waiting   # shown under --quiet
        assert f"held by pid {first.pid} on host {socket.gethostname()}" in waiting[0].getMessage()
    finally:
        release.touch()
        assert first.wait(timeout=120) == 0, first.stderr.read()
    assert computed == [] and not os.path.exists(runner.lock_path(str(out)))
    assert_same(out, whole)


def test_a_stale_lock_of_a_killed_run_is_taken_over_with_a_warning(sweep, whole, tmp_path, caplog):
    out = tmp_path / "out.h5"
    gone = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    dead = int(gone.stdout)
    open(runner.lock_path(str(out)), "w").write(json.dumps({"host": socket.gethostname(), "pid": dead,
                                                          "started": "2026-01-01T00:00:00+00:00"}))
    with caplog.at_level(logging.WARNING, logger="granslepc"):
        assert sweep[1](out) == 0
    assert any(f"took over the stale lock {out}.lock of pid {dead}" in r.getMessage() for r in caplog.records)
    assert not os.path.exists(runner.lock_path(str(out)))
    assert_same(out, whole)


def test_the_lock_names_its_holder_and_is_exclusive(tmp_path):
    path = str(tmp_path / "x.lock")
    with files.lock(path) as held:
        record = json.loads(open(path).read())
        assert record == held and record["pid"] == os.getpid() and record["host"] == socket.gethostname()
        with pytest.raises(files.Locked, match=f"held by pid {os.getpid()} on host"):
            with files.lock(path):
                pass
    assert not os.path.exists(path)


def _fifo(tmp_path):
    os.mkfifo(tmp_path / "fifo")
    return str(tmp_path / "fifo")


@pytest.mark.parametrize("target, said", [
    (lambda tmp: "/dev/null", "exists and is not a regular file"),
    (_fifo, "exists and is not a regular file"),
    (lambda tmp: str(tmp / "folder"), "is a folder"),
    (lambda tmp: str(tmp / "out.h5") + "/", "ends with a slash"),
    (lambda tmp: str(tmp / ("x" * (os.pathconf(tmp, "PC_NAME_MAX") - files.TEMP_OVERHEAD + 1))), "bytes long; at most"),
])
def test_outputs_that_cannot_be_written_are_refused_before_computing(sweep, tmp_path, capsys, computed, target,
                                                                      said):
    (tmp_path / "folder").mkdir()
    out = target(tmp_path)
    before = sorted(os.listdir(tmp_path))
    assert sweep[1](out) == 2 and computed == []
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and said in err, err
    assert sorted(os.listdir(tmp_path)) == before
    assert os.path.exists("/dev/null") and not os.path.isfile("/dev/null")


def test_a_name_at_the_limit_is_accepted(sweep, whole, tmp_path):
    out = tmp_path / ("x" * (os.pathconf(tmp_path, "PC_NAME_MAX") - files.TEMP_OVERHEAD))
    assert sweep[1](out) == 0
    assert_same(out, whole)


@pytest.mark.parametrize("mask, mode", [(0o022, 0o644), (0o077, 0o600), (0o002, 0o664)])
def test_files_are_created_with_the_umask(tmp_path, mask, mode):
    old = os.umask(mask)
    try:
        files.atomic_write(str(tmp_path / "a"), b"x")
        with files.lock(str(tmp_path / "b.lock")):
            lock_mode = os.stat(tmp_path / "b.lock").st_mode & 0o777
    finally:
        os.umask(old)
    assert os.stat(tmp_path / "a").st_mode & 0o777 == mode and lock_mode == mode


def test_sweep_output_and_journal_are_readable_by_others(sweep, tmp_path, monkeypatch, capsys):
    old = os.umask(0o022)
    try:
        out = tmp_path / "out.h5"
        journal_of_a_failed_write(sweep, out, monkeypatch, capsys)
        parts = runner.journal_dir(str(out))
        modes = {os.stat(os.path.join(parts, n)).st_mode & 0o777 for n in os.listdir(parts)}
        assert sweep[1](out, "--resume") == 0
    finally:
        os.umask(old)
    assert modes == {0o644} and os.stat(out).st_mode & 0o777 == 0o644


@pytest.mark.slow
@pytest.mark.parametrize("signum, code", [(signal.SIGHUP, 129), (signal.SIGQUIT, 131), (signal.SIGKILL, -9)])
def test_a_signal_during_the_final_write_leaves_no_temporary_after_the_next_run(sweep, whole, tmp_path, signum,
                                                                               code, computed, caplog):
    """SIGHUP and SIGQUIT remove the temporary file on the way out; SIGKILL cannot, and leaves the lock too:
    the next run removes the one and takes over the other."""
    out = tmp_path / "out.h5"
    script = textwrap.dedent(f"""
        import os, sys, time
        sys.path.insert(0, {TESTS!r})
        import test_batch_faults as t
        from granslepc.jobs import runner as batch; from granslepc.cli import commands as cli; from granslepc import files
        batch.execute = t.fake_execute
        real = files._write_all
        def interrupted(fd, data):
            if bytes(data[:4]) == b"\\x89HDF":
                os.write(fd, bytes(data[:1000]))
                os.kill(os.getpid(), {int(signum)})
                time.sleep(30)
            real(fd, data)
        files._write_all = interrupted
        sys.exit(cli.main(["sweep", {str(sweep[0])!r}, "-o", {str(out)!r}, "--quiet"]))
    """)
    (tmp_path / "interrupted.py").write_text(script)
    r = subprocess.run([sys.executable, str(tmp_path / "interrupted.py")], env={**clean_env(), "PYTHONPATH": os.path.dirname(TESTS)},
                       capture_output=True, text=True, timeout=120)
    parts = runner.journal_dir(str(out))
    left = sorted(n for n in os.listdir(tmp_path) + os.listdir(parts) if ".tmp-" in n or n.endswith(".lock"))
    if signum == signal.SIGKILL:
        assert r.returncode == code and len(left) == 2 and left[0].startswith(files.temporaries(str(out))) \
            and left[1] == "out.h5.lock", (r.stderr, left)
        assert os.path.getsize(tmp_path / left[0]) == 1000
    else:
        assert r.returncode == code and f"terminated by {signal.Signals(signum).name}" in r.stderr, r.stderr
        assert left == []
    assert not out.exists() and sorted(n for n in os.listdir(parts) if n.startswith("task-")) == \
        [f"task-{i:06d}.json" for i in range(8)]
    with caplog.at_level(logging.WARNING, logger="granslepc"):
        assert sweep[1](out, "--resume") == 0 and computed == []
    said = [m.getMessage() for m in caplog.records]
    if signum == signal.SIGKILL:
        assert f"removed {tmp_path / left[0]}, the temporary file of a killed write" in said, said
        assert any(m.startswith(f"took over the stale lock {out}.lock") for m in said), said
    assert [n for n in os.listdir(tmp_path) if ".tmp-" in n or n.endswith(".lock")] == []
    assert_same(out, whole)


FAULT_JOB = f"""
[flows]
theta = [21.0, {POINT_B[0]!r}]
nu_wall = [0.05, {POINT_B[1]!r}]
[modes]
k = [0.15, 0.25]
nev = 1
[solver]
n = 100
n_max = 150
sigma_tol = 1e-3
scout_n = 80
"""
KILLS = 20


def assert_same_data(a, b):
    """Every variable (data and coordinates) of the result files a and b equal: text exactly, numbers to 1e-12."""
    with results.open(str(a)) as x, results.open(str(b)) as y:
        assert sorted(x.variables) == sorted(y.variables)
        for name in x.variables:
            u, v = x[name].values, y[name].values
            if u.dtype.kind in "OSU":
                assert u.tolist() == v.tolist(), name
            else:
                np.testing.assert_allclose(u, v, rtol=1e-12, atol=0, equal_nan=True, err_msg=name)


def _sweep_2(job_path, out, *options):
    return subprocess.run(mpirun("-m", "granslepc", "sweep", str(job_path), "-o", str(out), "--quiet", *options),
                          env=clean_env(), capture_output=True, text=True, timeout=300)


REACH = 0.45  # the kills fall within this fraction of the reference run's time, which pays the first start's costs
              # (a fresh checkout's bytecode and caches) and the load of its moment: later runs took half of it (seed
              # 3948027686, reference 22.2 s, a load falling from 6 to 4: 11 of 20 ended before their kill)


@pytest.mark.slow
def test_one_rank_killed_at_random_times_resumes_to_the_uninterrupted_file(tmp_path):
    """Issue 22 item 8: KILLS times, SIGKILL or SIGTERM to a random rank of `mpirun -n 2 granslepc sweep` at a
    random time of a real 4-flow job (seeded: GRANSLEPC_FAULT_SEED repeats a run); mpirun ends every rank with
    128 + signum, never hangs; the journal it leaves is sound; --resume writes the uninterrupted run's file and
    removes what the killed run left (its temporary files, its lock)."""
    seed = int(os.environ.get("GRANSLEPC_FAULT_SEED") or secrets.randbelow(2 ** 32))
    print(f"fault injection: GRANSLEPC_FAULT_SEED={seed}")
    rng = random.Random(seed)
    path, whole = tmp_path / "job.toml", tmp_path / "whole.h5"
    path.write_text(FAULT_JOB)
    begun = time.time()
    r = _sweep_2(path, whole)
    span = time.time() - begun
    assert r.returncode == 0, r.stderr
    with results.open(str(whole)) as ds:
        assert (ds.status.values != -1).all() and np.isfinite(ds.sigma.values).sum() >= 6
    ended_first, stale = 0, 0
    for trial in range(KILLS):
        out = tmp_path / f"out{trial}.h5"
        signum, rank, delay = rng.choice([signal.SIGKILL, signal.SIGTERM]), rng.randrange(2), rng.uniform(0, REACH * span)
        what = f"seed {seed}, trial {trial}: {signal.Signals(signum).name} to rank {rank} at {delay:.2f} s"
        begun = time.time()
        code, seconds, err = signal_one_rank(path, out, signum, lambda: time.time() - begun >= delay, rank)
        ended_first += seconds is None
        assert code == (0 if seconds is None else 128 + signum), (what, code, err)
        left = [n for n in os.listdir(tmp_path) if n.startswith(files.temporaries(str(out)))]
        stale += bool(left)
        for _ in range(3):   # one resume completes the file; more only where one failed
            if out.exists() and not os.path.exists(runner.journal_dir(str(out))):
                break
            r = _sweep_2(path, out, "--resume")
            assert r.returncode == 0 and "moved to" not in r.stderr, (what, r.stderr)   # no damaged record
            assert all(f"removed {tmp_path / n}, the temporary file of a killed write" in r.stderr for n in left), \
                (what, left, r.stderr)
        assert [n for n in os.listdir(tmp_path) if n.startswith((f"out{trial}.h5.", f".out{trial}.h5"))] == [], what
        assert_same_data(out, whole)
    print(f"fault injection: {KILLS} kills, {ended_first} after the run ended, {stale} left a temporary file; "
          f"reference run {span:.1f} s")
    assert ended_first <= KILLS // 2, f"seed {seed}: most runs ended before their signal"
