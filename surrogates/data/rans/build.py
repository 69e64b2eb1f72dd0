"""``python -m surrogates.data rans``: one case folder per condition, resumable and shardable.

Layout under ``--cases DIR`` (one subfolder per mesh level)::

    <mesh>/mesh_A30.000/           blockMesh + snappyHexMesh of one heading; mesh.json once checkMesh passed
    <mesh>/mesh_A30.000.lock       its owner while it is built or copied (records.py, locks.py)
    <mesh>/U2.000_A30.000/         the solver case of one condition
        provenance.json            identity (the settings it was solved with), cells, iterations,
                                   residuals, converged, Cd, wall times, restart; written when it finished
        voxels.npz                 the averaged fields at every sampled resolution (converged only)
        solution/                  the final U p k omega nut (a neighbouring speed restarts from them;
                                   a grid asked for later is sampled from them without solving)
    <mesh>/U2.000_A30.000.lock     the build solving it
    <mesh>/logs/                   the logs of a mesh that failed

A condition is done once its ``provenance.json`` records a finished run (converged, or not with
the solver's reason) with the settings asked for; anything else is solved again: a case stopped
by Ctrl-C, SIGTERM or a killed worker, one solved with other settings, one whose record or voxels
are corrupt. Machine faults (no space, a solver killed from outside) stop the build with one
line and record nothing. Conditions run in rounds of one speed over every heading
(:func:`schedule`); each heading is meshed once, and each new speed starts from the nearest
solved speed's fields scaled by the speed ratio.
"""

from __future__ import annotations

import errno
import multiprocessing as mp
import os
import shutil
import signal
import socket
import time
import traceback
from collections import deque
from dataclasses import dataclass, field
from multiprocessing.connection import wait as wait_connections
from pathlib import Path

from ..geometry import HullGeometry
from .case import CaseSettings
from .conditions import condition_name, schedule, solver_name
from .locks import Lock, LockHeld, Owner
from .processes import MachineFault, Stopped, die_with_parent, restore_signals, stop_on_signals, stop_workers
from .progress import progress_bar, update_progress
from .records import CaseRecordError, case_identity, check_voxels, read_record, reuse_problem
from .solve import SAMPLE_RESOLUTIONS, Task, run_task
from .solver import SolveTimeout, free_mib, require_openfoam

MACHINE_ERRNOS = {errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EACCES, errno.EPERM, errno.EIO}


def case_lock(root: Path, speed: float, angle: float, owner: Owner | None = None) -> Lock:
    return Lock(root / f"{condition_name(speed, angle)}.lock", owner)


def _worker(conn, task: Task) -> None:
    """Worker process entry: its own process group, dies with the build, reports one message:
    ``("done", provenance)``, ``("unfinished", why)``, ``("fault", why)`` or ``("bug", traceback)``."""
    os.setpgrp()  # the build ends this group (the worker and its solver) when it stops
    die_with_parent(signal.SIGTERM)
    if os.getppid() != task.parent_pid:  # the build died before the line above took effect
        return
    stop_on_signals()
    try:
        msg = ("done", run_task(task))
    except (Stopped, KeyboardInterrupt):
        _discard_unfinished(task)
        return
    except SolveTimeout as err:
        _discard_unfinished(task)
        msg = ("unfinished", str(err))
    except MachineFault as err:
        _discard_unfinished(task)
        msg = ("fault", str(err))
    except OSError as err:
        if err.errno not in MACHINE_ERRNOS:
            msg = ("bug", traceback.format_exc())
        else:
            _discard_unfinished(task)
            from ...cli import one_line

            msg = ("fault", f"{condition_name(task.speed, task.angle)}: {one_line(err)}")
    except Exception:
        msg = ("bug", traceback.format_exc())
    try:
        conn.send(msg)
    except (OSError, EOFError):
        pass


def _discard_unfinished(task: Task) -> None:
    """Remove the case folder of an interrupted solve (it holds no provenance; the next run
    would remove it anyway), freeing its 70 MB now."""
    if task.action != "solve":
        return
    case = Path(task.root) / condition_name(task.speed, task.angle)
    if not (case / "provenance.json").exists():
        shutil.rmtree(case, ignore_errors=True)


