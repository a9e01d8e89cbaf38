"""One exercise cell graded in a child process whose result only the grader can hand back.

The student's code runs in the child, so nothing the child prints, and nothing it leaves to run at exit,
may count as its grade. The parent opens a pipe and hands the child its write end and a random token;
after the student's code and the checks are done, the grader in the child writes one message (the
token, the exercise asked for, the result) to that pipe and ends the process with ``os._exit``, so no
``atexit`` hook, ``finally`` block or buffered print of the student's runs after it. The parent reads
the pipe to its end and accepts exactly one well-formed message with its token, for its exercise, with
the exercise's points; anything else (no message, two, junk, a forged line, a crash, a hang past the
limit) is a zero with its reason, and the next exercise is graded as if nothing happened. The child
runs in a session of its own, so a limit kills whatever it started too.

What this stops and what it does not (the syllabus says the same): it stops a stub that prints or
registers a grade, an exception, an endless loop, a stray result line, and a submission that exits or
kills its own process. It does not stop a determined student who reads this module and the process's
memory to find the token and the pipe: graded exercises here teach, they are not an exam under guard.
"""

from __future__ import annotations

import contextlib
import json
import os
import secrets
import signal
import subprocess
import sys
import threading
from dataclasses import asdict, fields

from safediff_core.exercises.grader import EXERCISES, CaseResult, GradeResult, zero
from safediff_core.exercises.submissions import grade_cell

MESSAGE_LIMIT = 1 << 20
"""Bytes of the pipe the parent reads at most: a result is a few kilobytes; more is not one."""


def grade_in_child(key: str, source: str, timeout_s: float) -> GradeResult:
    """Grade exercise ``key``'s cell ``source`` in a child process (the module docstring), within
    ``timeout_s`` seconds; never raises for anything the cell does."""
    read_fd, write_fd = os.pipe()
    token = secrets.token_hex(16)
    request = json.dumps({"key": key, "source": source, "fd": write_fd, "token": token})
    try:
        child = subprocess.Popen(
            [sys.executable, "-m", "safediff_core.exercises.sandbox"],
            stdin=subprocess.PIPE,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            pass_fds=(write_fd,),
            start_new_session=True,
        )
    finally:
        os.close(write_fd)
    received = bytearray()
    reader = threading.Thread(target=_read_all, args=(read_fd, received), daemon=True)
    reader.start()
    try:
        _, stderr = child.communicate(request.encode(), timeout=timeout_s)
    except subprocess.TimeoutExpired:
        _kill_session(child)
        child.communicate()
        reader.join()
        return zero(key, f"The cell ran past {timeout_s:g} s (an endless loop?).")
    _kill_session(child)  # whatever the cell left running in its session ends with it
    reader.join()
    result = parse_message(bytes(received), key, token)
    if result is not None:
        return result
    tail = (stderr.decode(errors="replace").strip().splitlines() or ["no error output"])[-1][:300]
    if child.returncode != 0:
        return zero(key, f"The cell's process ended with status {child.returncode} and no grade: {tail}")
    return zero(key, f"The cell's process returned no valid grade (it exited before the grader could report): {tail}")


def _read_all(fd: int, into: bytearray) -> None:
    with os.fdopen(fd, "rb", buffering=0) as pipe:
        while chunk := pipe.read(65536):
            if len(into) < MESSAGE_LIMIT:
                into.extend(chunk[: MESSAGE_LIMIT - len(into)])


def _kill_session(child: subprocess.Popen) -> None:
    with contextlib.suppress(ProcessLookupError, PermissionError):
        os.killpg(child.pid, signal.SIGKILL)


def parse_message(raw: bytes, key: str, token: str) -> GradeResult | None:
    """The grade in ``raw`` when it is exactly one message with ``token`` for exercise ``key`` whose
    fields and points are the exercise's; ``None`` otherwise (a forged, doubled or damaged message)."""
    try:
        message = json.loads(raw.decode())
    except (UnicodeDecodeError, json.JSONDecodeError):
        return None
    if not isinstance(message, dict) or message.get("token") != token or message.get("key") != key:
        return None
    if "error" in message:
        return zero(key, f"Grading stopped: {str(message['error'])[:300]}")
    row = message.get("result")
    try:
        return _checked_result(row, key)
    except (TypeError, ValueError, KeyError):
        return None


def _checked_result(row: object, key: str) -> GradeResult:
    names = {f.name for f in fields(GradeResult)}
    if not isinstance(row, dict) or set(row) != names or row["key"] != key:
        raise ValueError("not a grade of this exercise")
    points = EXERCISES[key].points
    cases = []
    for case in row["cases"]:
        if not isinstance(case, dict) or set(case) != {f.name for f in fields(CaseResult)}:
            raise ValueError("not a check's result")
        what, earned, worth, message = case["what"], float(case["earned"]), float(case["points"]), case["message"]
        if not isinstance(what, str) or not isinstance(message, str) or not 0 <= earned <= worth:
            raise ValueError("a check's result out of range")
        cases.append(CaseResult(what, earned, worth, message))
    earned = float(row["earned"])
    if row["points"] != points or not 0 <= earned <= points or not isinstance(row["message"], str):
        raise ValueError("points that are not the exercise's")
    return GradeResult(key, earned, points, row["message"], tuple(cases))


def _report(fd: int, message: dict) -> None:
    data = json.dumps(message).encode()
    while data:
        data = data[os.write(fd, data) :]


def _main() -> None:
    """Child process: read the request on stdin, grade, write one message to the parent's pipe, and end."""
    request = json.loads(sys.stdin.buffer.read())
    fd, token, key = request.pop("fd"), request.pop("token"), request["key"]
    try:
        message = {"token": token, "key": key, "result": asdict(grade_cell(key, request["source"]))}
    except BaseException as err:  # noqa: BLE001 - the cell may raise SystemExit or anything else
        message = {"token": token, "key": key, "error": f"the cell raised {type(err).__name__}: {err}"}
    try:
        _report(fd, message)
    finally:
        os._exit(0)


if __name__ == "__main__":
    _main()
