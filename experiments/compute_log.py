"""out/compute.jsonl, the studies' and probes' log of wall time: one row per command.

A command killed with its process (a session's end, `kill -9`) cannot log itself at the
end, and its minutes used to vanish from the totals. So while a command runs, its row and
the seconds so far sit in out/compute.running/ (refreshed every `HEARTBEAT` seconds), and
the next timed command in that folder logs what a dead process left there, marked
`interrupted`. Such a row, and one for a command that raised, counts towards the minutes
but never as `finished`: the command runs (and resumes) again.
"""

from __future__ import annotations

import itertools
import json
import os
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

HEARTBEAT = 20.0  # s between updates of a running command's row
RUNNING = "compute.running"
_count = itertools.count()
_active: set[Path] = set()  # this process's running rows


def append(out: Path, row: dict) -> None:
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "compute.jsonl", "a") as f:
        f.write(json.dumps(row) + "\n")


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's process
        return True
    return True


def recover(out: Path) -> int:
    """Log the rows that dead processes left running in `out`; returns how many."""
    found = 0
    for path in sorted((out / RUNNING).glob("*.json")):
        pid = int(path.name.split("-", 1)[0])
        if path in _active or (pid != os.getpid() and _alive(pid)):
            continue
        try:
            row = json.loads(path.read_text())
        except (OSError, json.JSONDecodeError):  # half written as it died: nothing to log
            row = None
        if row is not None:
            append(out, {**row, "interrupted": True})
            found += 1
        path.unlink(missing_ok=True)
    return found


def _write(path: Path, row: dict, start: float) -> None:
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps({**row, "seconds": round(time.perf_counter() - start, 1)}))
    os.replace(tmp, path)  # a reader never sees half a row


@contextmanager
def timed(out: Path, command: str, where: Path | str | None, **extra) -> Iterator[None]:
    """Log the wall time of the block as a row of out/compute.jsonl (`command`, `out`:
    `where`, the `extra` fields, `seconds`); marked `interrupted` if the block raises."""
    recover(out)
    row = {"command": command, "out": where and str(where), **extra}
    (out / RUNNING).mkdir(parents=True, exist_ok=True)
    path = out / RUNNING / f"{os.getpid()}-{next(_count)}.json"
    start, stop = time.perf_counter(), threading.Event()
    _active.add(path)
    _write(path, row, start)

    def beat() -> None:
        while not stop.wait(HEARTBEAT):
            _write(path, row, start)

    thread = threading.Thread(target=beat, daemon=True)
    thread.start()
    done = False
    try:
        yield
        done = True
    finally:
        stop.set()
        thread.join()
        seconds = round(time.perf_counter() - start, 1)
        append(out, {**row, "seconds": seconds, **({} if done else {"interrupted": True})})
        path.unlink(missing_ok=True)
        _active.discard(path)


def finished(out: Path) -> set[tuple[str, ...]]:
    """The `toolkit` argument lists that ran to completion here (rows that
    `records.restore` brought back ran on another machine, whose outputs are gone)."""
    path = out / "compute.jsonl"
    rows = map(json.loads, path.read_text().splitlines()) if path.exists() else ()
    return {
        tuple(r["args"])
        for r in rows
        if "args" in r and not r.get("restored") and not r.get("interrupted")
    }