def case_status(
    case: Path, speed: float, angle: float, identity: dict, resolutions, retry_failed: bool, mesh_ok: bool = True
) -> tuple[str, str | None]:
    """What to do with a condition's folder: ``("done" | "solve" | "resample", why)``; ``why``
    says what was wrong with a folder that held something (None for a fresh one)."""
    prov = case / "provenance.json"
    if not prov.exists():
        return "solve", ("an unfinished attempt (no provenance.json)" if case.exists() else None)
    try:
        rec = read_record(prov)
    except (CaseRecordError, OSError) as err:
        return "solve", str(err)
    problem = reuse_problem(rec, speed, angle, identity)
    if problem is not None:
        return "solve", problem
    if not rec.get("finished", True):
        return "solve", "an unfinished attempt"
    if not rec["converged"]:
        return ("solve", None) if retry_failed else ("done", None)
    bad = check_voxels(case / "voxels.npz", speed, resolutions)
    if bad is None:
        return "done", None
    if "no field at" in bad and (case / "solution" / "U").exists() and mesh_ok:
        return "resample", None
    return "solve", bad


def _needs_solving(case: Path, retry_failed: bool, identity: dict | None = None, resolutions=()) -> bool:
    """Whether the folder ``case`` (named by its condition) must be solved again."""
    p = case / "provenance.json"
    try:
        rec = read_record(p)
    except (CaseRecordError, OSError):
        return True
    action, _ = case_status(case, rec["speed"], rec["angle"], identity or rec["identity"], resolutions, retry_failed)
    return action != "done"


def read_records(root: Path, pairs) -> dict[tuple[float, float], dict | str]:
    """Per condition of ``pairs`` with a folder: its record, or the one-line reason it is unreadable."""
    out: dict[tuple[float, float], dict | str] = {}
    for s, a in pairs:
        f = root / condition_name(s, a) / "provenance.json"
        if f.exists():
            try:
                out[(s, a)] = read_record(f)
            except (CaseRecordError, OSError) as err:
                out[(s, a)] = str(err)
    return out


def check_cases_folder(root: Path, workers: int) -> None:
    """Refuse a ``--cases`` folder OpenFOAM cannot use, before any solve: characters its file
    names refuse, no write permission, too little space for the cases solved at once."""
    text = str(root.resolve())
    bad = sorted({c for c in text if c.isspace() or c in "\"'\\;$`"})
    if bad:
        raise ValueError(
            f"--cases {root.parent}: OpenFOAM refuses paths holding {' or '.join(repr(c) for c in bad)}; "
            "expected a folder path without spaces or quotes"
        )
    try:
        root.mkdir(parents=True, exist_ok=True)
        probe = root / f".write-test.{os.getpid()}"
        probe.write_text("x")
        probe.unlink()
    except OSError as err:
        raise MachineFault(f"--cases {root.parent}: cannot write there ({err.strerror})") from None
    need = 100.0 * workers
    if free_mib(root) < need:
        raise MachineFault(
            f"--cases {root.parent}: {free_mib(root):.0f} MiB free; a build of {workers} worker(s) "
            f"needs about {need:.0f} MiB (a case folder holds 70-80 MB while it solves)"
        )


@dataclass
class BuildResult:
    """What :func:`run_conditions` left: the records of the conditions with a readable one, and the
    conditions left unfinished this run (timeout, another machine's lock) with the reason."""

    records: dict[tuple[float, float], dict | str]
    unfinished: dict[tuple[float, float], str] = field(default_factory=dict)
    resolved: list[str] = field(default_factory=list)


def run_conditions(
    cases: Path,
    pairs,
    settings: CaseSettings,
    *,
    workers: int = 1,
    resolutions=SAMPLE_RESOLUTIONS,
    keep_fields: bool = False,
    retry_failed: bool = False,
    progress: bool = True,
    timeout: float | None = None,
    hull: HullGeometry = HullGeometry(),
    say=print,
    poll_s: float = 5.0,
) -> BuildResult:
    """Solve every condition of ``pairs`` not already done, ``workers`` at a time.

    Each condition is claimed with a lock, so another build on the same ``--cases`` (or a shard)
    solves the rest and this one waits for what the other is solving. Stopped by Ctrl-C, SIGTERM
    or SIGHUP, it ends its workers and their solvers, records nothing for the interrupted
    conditions and re-raises; a machine fault stops it the same way with :class:`MachineFault`."""
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"--workers: expected a whole number >= 1, got {workers!r}")
    version = require_openfoam()
    root = Path(cases) / settings.mesh
    check_cases_folder(root, workers)
    me = Owner.me()
    pending = deque(schedule(pairs))
    running: dict = {}
    waiting: dict[tuple[float, float], Owner] = {}
    result = BuildResult({})
    ctx = mp.get_context("spawn")
    bar = progress_bar(progress, len(pairs), settings.mesh)
    old = stop_on_signals()
    try:
        while pending or running or waiting:
            while pending and len(running) < workers:
                key = pending.popleft()
                lock = case_lock(root, *key, owner=me)
                try:
                    lock.acquire()
                except LockHeld as held:
                    if held.owner.host != socket.gethostname():
                        result.unfinished[key] = (
                            f"being solved by {held.owner.describe()} (another machine); "
                            f"rerun when it is done, or delete {held.path} if that build is gone"
                        )
                    elif key not in waiting:
                        say(
                            f"waiting: U={key[0]:g} m/s, angle={key[1]:g} deg is being solved by "
                            f"{held.owner.describe()} (another build)"
                        )
                        waiting[key] = held.owner
                    continue
                waiting.pop(key, None)
                identity = case_identity(settings, solver_name(version, settings.turbulence), hull, key[0])
                action, why = case_status(root / condition_name(*key), *key, identity, resolutions, retry_failed)
                if action == "done":
                    lock.release()
                    continue
                if why:
                    result.resolved.append(f"U={key[0]:g} m/s, angle={key[1]:g} deg: {why}; solved again")
                    say(result.resolved[-1])
                task = Task(
                    str(root),
                    key[0],
                    key[1],
                    settings,
                    version,
                    tuple(resolutions),
                    keep_fields,
                    timeout,
                    hull,
                    action,
                    os.getpid(),
                )
                recv, send = ctx.Pipe(duplex=False)
                proc = ctx.Process(target=_worker, args=(send, task), daemon=False)
                proc.start()
                send.close()
                running[key] = (proc, recv, lock)
            if not running:
                if waiting:  # only other builds' conditions left: poll their locks
                    time.sleep(poll_s)
                    pending.extend(k for k in waiting if k not in pending)
                    continue
                break
            ready = wait_connections([r for _, r, _ in running.values()], timeout=poll_s)
            for key, (proc, recv, lock) in list(running.items()):
                if recv in ready:
                    try:
                        kind, payload = recv.recv()
                    except (EOFError, OSError):
                        kind, payload = "died", None
                elif not proc.is_alive():
                    kind, payload = "died", None
                else:
                    continue
                proc.join(30)
                lock.release()
                del running[key]
                name = condition_name(*key)
                if kind == "unfinished":
                    result.unfinished[key] = payload
                    say(f"unfinished: {payload} (nothing recorded; solved again on the next run)")
                elif kind == "fault":
                    raise MachineFault(f"{payload}; the build stopped, nothing recorded for the condition")
                elif kind == "bug":
                    raise RuntimeError(f"the worker solving {name} failed:\n{payload}")
                elif kind == "died":
                    code = proc.exitcode
                    how = f"killed by {signal.Signals(-code).name}" if code and code < 0 else f"exit {code}"
                    raise MachineFault(
                        f"the worker solving {name} died ({how}: out of memory?); "
                        "the build stopped, nothing recorded for the condition; rerun to resume"
                    )
            for k in waiting:
                if k not in pending:
                    pending.append(k)
            update_progress(bar, root, pairs, running)
    except BaseException:
        stop_workers(running)
        raise
    finally:
        restore_signals(old)
        if bar is not None:
            bar.close()
    result.records = read_records(root, pairs)
    return result
